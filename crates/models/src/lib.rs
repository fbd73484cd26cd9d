//! Learned contextual affordances: models that predict, from experience, which (state, action)
//! pairs lead to a failed state — the paper's feed-forward network (hidden layers of 256 and 64)
//! and its decoder-only transformer (six layers of masked self-attention over serialized
//! episodes, with a token for a failed step).
//!
//! Built on candle (CPU). A trained model is saved as a safetensors file whose metadata names
//! its kind and table size; loaded, it becomes an [`AffordanceTable`](tabletop_grid::AffordanceTable)
//! worked out for every state in batches, so that a query inside SARSA costs one lookup.

mod cnn;
mod dataset;
mod error;
mod eval;
mod features;
mod frames;
mod mlp;
mod model;
mod online;
mod params;
mod physical;
mod safetensors_file;
mod split;
mod train;
mod transformer;

pub use cnn::{CnnConfig, SEGMENT_CLASSES, SeenImages};
pub use dataset::{COLUMNS, Dataset, PHYSICAL_COLUMNS, Physical, Row};
pub use error::{DatasetError, ModelError};
pub use eval::{Confusion, Evaluation, evaluate};
pub use frames::{CameraFrames, CameraSpec, FRAMES_FORMAT, FrameShard, IMAGE_KINDS};
pub use mlp::MlpConfig;
pub use model::{AffordanceModel, ModelInfo, ModelKind};
pub use online::{OnlineConfig, OnlineModel};
pub use physical::{
    FramedDataset, PhysicalScore, frame_failure_probabilities, predict_rows, rules_rows,
    score_rows, train_cnn,
};
pub use split::StateSplit;
pub use train::{TrainConfig, TrainReport, train};
pub use transformer::TransformerConfig;
