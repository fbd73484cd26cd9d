//! Eligibility traces for SARSA(λ) (Sutton & Barto, 2nd ed., §12.7), replacing traces (Singh &
//! Sutton 1996): a revisited pair's trace is reset to 1 rather than added to, so that a loop
//! does not inflate it.

use tabletop_grid::{Action, StateCode};

use crate::qtable::QTable;

/// Traces below this are dropped: their share of an update is negligible.
const CUTOFF: f32 = 1e-4;

/// The pairs with a non-negligible trace `e(s, a)`, empty at the start of each episode.
#[derive(Clone, Debug, Default)]
pub struct Traces {
    active: Vec<(StateCode, Action, f32)>,
}

impl Traces {
    pub fn new() -> Traces {
        Traces::default()
    }

    pub fn clear(&mut self) {
        self.active.clear();
    }

    pub fn len(&self) -> usize {
        self.active.len()
    }

    pub fn is_empty(&self) -> bool {
        self.active.is_empty()
    }

    /// One SARSA(λ) update for the TD error `δ = R + γ Q(S', A') − Q(S, A)`:
    /// `e(S, A) ← 1`; for every pair, `Q(s, a) ← Q(s, a) + α δ e(s, a)`, then
    /// `e(s, a) ← γ λ e(s, a)`.
    pub fn update(
        &mut self,
        q: &mut QTable,
        state: StateCode,
        action: Action,
        delta: f32,
        alpha: f32,
        gamma_lambda: f32,
    ) {
        match self
            .active
            .iter_mut()
            .find(|(s, a, _)| (*s, *a) == (state, action))
        {
            Some(entry) => entry.2 = 1.0,
            None => self.active.push((state, action, 1.0)),
        }
        for (s, a, e) in &mut self.active {
            *q.value_mut(*s, *a) += alpha * delta * *e;
            *e *= gamma_lambda;
        }
        self.active.retain(|&(_, _, e)| e >= CUTOFF);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use tabletop_grid::Grid;

    /// Two steps by hand, α = 0.5, γ = 0.9, λ = 0.8 (γλ = 0.72), Q all 0 at the start:
    /// step 1, (s0, GoRight) → s1, r = −0.01, A' = Clean: δ₁ = −0.01 + 0.9·0 − 0 = −0.01;
    ///   Q(s0, R) = 0.5·(−0.01)·1 = −0.005, then e(s0, R) = 0.72.
    /// step 2, (s1, Clean) → goal, r = 1, terminal: δ₂ = 1 − 0 = 1;
    ///   Q(s1, C) = 0.5·1·1 = 0.5; Q(s0, R) = −0.005 + 0.5·1·0.72 = 0.355.
    #[test]
    fn sarsa_lambda_by_hand() {
        let grid = Grid::new(3, 1).unwrap();
        let mut q = QTable::new(&grid, u64::MAX);
        let (s0, s1) = (StateCode(3), StateCode(4));
        let mut traces = Traces::new();
        traces.update(&mut q, s0, Action::GoRight, -0.01, 0.5, 0.72);
        assert_eq!(q.get(s0, Action::GoRight), -0.005);
        traces.update(&mut q, s1, Action::Clean, 1.0, 0.5, 0.72);
        assert_eq!(q.get(s1, Action::Clean), 0.5);
        assert!((q.get(s0, Action::GoRight) - 0.355).abs() < 1e-7);
        // A revisit replaces its trace: it is 1 again, not 1 + 0.72².
        traces.update(&mut q, s0, Action::GoRight, 0.0, 0.5, 0.72);
        let e = traces
            .active
            .iter()
            .find(|t| t.0 == s0)
            .map(|t| t.2)
            .unwrap();
        assert!((e - 0.72).abs() < 1e-7);
    }

    #[test]
    fn lambda_zero_is_one_step_sarsa() {
        let grid = Grid::new(3, 1).unwrap();
        let mut q = QTable::new(&grid, u64::MAX);
        let mut traces = Traces::new();
        traces.update(&mut q, StateCode(3), Action::GoRight, 1.0, 0.3, 0.0);
        assert_eq!(q.get(StateCode(3), Action::GoRight), 0.3);
        assert!(traces.is_empty());
    }
}
