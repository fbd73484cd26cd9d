//! Greedy evaluation of a learned Q-table.

use rand::SeedableRng;
use rand_pcg::Pcg64Mcg;
use serde::{Deserialize, Serialize};
use tabletop_grid::{Affordances, Env};

use crate::episode::{EpisodeRecord, Outcome};
use crate::metrics::MeanStd;
use crate::policy::{EpsilonGreedy, Mode};
use crate::qtable::QTable;
use crate::sarsa::EVAL_STREAM;
use crate::seed::{episode_seed, stream_seed};

/// The greedy policy's episodes.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Evaluation {
    pub episodes: Vec<EpisodeRecord>,
}

impl Evaluation {
    pub fn returns(&self) -> Vec<f64> {
        self.episodes.iter().map(|e| e.ret).collect()
    }

    pub fn mean_std(&self) -> MeanStd {
        MeanStd::of(&self.returns())
    }

    fn rate(&self, outcome: Outcome) -> f64 {
        let hits = self
            .episodes
            .iter()
            .filter(|e| e.outcome == outcome)
            .count();
        hits as f64 / self.episodes.len().max(1) as f64
    }

    /// Share of episodes that reached the final state.
    pub fn success_rate(&self) -> f64 {
        self.rate(Outcome::Final)
    }

    pub fn failure_rate(&self) -> f64 {
        self.rate(Outcome::Failed)
    }
}

/// Plays the greedy policy (ε = 0) of `q` for `episodes` episodes. Ties are broken at random
/// from `seed`; random placements are drawn from it too. In [`Mode::Shield`] the greedy choice
/// keeps to the afforded set, as the shielded agent would act when deployed.
pub fn evaluate<E: Env, A: Affordances + ?Sized>(
    env: &mut E,
    q: &QTable,
    affordances: &mut A,
    mode: Mode,
    episodes: u32,
    seed: u64,
) -> Evaluation {
    let stream = stream_seed(seed, EVAL_STREAM);
    let policy = EpsilonGreedy::new(0.0, mode, env.grid().all_actions());
    let mut rng = Pcg64Mcg::seed_from_u64(stream);
    let episodes = (0..episodes)
        .map(|episode| {
            let mut s = env.reset(episode_seed(stream, episode));
            let mut record = EpisodeRecord {
                episode,
                ret: 0.0,
                steps: 0,
                outcome: Outcome::Truncated,
                explorations: 0,
                restricted: 0,
            };
            loop {
                let a = policy.select(q.row(s), s, affordances, &mut rng).action;
                let step = env.step(a);
                record.ret += step.reward as f64;
                record.steps += 1;
                if step.terminated || step.truncated {
                    record.outcome = Outcome::of(step.info.status);
                    return record;
                }
                s = step.observation;
            }
        })
        .collect();
    Evaluation { episodes }
}
