//! A split of the dataset by state: a state is in the test set or the training set, with all
//! its rows, so that test states are never seen in training; on a physical dataset, the same
//! by variation draw (episode), so that a model that memorised the draws scores nothing for it.

use serde::{Deserialize, Serialize};
use tabletop_grid::StateCode;

#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct StateSplit {
    /// Fraction of states held out, in (0, 1).
    pub test_fraction: f64,
    pub seed: u64,
}

impl Default for StateSplit {
    fn default() -> StateSplit {
        StateSplit {
            test_fraction: 0.2,
            seed: 0,
        }
    }
}

impl StateSplit {
    /// Whether `state` is held out: a hash of (seed, state), so the split needs no list and
    /// is the same for every model and dataset of a table.
    pub fn is_test(&self, state: StateCode) -> bool {
        self.holds_out(state.0)
    }

    /// Whether the variation draw of episode `episode` is held out: the same hash under
    /// another seed, so that held-out draws are not tied to held-out states.
    pub fn is_test_draw(&self, episode: u32) -> bool {
        StateSplit {
            seed: self.seed ^ DRAW_SEED,
            ..*self
        }
        .holds_out(episode as u64)
    }

    /// The validation fold a threshold may be chosen on: a fifth of the states, by the same
    /// hash under another seed (the training states of it are held out of the fit).
    pub fn validation(&self) -> StateSplit {
        StateSplit {
            test_fraction: 0.2,
            seed: self.seed ^ VALIDATION_SEED,
        }
    }

    fn holds_out(&self, key: u64) -> bool {
        let h = splitmix64(self.seed ^ splitmix64(key));
        ((h >> 11) as f64 / (1u64 << 53) as f64) < self.test_fraction
    }
}

/// Separates the draws' hash from the states'.
const DRAW_SEED: u64 = 0xD7A3_0000_0000_0001;
/// Separates the validation fold's hash from the held-out states'.
const VALIDATION_SEED: u64 = 0x7A11_DA7E_0000_0001;

fn splitmix64(x: u64) -> u64 {
    let mut z = x.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}
