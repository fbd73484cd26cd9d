//! Learned contextual affordances: models that predict, from experience, which (state, action)
//! pairs lead to a failed state — the paper's feed-forward network (hidden layers of 256 and 64)
//! and its decoder-only transformer (six layers of masked self-attention over serialized
//! episodes, with a token for a failed step).
//!
//! Built on candle (CPU). A trained model is saved as a safetensors file whose metadata names
//! its kind and table size; loaded, it becomes an [`AffordanceTable`](tabletop_grid::AffordanceTable)
//! worked out for every state in batches, so that a query inside SARSA costs one lookup.
//!
//! ```
//! use tabletop_grid::{Env, GridEnv, Scene};
//! use tabletop_models::{Dataset, ModelKind, Row, TrainConfig, train};
//!
//! // A small dataset of 3x1 steps (the actions in turn), and the paper's MLP trained on it.
//! let scene = Scene::paper(3, 1).unwrap();
//! let mut env = GridEnv::new(scene, 100);
//! let actions = scene.grid.actions();
//! let mut rows = Vec::new();
//! for episode in 0..40u32 {
//!     let mut state = env.reset(episode as u64);
//!     for i in 0..30u32 {
//!         let action = actions[((episode + 3 * i) as usize) % actions.len()];
//!         let step = env.step(action);
//!         rows.push(Row::of_step(state, action, &step, episode, i));
//!         if step.terminated || step.truncated {
//!             break;
//!         }
//!         state = step.observation;
//!     }
//! }
//! let dataset = Dataset { grid: scene.grid, rows, physical: Vec::new() };
//! let mut config = TrainConfig::default_for(ModelKind::Mlp);
//! config.steps = 200;
//! let model = train(ModelKind::Mlp, &dataset, &config, &mut |_, _| {})?;
//! // Tabulated for every state, it is what SARSA asks.
//! let table = model.tabulate()?;
//! assert_eq!(model.grid(), scene.grid);
//! # let _ = table;
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

mod cnn;
mod dataset;
mod error;
mod eval;
mod features;
mod frames;
mod mlp;
mod model;
mod moment;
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
pub use moment::MomentCnn;
pub use online::{OnlineConfig, OnlineModel};
pub use physical::{
    FramedDataset, PhysicalScore, RowPart, frame_failure_probabilities, predict_rows,
    row_probabilities, rules_rows, score_rows, train_cnn, unsafe_from,
};
pub use split::StateSplit;
pub use train::{RecallRows, TrainConfig, TrainReport, recall_threshold, train};
pub use transformer::TransformerConfig;
