//! Reports: learning-curve plots (headless PNG with an embedded font) and the paper's
//! reproduction — its experiment grid, tables and Figure-2-style plots.
//!
//! ```
//! use tabletop_report::Table;
//!
//! let mut table = Table::new(["size", "optimum"]);
//! table.row(["3x1", "15"]);
//! assert_eq!(table.render(), "| size | optimum |\n| --- | --- |\n| 3x1 | 15 |\n");
//! ```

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
