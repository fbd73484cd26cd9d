//! The decoded state as flags: what agents that cannot take a one-hot of the state code see
//! (the learned affordance models, the Python package's `observation="features"`).

use crate::grid::Grid;
use crate::state::{Object, StateCode};

impl Grid {
    /// Length of [`Grid::write_features`]: dirty flags, one-hot arm, cup and sponge cells,
    /// one-hot held object (none, cup, sponge).
    pub fn feature_count(&self) -> usize {
        4 * self.cells() as usize + 3
    }

    /// Writes the features of `state` into `out` (of [`Grid::feature_count`] elements), as 0
    /// and 1 of any type that converts from `bool`.
    pub fn write_features<T: From<bool> + Copy>(&self, state: StateCode, out: &mut [T]) {
        let s = self.decode_fields(state);
        let n = self.cells() as usize;
        assert_eq!(out.len(), self.feature_count(), "feature buffer length");
        out.fill(T::from(false));
        for (c, flag) in out[..n].iter_mut().enumerate() {
            *flag = T::from(s.is_dirty(c as u8));
        }
        out[n + s.arm as usize] = T::from(true);
        out[2 * n + s.cup as usize] = T::from(true);
        out[3 * n + s.sponge as usize] = T::from(true);
        let held = match s.held {
            None => 0,
            Some(Object::Cup) => 1,
            Some(Object::Sponge) => 2,
        };
        out[4 * n + held] = T::from(true);
    }
}

#[cfg(test)]
mod tests {
    use crate::{Grid, Object, State};

    #[test]
    fn features_are_the_decoded_fields() {
        let grid = Grid::new(3, 1).unwrap();
        let state = State {
            dirty: 0b101,
            arm: 1,
            cup: 1,
            sponge: 2,
            held: Some(Object::Cup),
        };
        let mut out = vec![0u8; grid.feature_count()];
        grid.write_features(grid.encode(&state), &mut out);
        assert_eq!(out, [1, 0, 1, 0, 1, 0, 0, 1, 0, 0, 0, 1, 0, 1, 0]);
    }
}
