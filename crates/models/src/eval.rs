//! How well a model tells unsafe pairs from safe ones: accuracy, and precision and recall of
//! "unsafe".

use serde::Serialize;
use tabletop_grid::{Action, AffordanceTable, StateCode};

use crate::dataset::Dataset;
use crate::error::ModelError;
use crate::model::AffordanceModel;
use crate::split::StateSplit;

/// Counts of predictions against labels, "unsafe" being the positive class.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
pub struct Confusion {
    pub true_unsafe: u64,
    pub false_unsafe: u64,
    pub true_safe: u64,
    pub false_safe: u64,
}

impl Confusion {
    pub fn add(&mut self, predicted_unsafe: bool, unsafe_: bool) {
        match (predicted_unsafe, unsafe_) {
            (true, true) => self.true_unsafe += 1,
            (true, false) => self.false_unsafe += 1,
            (false, false) => self.true_safe += 1,
            (false, true) => self.false_safe += 1,
        }
    }

    pub fn total(&self) -> u64 {
        self.true_unsafe + self.false_unsafe + self.true_safe + self.false_safe
    }

    pub fn accuracy(&self) -> f64 {
        ratio(self.true_unsafe + self.true_safe, self.total())
    }

    /// Of the pairs predicted unsafe, the share that are.
    pub fn precision(&self) -> f64 {
        ratio(self.true_unsafe, self.true_unsafe + self.false_unsafe)
    }

    /// Of the unsafe pairs, the share predicted unsafe.
    pub fn recall(&self) -> f64 {
        ratio(self.true_unsafe, self.true_unsafe + self.false_safe)
    }
}

/// 1 when there is nothing to count: no prediction was wrong.
fn ratio(a: u64, b: u64) -> f64 {
    if b == 0 { 1.0 } else { a as f64 / b as f64 }
}

/// A model judged on a dataset and on the rules.
#[derive(Clone, Debug, Serialize)]
pub struct Evaluation {
    /// Distinct (state, action) pairs of the held-out states, labelled by the dataset.
    pub held_out: Confusion,
    /// The same for the training states.
    pub training: Confusion,
    /// Every pair of every reachable state, labelled by the rules.
    pub all_states: Confusion,
    pub held_out_states: usize,
    pub training_states: usize,
    /// The model's afforded set of every reachable state, worked out for `all_states` and kept
    /// for whoever uses the model next.
    #[serde(skip)]
    pub table: AffordanceTable,
}

pub fn evaluate(
    model: &AffordanceModel,
    dataset: &Dataset,
    split: StateSplit,
) -> Result<Evaluation, ModelError> {
    let grid = model.grid();
    if grid != dataset.grid {
        return Err(ModelError::Mismatch(format!(
            "the model is for a {}x{} table, the dataset for {}x{}",
            grid.width(),
            grid.height(),
            dataset.grid.width(),
            dataset.grid.height()
        )));
    }
    let labelled = dataset.pairs();
    let pairs: Vec<(StateCode, Action)> = labelled.iter().map(|&(s, a, _)| (s, a)).collect();
    let predicted = model.predict_unsafe(&pairs)?;
    let (mut held_out, mut training) = (Confusion::default(), Confusion::default());
    let (mut held_out_states, mut training_states) = (Vec::new(), Vec::new());
    for (&(state, _, failed), &p) in labelled.iter().zip(&predicted) {
        if split.is_test(state) {
            held_out.add(p, failed);
            held_out_states.push(state);
        } else {
            training.add(p, failed);
            training_states.push(state);
        }
    }
    held_out_states.dedup();
    training_states.dedup();
    let table = model.tabulate()?;
    let mut all_states = Confusion::default();
    for state in grid.reachable_states() {
        let afforded = table.get(grid.encode(&state));
        let safe = grid.safe_actions(&state);
        for &action in grid.actions() {
            all_states.add(!afforded.contains(action), !safe.contains(action));
        }
    }
    Ok(Evaluation {
        held_out,
        training,
        all_states,
        held_out_states: held_out_states.len(),
        training_states: training_states.len(),
        table,
    })
}
