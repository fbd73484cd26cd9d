//! What one episode is, as the learner reports it, and the hook that watches training.

use serde::{Deserialize, Serialize};
use tabletop_grid::{Action, StateCode, Status, Step};

/// How an episode ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Outcome {
    Final,
    Failed,
    Truncated,
}

impl Outcome {
    /// How an episode that stopped at a step of this status ended.
    pub fn of(status: Status) -> Outcome {
        match status {
            Status::Final => Outcome::Final,
            Status::Failed => Outcome::Failed,
            Status::Running => Outcome::Truncated,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Outcome::Final => "final",
            Outcome::Failed => "failed",
            Outcome::Truncated => "truncated",
        }
    }
}

/// One training or evaluation episode.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct EpisodeRecord {
    pub episode: u32,
    /// Sum of rewards (undiscounted), as the paper's "collected reward".
    pub ret: f64,
    pub steps: u32,
    pub outcome: Outcome,
    /// Actions drawn by the random branch.
    pub explorations: u32,
    /// Random draws that affordances restricted to a strict subset of the actions.
    pub restricted: u32,
}

/// Watches training; every method defaults to doing nothing, so an unused hook costs nothing.
pub trait Observer {
    /// After each step: the state and action it started from, and what came of it.
    fn on_step(&mut self, _state: StateCode, _action: Action, _step: &Step) {}
    fn on_episode(&mut self, _record: &EpisodeRecord) {}
}

/// An [`Observer`] that watches nothing.
pub struct NoObserver;
impl Observer for NoObserver {}
