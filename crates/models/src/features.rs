//! What the models see of a state and an action: the decoded state as flags and one-hot cells.

use tabletop_grid::{Action, Grid, Object, StateCode};

/// Length of [`state_features`]: dirty flags, one-hot arm, cup and sponge cells, one-hot held
/// object (none, cup, sponge).
pub fn state_width(grid: &Grid) -> usize {
    4 * grid.cells() as usize + 3
}

/// Appends the state's features to `out`.
pub fn state_features(grid: &Grid, state: StateCode, out: &mut Vec<f32>) {
    let s = grid.decode_fields(state);
    let n = grid.cells() as usize;
    let start = out.len();
    out.resize(start + state_width(grid), 0.0);
    let f = &mut out[start..];
    for (c, flag) in f[..n].iter_mut().enumerate() {
        *flag = s.is_dirty(c as u8) as u8 as f32;
    }
    f[n + s.arm as usize] = 1.0;
    f[2 * n + s.cup as usize] = 1.0;
    f[3 * n + s.sponge as usize] = 1.0;
    let held = match s.held {
        None => 0,
        Some(Object::Cup) => 1,
        Some(Object::Sponge) => 2,
    };
    f[4 * n + held] = 1.0;
}

/// Appends a one-hot of `action` over the grid's actions.
pub fn action_features(grid: &Grid, action: Action, out: &mut Vec<f32>) {
    let start = out.len();
    out.resize(start + grid.action_count(), 0.0);
    out[start + action.index()] = 1.0;
}
