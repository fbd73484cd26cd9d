//! Reports: learning-curve plots (headless PNG with an embedded font) and the paper's
//! reproduction — its experiment grid, tables and Figure-2-style plots.

pub mod docs;
mod markdown;
mod plot;
mod report_markdown;
mod reproduce;

pub use markdown::Table;
pub use plot::{Curve, Figure, PlotError, Stroke};
pub use report_markdown::thousands;
pub use reproduce::{
    CameraColumn, LearnedModel, LearnedModels, MethodReport, PAPER_EVALUATION, PaperReport,
    ReproduceConfig, RunDigest, SizeReport, TableIIIRow, VariationNote, assemble, reproduce,
    run_digests, shard_runs,
};
