//! What the models see of a state and an action: the decoded state as flags and one-hot cells.

use tabletop_grid::{Action, Grid, StateCode};

/// Length of [`state_features`]: the grid's features of a state.
pub fn state_width(grid: &Grid) -> usize {
    grid.feature_count()
}

/// Appends the state's features to `out`.
pub fn state_features(grid: &Grid, state: StateCode, out: &mut Vec<f32>) {
    let start = out.len();
    out.resize(start + grid.feature_count(), 0.0);
    grid.write_features(state, &mut out[start..]);
}

/// Appends a one-hot of `action` over the grid's actions.
pub fn action_features(grid: &Grid, action: Action, out: &mut Vec<f32>) {
    let start = out.len();
    out.resize(start + grid.action_count(), 0.0);
    out[start + action.index()] = 1.0;
}
