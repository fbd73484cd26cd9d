//! ε-greedy action selection: the paper's Algorithm 1, its Algorithm 2 with affordances, and a
//! preemptive shield.

use rand::distr::{Bernoulli, Distribution};
use rand::{Rng, RngExt};
use serde::{Deserialize, Serialize};
use tabletop_grid::{Action, ActionMask, Affordances, StateCode};

/// Where the afforded set `A_s` restricts the choice.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Mode {
    /// The paper's Algorithm 2: only the random (exploratory) branch draws from `A_s`; the
    /// greedy branch takes the max over all actions.
    #[default]
    Explore,
    /// Both branches keep to `A_s`: a preemptive shield, as in safe-RL work. Not in the paper.
    Shield,
    /// A shield whose `A_s` experience corrects: a pair seen safe is afforded, one seen to fail
    /// is not; when no afforded untried action is in reach before the goal is found, the
    /// frontier explorer tries forbidden ones (a wrong label may block the only way). Not in the
    /// paper.
    Adaptive,
}

impl Mode {
    pub fn name(self) -> &'static str {
        match self {
            Mode::Explore => "explore",
            Mode::Shield => "shield",
            Mode::Adaptive => "adaptive",
        }
    }

    pub fn parse(s: &str) -> Result<Mode, String> {
        match s {
            "explore" => Ok(Mode::Explore),
            "shield" => Ok(Mode::Shield),
            "adaptive" => Ok(Mode::Adaptive),
            _ => Err(format!(
                "unknown mode `{s}`: expected explore, shield or adaptive"
            )),
        }
    }
}

/// The action chosen and how.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Choice {
    pub action: Action,
    /// Drawn by the random branch.
    pub explored: bool,
    /// A random draw from an `A_s` smaller than the full action set.
    pub restricted: bool,
}

/// ε-greedy selection over one row of a Q-table.
#[derive(Clone, Copy, Debug)]
pub struct EpsilonGreedy {
    explore: Bernoulli,
    mode: Mode,
    all: ActionMask,
}

impl EpsilonGreedy {
    /// `epsilon` in `[0, 1]`; `all` is the table's action set.
    pub fn new(epsilon: f64, mode: Mode, all: ActionMask) -> EpsilonGreedy {
        EpsilonGreedy {
            explore: Bernoulli::new(epsilon).expect("epsilon is checked to lie in [0, 1]"),
            mode,
            all,
        }
    }

    /// The same with ε = 0: the greedy choice, every time.
    pub fn greedy(&self) -> EpsilonGreedy {
        EpsilonGreedy {
            explore: Bernoulli::new(0.0).expect("0 is a probability"),
            ..*self
        }
    }

    /// Algorithm 2 (Algorithm 1 when every action is afforded): with probability ε a uniform
    /// draw from `A_s`, else the greedy action. An empty `A_s` stands for all actions.
    #[inline(always)]
    pub fn select<A: Affordances + ?Sized, R: Rng + ?Sized>(
        &self,
        q_row: &[f32],
        state: StateCode,
        affordances: &mut A,
        rng: &mut R,
    ) -> Choice {
        if self.explore.sample(rng) {
            let a_s = self.afforded(state, affordances);
            let action = a_s
                .nth(rng.random_range(0..a_s.len() as u32) as usize)
                .expect("A_s is not empty");
            Choice {
                action,
                explored: true,
                restricted: a_s != self.all,
            }
        } else {
            let candidates = match self.mode {
                Mode::Explore => self.all,
                // An adaptive shield's source comes corrected by the caller.
                Mode::Shield | Mode::Adaptive => self.afforded(state, affordances),
            };
            Choice {
                action: greedy(q_row, candidates, rng),
                explored: false,
                restricted: false,
            }
        }
    }

    /// `A_s` within this table's actions, or all of them when the source affords none.
    #[inline]
    fn afforded<A: Affordances + ?Sized>(
        &self,
        state: StateCode,
        affordances: &mut A,
    ) -> ActionMask {
        let a_s = affordances.afforded(state).intersect(self.all);
        if a_s.is_empty() { self.all } else { a_s }
    }
}

/// `argmax_a Q(s, a)` over `candidates` (not empty), ties broken uniformly at random.
#[inline(always)]
pub fn greedy<R: Rng + ?Sized>(q_row: &[f32], candidates: ActionMask, rng: &mut R) -> Action {
    // Rows have 5 or 7 values; a fixed length lets the compiler unroll the reductions.
    let ties = match q_row.len() {
        5 => best_actions::<5>(q_row.try_into().unwrap(), candidates),
        7 => best_actions::<7>(q_row.try_into().unwrap(), candidates),
        n => panic!("a Q-table row has 5 or 7 actions, not {n}"),
    };
    let pick = match ties.len() {
        1 => 0,
        n => rng.random_range(0..n as u32) as usize,
    };
    ties.nth(pick).expect("candidates is not empty")
}

/// The candidates whose value is the best among candidates.
#[inline(always)]
fn best_actions<const N: usize>(q_row: &[f32; N], candidates: ActionMask) -> ActionMask {
    let bits = candidates.bits();
    // Every action is a candidate in the greedy branch of Algorithm 2: the row as it is. Else
    // non-candidates drop out as −∞ (Q-values are finite), off the dependency chain of the max.
    let v: [f32; N] = if u32::from(bits) == (1 << N) - 1 {
        *q_row
    } else {
        std::array::from_fn(|i| {
            if bits >> i & 1 == 1 {
                q_row[i]
            } else {
                f32::NEG_INFINITY
            }
        })
    };
    // A pairwise tree: log2(N) levels of `maxss` instead of a chain of N.
    let max = |a: f32, b: f32| if a > b { a } else { b };
    let mut level = v;
    let mut width = N;
    while width > 1 {
        let half = width.div_ceil(2);
        for i in 0..width / 2 {
            level[i] = max(level[i], level[i + half]);
        }
        width = half;
    }
    let best = level[0];
    // No value exceeds the max, so `>=` finds the ties: one flag to test, where `==` takes two.
    let mut ties = 0u8;
    for (i, &value) in v.iter().enumerate() {
        ties |= ((value >= best) as u8) << i;
    }
    ActionMask::from_bits(ties)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_pcg::Pcg64Mcg;

    #[test]
    fn greedy_takes_the_max_and_breaks_ties_uniformly() {
        let mut rng = Pcg64Mcg::seed_from_u64(1);
        let all = ActionMask::first(5);
        assert_eq!(
            greedy(&[0.0, 0.5, -1.0, 0.2, 0.1], all, &mut rng),
            Action::PutDown
        );
        let mut counts = [0u32; 5];
        for _ in 0..30_000 {
            counts[greedy(&[0.3, 0.0, 0.3, 0.3, -0.1], all, &mut rng).index()] += 1;
        }
        assert_eq!((counts[1], counts[4]), (0, 0));
        for &c in &[counts[0], counts[2], counts[3]] {
            assert!((9_000..11_000).contains(&c), "{counts:?}");
        }
    }

    struct Only(ActionMask);
    impl Affordances for Only {
        fn afforded(&mut self, _: StateCode) -> ActionMask {
            self.0
        }
    }

    #[test]
    fn exploration_draws_from_the_afforded_set_and_greedy_ignores_it() {
        let mut rng = Pcg64Mcg::seed_from_u64(2);
        let all = ActionMask::first(5);
        let safe: ActionMask = [Action::GoLeft, Action::GoRight].into_iter().collect();
        let q = [1.0, 0.0, 0.0, 0.0, 0.0];
        let explore = EpsilonGreedy::new(1.0, Mode::Explore, all);
        for _ in 0..1000 {
            let c = explore.select(&q, StateCode(0), &mut Only(safe), &mut rng);
            assert!(safe.contains(c.action) && c.explored && c.restricted);
        }
        let exploit = EpsilonGreedy::new(0.0, Mode::Explore, all);
        let c = exploit.select(&q, StateCode(0), &mut Only(safe), &mut rng);
        assert_eq!(c.action, Action::PickUp);
        let shield = EpsilonGreedy::new(0.0, Mode::Shield, all);
        let c = shield.select(&q, StateCode(0), &mut Only(safe), &mut rng);
        assert!(safe.contains(c.action));
        // An empty A_s stands for every action, and such a draw is not restricted.
        let c = explore.select(&q, StateCode(0), &mut Only(ActionMask::EMPTY), &mut rng);
        assert!(!c.restricted);
    }
}
