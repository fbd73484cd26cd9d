//! The paper's synthetic affordances: the true safe set, with each label wrong with
//! probability `1 − accuracy`.

use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64Mcg;
use serde::{Deserialize, Serialize};
use tabletop_grid::{ActionMask, Affordances, Grid, StateCode};

use crate::seed::mix;

/// When an oracle's wrong labels are drawn.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum OracleNoise {
    /// Once per (state, action) for the whole run, as in a generated dataset.
    #[default]
    Fixed,
    /// Anew at each query.
    PerQuery,
}

impl OracleNoise {
    pub fn name(self) -> &'static str {
        match self {
            OracleNoise::Fixed => "fixed",
            OracleNoise::PerQuery => "per-query",
        }
    }

    pub fn parse(s: &str) -> Result<OracleNoise, String> {
        match s {
            "fixed" => Ok(OracleNoise::Fixed),
            "per-query" => Ok(OracleNoise::PerQuery),
            _ => Err(format!(
                "unknown oracle noise `{s}`: expected fixed or per-query"
            )),
        }
    }
}

/// Affordances from the true rules ([`Grid::safe_actions`]), each (state, action) label flipped
/// with probability `1 − accuracy`.
///
/// A label is flipped when a 16-bit uniform draw falls below `(1 − accuracy) · 2^16`, so the
/// error rate is exact to 1/65,536; one 64-bit hash or draw serves four actions.
#[derive(Clone, Debug)]
pub struct Oracle {
    grid: Grid,
    accuracy: f64,
    /// `round((1 − accuracy) · 2^16)`: a 16-bit draw below it flips the label.
    flip_below: u32,
    noise: OracleNoise,
    seed: u64,
    rng: Pcg64Mcg,
}

impl Oracle {
    /// `accuracy` in `[0, 1]`; `seed` fixes the wrong labels (or their stream, per query).
    pub fn new(grid: Grid, accuracy: f64, noise: OracleNoise, seed: u64) -> Oracle {
        debug_assert!((0.0..=1.0).contains(&accuracy));
        Oracle {
            grid,
            accuracy,
            flip_below: ((1.0 - accuracy) * 65536.0).round() as u32,
            noise,
            seed: mix(seed),
            rng: Pcg64Mcg::seed_from_u64(seed),
        }
    }

    pub fn accuracy(&self) -> f64 {
        self.accuracy
    }

    /// The stream per-query noise draws from, to save and restore with a run.
    pub fn stream(&self) -> &Pcg64Mcg {
        &self.rng
    }

    pub fn set_stream(&mut self, stream: Pcg64Mcg) {
        self.rng = stream;
    }
}

impl Affordances for Oracle {
    #[inline]
    fn afforded(&mut self, state: StateCode) -> ActionMask {
        let truth = self.grid.safe_actions(&self.grid.decode_fields(state));
        if self.flip_below == 0 {
            return truth;
        }
        let actions = self.grid.action_count();
        let mut flips = 0u8;
        for word in 0..actions.div_ceil(4) {
            let draws = match self.noise {
                // Fixed by (seed, state, word): the same labels for the whole run.
                OracleNoise::Fixed => mix(self.seed ^ (state.0 << 1 | word as u64)),
                OracleNoise::PerQuery => self.rng.next_u64(),
            };
            for k in 0..4.min(actions - 4 * word) {
                let draw = (draws >> (16 * k)) as u16 as u32;
                flips |= ((draw < self.flip_below) as u8) << (4 * word + k);
            }
        }
        ActionMask::from_bits(truth.bits() ^ flips)
    }

    fn is_fixed(&self) -> bool {
        self.noise == OracleNoise::Fixed || self.flip_below == 0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn agreement(oracle: &mut Oracle, grid: &Grid, queries: u32) -> f64 {
        let (mut right, mut total) = (0u64, 0u64);
        for _ in 0..queries {
            for state in grid.reachable_states() {
                let code = grid.encode(&state);
                let truth = grid.safe_actions(&state);
                let got = oracle.afforded(code);
                for &a in grid.actions() {
                    right += (truth.contains(a) == got.contains(a)) as u64;
                    total += 1;
                }
            }
        }
        right as f64 / total as f64
    }

    #[test]
    fn perfect_oracle_is_the_true_safe_set() {
        let grid = Grid::new(3, 2).unwrap();
        let mut oracle = Oracle::new(grid, 1.0, OracleNoise::Fixed, 3);
        assert_eq!(agreement(&mut oracle, &grid, 1), 1.0);
    }

    #[test]
    fn accuracy_is_the_fraction_of_right_labels() {
        let grid = Grid::new(2, 2).unwrap();
        for noise in [OracleNoise::Fixed, OracleNoise::PerQuery] {
            let mut oracle = Oracle::new(grid, 0.9, noise, 11);
            let acc = agreement(&mut oracle, &grid, 3);
            assert!((acc - 0.9).abs() < 0.01, "{noise:?}: {acc}");
        }
    }

    #[test]
    fn fixed_noise_answers_the_same_and_per_query_does_not() {
        let grid = Grid::new(3, 1).unwrap();
        let codes: Vec<_> = grid.reachable_states().map(|s| grid.encode(&s)).collect();
        let mut fixed = Oracle::new(grid, 0.7, OracleNoise::Fixed, 5);
        let first: Vec<_> = codes.iter().map(|&c| fixed.afforded(c)).collect();
        let again: Vec<_> = codes.iter().map(|&c| fixed.afforded(c)).collect();
        assert_eq!(first, again);
        let mut per_query = Oracle::new(grid, 0.7, OracleNoise::PerQuery, 5);
        let first: Vec<_> = codes.iter().map(|&c| per_query.afforded(c)).collect();
        let again: Vec<_> = codes.iter().map(|&c| per_query.afforded(c)).collect();
        assert_ne!(first, again);
    }
}
