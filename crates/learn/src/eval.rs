//! Greedy evaluation of a learned Q-table.

use rand::SeedableRng;
use rand_pcg::Pcg64Mcg;
use serde::{Deserialize, Serialize};
use tabletop_grid::{ActionMask, Affordances, Env, StateCode};

use crate::episode::{EpisodeRecord, Outcome};
use crate::experience::Replanner;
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
/// keeps to the afforded set, as the shielded agent would act when deployed. A planning agent's
/// `replanner` plans its values again where the shield keeps out the pair they would take.
pub fn evaluate<E: Env, A: Affordances + ?Sized>(
    env: &mut E,
    q: &QTable,
    affordances: &mut A,
    mode: Mode,
    episodes: u32,
    seed: u64,
    mut replanner: Option<Replanner<'_>>,
) -> Evaluation {
    let stream = stream_seed(seed, EVAL_STREAM);
    let policy = EpsilonGreedy::new(0.0, mode, env.grid().all_actions());
    let mut rng = Pcg64Mcg::seed_from_u64(stream);
    let episodes = (0..episodes)
        .map(|episode| {
            let mut s = env.reset(episode_seed(stream, episode));
            if let Some(r) = replanner.as_mut() {
                r.start_episode();
            }
            let mut record = EpisodeRecord {
                episode,
                ret: 0.0,
                steps: 0,
                outcome: Outcome::Truncated,
                explorations: 0,
                restricted: 0,
            };
            loop {
                let a = match replanner.as_mut().filter(|_| mode != Mode::Explore) {
                    Some(r) => {
                        // The source is asked once a step, as without a replanner (a noisy
                        // oracle draws per query), and the choice draws as it would.
                        let afforded = affordances.afforded(s);
                        let values = r.values(q, s, afforded);
                        let mut asked = Asked(afforded);
                        policy.select(values.row(s), s, &mut asked, &mut rng).action
                    }
                    None => policy.select(q.row(s), s, affordances, &mut rng).action,
                };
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

/// A state's afforded set, already asked of the source.
struct Asked(ActionMask);

impl Affordances for Asked {
    fn afforded(&mut self, _state: StateCode) -> ActionMask {
        self.0
    }
}
