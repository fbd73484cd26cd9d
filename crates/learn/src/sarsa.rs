//! SARSA (Rummery & Niranjan 1994) as the paper uses it: on-policy TD control with ε-greedy
//! selection, optionally restricted by contextual affordances.

use rand::SeedableRng;
use rand_pcg::Pcg64Mcg;
use serde::{Deserialize, Serialize};
use tabletop_grid::{Affordances, Env, StateCode};

use crate::episode::{EpisodeRecord, Observer, Outcome};
use crate::experience::{Agent, Experience, Replanner, Shielded, Techniques};
use crate::policy::{EpsilonGreedy, Mode};
use crate::qtable::{QTable, Rows};
use crate::seed::{episode_seed, stream_seed};

/// Seed streams of a run.
pub(crate) const AGENT_STREAM: u64 = 1;
pub(crate) const AFFORDANCE_STREAM: u64 = 2;
pub(crate) const EVAL_STREAM: u64 = 3;

/// The paper's hyper-parameters.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SarsaConfig {
    /// Learning rate α.
    pub alpha: f64,
    /// Discount γ.
    pub gamma: f64,
    /// Exploration rate ε.
    pub epsilon: f64,
}

impl Default for SarsaConfig {
    fn default() -> Self {
        SarsaConfig {
            alpha: 0.3,
            gamma: 0.9,
            epsilon: 0.1,
        }
    }
}

impl SarsaConfig {
    /// Checks each parameter's range; the message names it.
    pub fn validate(&self) -> Result<(), String> {
        let checks = [
            (
                "alpha",
                self.alpha,
                "(0, 1]",
                self.alpha > 0.0 && self.alpha <= 1.0,
            ),
            (
                "gamma",
                self.gamma,
                "[0, 1]",
                (0.0..=1.0).contains(&self.gamma),
            ),
            (
                "epsilon",
                self.epsilon,
                "[0, 1]",
                (0.0..=1.0).contains(&self.epsilon),
            ),
        ];
        for (name, value, range, ok) in checks {
            if !ok {
                return Err(format!(
                    "{name} = {value} is out of range: expected {range}"
                ));
            }
        }
        Ok(())
    }
}

/// What a [`Learner`] needs, beside its Q-table and configuration, to go on where it stopped:
/// the episodes it has run and its random stream.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LearnerState {
    pub episodes: u32,
    pub rng: Pcg64Mcg,
}

/// A SARSA agent: its Q-table, its selection rule and its random stream, and what it keeps of
/// its experience when it uses techniques beyond the paper's.
pub struct Learner {
    pub q: QTable,
    pub config: SarsaConfig,
    policy: EpsilonGreedy,
    mode: Mode,
    rng: Pcg64Mcg,
    seed: u64,
    episodes: u32,
    experience: Option<Box<Experience>>,
}

impl Learner {
    /// A fresh agent for `env`'s table (or one continuing from `q`), seeded with the run's seed.
    pub fn new(q: QTable, config: SarsaConfig, mode: Mode, env: &impl Env, seed: u64) -> Learner {
        Learner {
            q,
            config,
            policy: EpsilonGreedy::new(config.epsilon, mode, env.grid().all_actions()),
            mode,
            rng: Pcg64Mcg::seed_from_u64(stream_seed(seed, AGENT_STREAM)),
            seed,
            episodes: 0,
            experience: None,
        }
    }

    /// The same agent using `techniques` (none: the paper's SARSA) in episodes of at most
    /// `max_steps` steps. An adaptive shield keeps a model even with no technique.
    pub fn with_techniques(mut self, techniques: Techniques, max_steps: u32) -> Learner {
        self.experience = (!techniques.is_paper() || self.mode == Mode::Adaptive)
            .then(|| Box::new(Experience::new(techniques, max_steps)));
        self
    }

    /// What the agent keeps of its experience, if it uses any technique.
    pub fn experience(&self) -> Option<&Experience> {
        self.experience.as_deref()
    }

    /// Goes on with a saved experience (with [`Learner::resume`]).
    pub fn set_experience(&mut self, experience: Experience) {
        self.experience = Some(Box::new(experience));
    }

    /// The afforded set the agent acts on, from `source`: corrected by experience in adaptive
    /// mode, as the deployed policy uses it.
    pub fn shielded<'a, A: Affordances + ?Sized>(
        &'a self,
        source: &'a mut A,
        grid: &tabletop_grid::Grid,
    ) -> Shielded<'a, A> {
        Shielded {
            source,
            model: self
                .experience
                .as_deref()
                .filter(|_| self.mode == Mode::Adaptive)
                .map(|e| &e.model),
            all: grid.all_actions(),
            vote: self
                .experience
                .as_deref()
                .filter(|e| e.techniques.vote)
                .map(|_| grid.cells()),
            votes: None,
        }
    }

    /// At the end of training: a planning agent takes its values from its model
    /// ([`Experience::consolidate`]); any other keeps its Q-table.
    pub fn consolidate(&mut self) {
        if let Some(e) = self
            .experience
            .as_deref()
            .filter(|e| e.techniques.planning > 0)
        {
            e.consolidate(&mut self.q, self.config.gamma as f32);
        }
    }

    /// What plans a planning agent's consolidated values (after [`Learner::consolidate`]) again
    /// where its shield keeps out the pair they would take ([`Replanner`]); none for an agent
    /// that does not plan.
    pub fn replanner(&self, grid: &tabletop_grid::Grid) -> Option<Replanner<'_>> {
        self.experience
            .as_deref()
            .and_then(|e| e.replanner(grid, self.config.gamma as f32))
    }

    /// Episodes run so far.
    pub fn episodes(&self) -> u32 {
        self.episodes
    }

    /// Its progress, to save beside the Q-table.
    pub fn state(&self) -> LearnerState {
        LearnerState {
            episodes: self.episodes,
            rng: self.rng.clone(),
        }
    }

    /// Goes on from a saved `state`: the next episode is the one an uninterrupted run would run.
    pub fn resume(mut self, state: LearnerState) -> Learner {
        self.episodes = state.episodes;
        self.rng = state.rng;
        self
    }

    /// One episode of SARSA.
    pub fn run_episode<E: Env, A: Affordances + ?Sized, O: Observer + ?Sized>(
        &mut self,
        env: &mut E,
        affordances: &mut A,
        observer: &mut O,
    ) -> EpisodeRecord {
        let episode = Episode {
            policy: self.policy,
            // Q-values are f32: a dense 7x1 table stays at 4 MB.
            alpha: self.config.alpha as f32,
            gamma: self.config.gamma as f32,
            rng: self.rng.clone(),
            record: EpisodeRecord {
                episode: self.episodes,
                ret: 0.0,
                steps: 0,
                outcome: Outcome::Truncated,
                explorations: 0,
                restricted: 0,
            },
        };
        if let Some(experience) = &mut self.experience {
            let mut record = episode.record;
            let mut rng = episode.rng;
            let agent = Agent {
                q: &mut self.q,
                policy: episode.policy,
                mode: self.mode,
                alpha: episode.alpha,
                gamma: episode.gamma,
                rng: &mut rng,
            };
            let seed = episode_seed(self.seed, self.episodes);
            experience.run_episode(agent, seed, &mut record, env, affordances, observer);
            self.rng = rng;
            self.episodes += 1;
            observer.on_episode(&record);
            return record;
        }
        let s = env.reset(episode_seed(self.seed, self.episodes));
        // The loop is compiled for each kind of table: dense rows of the paper's 5 or 7 actions,
        // a width known at compile time, else the table's own lookups.
        let (record, rng) = if let Some(mut rows) = self.q.dense_rows::<5>() {
            episode.run(&mut rows, s, env, affordances, observer)
        } else if let Some(mut rows) = self.q.dense_rows::<7>() {
            episode.run(&mut rows, s, env, affordances, observer)
        } else {
            episode.run(&mut self.q, s, env, affordances, observer)
        };
        self.rng = rng;
        self.episodes += 1;
        observer.on_episode(&record);
        record
    }
}

/// What one episode needs besides the Q-table, the environment and the affordances.
struct Episode {
    policy: EpsilonGreedy,
    alpha: f32,
    gamma: f32,
    rng: Pcg64Mcg,
    record: EpisodeRecord,
}

impl Episode {
    /// SARSA from `s` until the episode ends, read top to bottom as in the paper; returns the
    /// record and the agent's stream where the episode left it.
    ///
    /// Compiled apart for each kind of table, so that each copy gets the whole step inlined.
    /// The fields become locals, so that the stream's state stays in registers through the loop.
    #[inline(never)]
    fn run<Q: Rows, E: Env, A: Affordances + ?Sized, O: Observer + ?Sized>(
        self,
        q: &mut Q,
        mut s: StateCode,
        env: &mut E,
        affordances: &mut A,
        observer: &mut O,
    ) -> (EpisodeRecord, Pcg64Mcg) {
        let Episode {
            policy,
            alpha,
            gamma,
            mut rng,
            mut record,
        } = self;
        let mut choice = policy.select(q.row(s), s, affordances, &mut rng);
        loop {
            let a = choice.action;
            record.explorations += choice.explored as u32;
            record.restricted += choice.restricted as u32;

            let step = env.step(a);
            observer.on_step(s, a, &step);
            let (r, s_next) = (step.reward, step.observation);
            record.ret += r as f64;
            record.steps += 1;

            // Q(s_t, a_t) ← Q(s_t, a_t) + α [r_{t+1} + γ Q(s_{t+1}, a_{t+1}) − Q(s_t, a_t)],
            // where a terminal s_{t+1} has no successor value.
            let q_next = if step.terminated {
                0.0
            } else {
                let row = q.row(s_next);
                choice = policy.select(row, s_next, affordances, &mut rng);
                row[choice.action.index()]
            };
            let q_sa = q.value_mut(s, a);
            *q_sa += alpha * (r + gamma * q_next - *q_sa);

            if step.terminated || step.truncated {
                record.outcome = Outcome::of(step.info.status);
                break;
            }
            s = s_next;
        }
        (record, rng)
    }
}

/// Trains for `episodes` episodes and returns the per-episode records.
pub fn train<E: Env, A: Affordances + ?Sized, O: Observer + ?Sized>(
    learner: &mut Learner,
    env: &mut E,
    affordances: &mut A,
    episodes: u32,
    observer: &mut O,
) -> Vec<EpisodeRecord> {
    (0..episodes)
        .map(|_| learner.run_episode(env, affordances, observer))
        .collect()
}
