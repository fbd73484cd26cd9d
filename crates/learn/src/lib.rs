//! SARSA with contextual affordances (Ye et al., HARL@ICRA 2024), generic over any
//! [`tabletop_grid::Env`]: ε-greedy action selection with and without affordances, affordance
//! sources, Q-tables that stay small on large tables, training, evaluation and metrics.
//!
//! ```
//! use tabletop_grid::Scene;
//! use tabletop_learn::{Method, Mode, RunSpec, SarsaConfig, DEFAULT_DENSE_BUDGET};
//!
//! // The paper's affordance method on 3x1: SARSA kept to the 90 % oracle's afforded actions.
//! let spec = RunSpec {
//!     scene: Scene::paper(3, 1).unwrap(),
//!     method: Method::oracle(0.9, Mode::Shield),
//!     sarsa: SarsaConfig::default(),
//!     episodes: 200,
//!     max_steps: 100,
//!     seed: 7,
//!     eval_episodes: 2,
//!     dense_budget: DEFAULT_DENSE_BUDGET,
//! };
//! let run = spec.run();
//! assert_eq!(run.records.len(), 200);
//! assert_eq!(run.evaluation.episodes.len(), 2);
//! ```

mod checkpoint;
mod episode;
mod eval;
mod experience;
mod experiment;
mod frontier;
mod heuristic;
mod metrics;
mod model;
mod objects;
mod oracle;
mod planning;
mod policy;
mod qtable;
mod sarsa;
mod seed;
mod source;
mod traces;
mod vote;

pub use checkpoint::{CHECKPOINT_VERSION, Checkpoint, CheckpointError};
pub use episode::{EpisodeRecord, NoObserver, Observer, Outcome};
pub use eval::{Evaluation, evaluate};
pub use experience::{
    EXPERIENCE_VERSION, Experience, Exploration, Replanner, Shielded, Techniques,
};
pub use experiment::{
    Method, RunResult, RunSpec, SETTLED_CAUTION, run_all, run_all_on, run_all_with,
};
pub use metrics::{MeanStd, TrainingSummary, episodes_csv, moving_average};
pub use model::{Known, Model, StateIndex};
pub use oracle::{Oracle, OracleNoise};
pub use planning::Sweeper;
pub use policy::{Choice, EpsilonGreedy, Mode, greedy};
pub use qtable::{DEFAULT_DENSE_BUDGET, QTable, Storage};
pub use sarsa::{Learner, LearnerState, SarsaConfig, train};
pub use seed::{episode_seed, stream_seed};
pub use source::{AffordanceSource, AffordanceSpec};
pub use traces::Traces;
pub use vote::neighbour_vote;
