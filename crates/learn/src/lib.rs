//! SARSA with contextual affordances (Ye et al., HARL@ICRA 2024), generic over any
//! [`tabletop_grid::Env`]: ε-greedy action selection with and without affordances, affordance
//! sources, Q-tables that stay small on large tables, training, evaluation and metrics.

mod checkpoint;
mod eval;
mod experience;
mod experiment;
mod frontier;
mod heuristic;
mod metrics;
mod model;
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
pub use eval::{Evaluation, evaluate};
pub use experience::{EXPERIENCE_VERSION, Experience, Exploration, Shielded, Techniques};
pub use experiment::{Method, RunResult, RunSpec, run_all, run_all_on, run_all_with};
pub use metrics::{MeanStd, TrainingSummary, episodes_csv, moving_average};
pub use model::{Known, Model, StateIndex};
pub use oracle::{Oracle, OracleNoise};
pub use planning::Sweeper;
pub use policy::{Choice, EpsilonGreedy, Mode, greedy};
pub use qtable::{DEFAULT_DENSE_BUDGET, QTable, Storage};
pub use sarsa::{
    EpisodeRecord, Learner, LearnerState, NoObserver, Observer, Outcome, SarsaConfig, train,
};
pub use seed::{episode_seed, stream_seed};
pub use source::{AffordanceSource, AffordanceSpec};
pub use traces::Traces;
pub use vote::neighbour_vote;
