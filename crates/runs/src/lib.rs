//! What the `tabletop` command line and the Python package share, so that neither writes it
//! twice: scene files and the shipped scenes, the backend an environment runs on, affordance
//! sources by name, training runs in their folders (create, checkpoint, resume, finish), and
//! atomic writes.
//!
//! ```
//! use tabletop_grid::{Action, Env};
//! use tabletop_runs::{AnyEnv, scene_file};
//!
//! // A shipped scene by its size, on the backend named as the command line names it.
//! let scene = scene_file::paper_scene("3x1")?;
//! let mut env = AnyEnv::new("grid", &scene, 100)?;
//! env.reset(0);
//! let step = env.step(Action::GoRight);
//! assert!(!step.terminated);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

pub mod backend;
pub mod camera_source;
pub mod config;
pub mod dataset;
pub mod digest;
pub mod model_file;
pub mod output;
pub mod physical_dataset;
pub mod policy;
pub mod scene_file;
pub mod sensing;
pub mod sweep;
pub mod train;

pub use backend::{AnyEnv, BACKENDS};
pub use config::{LearnOptions, MethodOptions, RunConfig};
pub use policy::GreedyPolicy;
pub use scene_file::LoadedScene;
pub use train::{Summary, TrainingRun};
