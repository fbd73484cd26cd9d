//! Affordance sources chosen at run time, behind one [`Affordances`] type.

use std::sync::Arc;

use rand_pcg::Pcg64Mcg;
use serde::{Deserialize, Serialize};
use tabletop_grid::{ActionMask, AffordanceTable, Affordances, Grid, NoAffordances, StateCode};

use crate::oracle::{Oracle, OracleNoise};
use crate::sarsa::AFFORDANCE_STREAM;
use crate::seed::stream_seed;

/// Which affordance source a run uses, as written in its config.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "source", rename_all = "kebab-case", deny_unknown_fields)]
pub enum AffordanceSpec {
    /// Every action afforded: classic SARSA.
    None,
    /// The true rules with label accuracy `accuracy`.
    Oracle { accuracy: f64, noise: OracleNoise },
    /// A learned model's predictions, read from the model file at `path` and worked out for
    /// every state before the run (`table`, which the caller fills: this crate reads no files).
    Model {
        /// The model file; empty for a model that starts fresh and learns online.
        path: String,
        /// The model's kind, as its file says: `mlp`, `transformer`, `cnn`.
        kind: String,
        /// The model goes on learning from the run's own outcomes.
        #[serde(default, skip_serializing_if = "std::ops::Not::not")]
        online: bool,
        /// Online: the steps between the learner's updates (0: its default).
        #[serde(default, skip_serializing_if = "is_zero")]
        online_every: u32,
        #[serde(skip)]
        table: Option<Arc<AffordanceTable>>,
    },
}

impl AffordanceSpec {
    /// Checks the spec's numbers; the message names the field and the accepted range.
    pub fn validate(&self) -> Result<(), String> {
        match self {
            AffordanceSpec::Oracle { accuracy, .. } if !(0.0..=1.0).contains(accuracy) => Err(
                format!("accuracy = {accuracy} is out of range: expected a number in [0, 1]"),
            ),
            _ => Ok(()),
        }
    }

    /// A short human label: `none`, `oracle 0.9 fixed`.
    pub fn label(&self) -> String {
        match self {
            AffordanceSpec::None => "none".into(),
            AffordanceSpec::Oracle { accuracy, noise } => {
                format!("oracle {accuracy} {}", noise.name())
            }
            AffordanceSpec::Model {
                path, kind, online, ..
            } => match (online, path.is_empty()) {
                (true, true) => format!("online {kind}, fresh"),
                (true, false) => format!("online {kind} from {path}"),
                _ => format!("model {kind} {path}"),
            },
        }
    }

    /// The source a run seeded `run_seed` uses on `grid`: the same wrong labels each time.
    pub fn build_for_run(&self, grid: Grid, run_seed: u64) -> AffordanceSource {
        self.build(grid, stream_seed(run_seed, AFFORDANCE_STREAM))
    }

    /// The source on `grid`; `seed` fixes an oracle's wrong labels.
    ///
    /// # Panics
    /// If a model's table was not filled in, or is for another grid.
    pub fn build(&self, grid: Grid, seed: u64) -> AffordanceSource {
        match self {
            AffordanceSpec::None => AffordanceSource::None(NoAffordances::new(&grid)),
            &AffordanceSpec::Oracle { accuracy, noise } => {
                AffordanceSource::Oracle(Oracle::new(grid, accuracy, noise, seed))
            }
            AffordanceSpec::Model { path, table, .. } => {
                let table = table
                    .clone()
                    .unwrap_or_else(|| panic!("model {path} was not loaded before the run"));
                assert_eq!(table.grid(), grid, "model {path} is for another table");
                AffordanceSource::Table(table)
            }
        }
    }
}

/// A source picked at run time. The built-in ones are matched, not called through a pointer,
/// so the choice costs a predictable branch on the hot path.
pub enum AffordanceSource {
    None(NoAffordances),
    Oracle(Oracle),
    /// Afforded sets worked out in advance (a learned model's), shared between runs.
    Table(Arc<AffordanceTable>),
    /// Any other source, such as a learned model.
    Other(Box<dyn Affordances + Send>),
}

impl AffordanceSource {
    /// The random stream the source draws from as it is queried, if it has one (an oracle's
    /// per-query noise): saved with a run so that a resumed run answers as an uninterrupted one.
    pub fn stream(&self) -> Option<Pcg64Mcg> {
        match self {
            AffordanceSource::Oracle(o) => Some(o.stream().clone()),
            _ => None,
        }
    }

    pub fn set_stream(&mut self, stream: Pcg64Mcg) {
        if let AffordanceSource::Oracle(o) = self {
            o.set_stream(stream);
        }
    }
}

impl Affordances for AffordanceSource {
    #[inline]
    fn afforded(&mut self, state: StateCode) -> ActionMask {
        match self {
            AffordanceSource::None(s) => s.afforded(state),
            AffordanceSource::Oracle(s) => s.afforded(state),
            AffordanceSource::Table(s) => s.get(state),
            AffordanceSource::Other(s) => s.afforded(state),
        }
    }

    fn known(&mut self, state: StateCode) -> Option<ActionMask> {
        match self {
            AffordanceSource::Other(s) => s.known(state),
            _ => Some(self.afforded(state)),
        }
    }

    fn is_fixed(&self) -> bool {
        match self {
            AffordanceSource::None(s) => s.is_fixed(),
            AffordanceSource::Oracle(s) => s.is_fixed(),
            AffordanceSource::Table(s) => s.is_fixed(),
            AffordanceSource::Other(s) => s.is_fixed(),
        }
    }

    fn learned(&mut self) -> Option<Vec<u8>> {
        match self {
            AffordanceSource::Other(s) => s.learned(),
            _ => None,
        }
    }

    fn restore_learned(&mut self, bytes: &[u8]) -> Result<(), String> {
        match self {
            AffordanceSource::Other(s) => s.restore_learned(bytes),
            _ => Err("this source learns nothing to restore".into()),
        }
    }
}

fn is_zero(v: &u32) -> bool {
    *v == 0
}
