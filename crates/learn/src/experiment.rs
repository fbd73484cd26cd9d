//! Independent runs of the grid backend, one per (scene, method, seed), in parallel.

use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use tabletop_grid::{Env, GridEnv, Scene};

use crate::episode::{EpisodeRecord, NoObserver, Observer};
use crate::eval::{Evaluation, evaluate};
use crate::experience::Techniques;
use crate::oracle::OracleNoise;
use crate::policy::Mode;
use crate::qtable::QTable;
use crate::sarsa::{Learner, SarsaConfig, train};
use crate::source::{AffordanceSource, AffordanceSpec};

/// How a run learns: its affordance source, where affordances restrict the choice, and the
/// techniques beyond the paper's it uses.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Method {
    pub affordances: AffordanceSpec,
    pub mode: Mode,
    #[serde(default, skip_serializing_if = "Techniques::is_paper")]
    pub techniques: Techniques,
}

/// The failure probability from which [`Method::settled`] takes a learned model's pair as
/// unsafe until seen safe (measured on the paper's sizes, 10 seeds: 0.05 left 6.2 failures a
/// run on 3x2, 0.02 5.0, 0.01 4.3; 0.005 cost 3x2 0.02 of return).
pub const SETTLED_CAUTION: f64 = 0.01;

impl Method {
    /// The paper's classic SARSA.
    pub fn classic() -> Method {
        Method {
            affordances: AffordanceSpec::None,
            mode: Mode::Explore,
            techniques: Techniques::default(),
        }
    }

    /// The paper's affordances method (Algorithm 2), or its shielded variant, with a fixed-noise
    /// oracle of the given accuracy.
    pub fn oracle(accuracy: f64, mode: Mode) -> Method {
        Method {
            affordances: AffordanceSpec::Oracle {
                accuracy,
                noise: OracleNoise::Fixed,
            },
            mode,
            techniques: Techniques::default(),
        }
    }

    /// The project's best method on `affordances`: frontier exploration, prioritized sweeping
    /// ([`Techniques::BEST`]) and the adaptive shield.
    pub fn best(affordances: AffordanceSpec) -> Method {
        Method {
            affordances,
            mode: Mode::Adaptive,
            techniques: Techniques::BEST,
        }
    }

    /// The best method settling after `tau` episodes ([`Techniques::settle`]), its search
    /// estimating the steps to the goal by the objects' model ([`Techniques::objects_model`]),
    /// its failures kept by the objects' placement, and a learned source's answers taken with
    /// caution ([`SETTLED_CAUTION`]).
    pub fn settled(affordances: AffordanceSpec, tau: f64) -> Method {
        let learned = matches!(affordances, AffordanceSpec::Model { .. });
        let mut method = Method::best(affordances);
        method.techniques.settle = tau;
        method.techniques.objects_model = true;
        method.techniques.failures_by_objects = true;
        method.techniques.caution = if learned { SETTLED_CAUTION } else { 0.0 };
        method
    }

    /// `classic`, `affordances (explore)`, `affordances (shield)`, `mlp (explore)`; with
    /// techniques, `frontier + sweeping 20 (oracle, adaptive)`.
    pub fn label(&self) -> String {
        if !self.techniques.is_paper() {
            let source = match &self.affordances {
                AffordanceSpec::None => "none",
                AffordanceSpec::Oracle { .. } => "oracle",
                AffordanceSpec::Model {
                    kind,
                    online,
                    online_every,
                    ..
                } if *online => &format!("online {kind}{}", every_label(*online_every)),
                AffordanceSpec::Model { kind, .. } => kind,
            };
            return format!(
                "{} ({source}, {})",
                self.techniques.label(),
                self.mode.name()
            );
        }
        match &self.affordances {
            AffordanceSpec::None => "classic".into(),
            AffordanceSpec::Oracle { .. } => format!("affordances ({})", self.mode.name()),
            AffordanceSpec::Model {
                kind,
                online,
                online_every,
                ..
            } if *online => {
                format!(
                    "online {kind}{} ({})",
                    every_label(*online_every),
                    self.mode.name()
                )
            }
            AffordanceSpec::Model { kind, .. } => format!("{kind} ({})", self.mode.name()),
        }
    }

    /// Checks the method's options together; the message names the option at fault.
    pub fn validate(&self) -> Result<(), String> {
        self.affordances.validate()?;
        self.techniques.validate(self.mode)?;
        if self.mode == Mode::Adaptive && self.affordances == AffordanceSpec::None {
            return Err(
                "mode = adaptive corrects an affordance source, but affordances = none: give an oracle or a model".into(),
            );
        }
        let learned = matches!(self.affordances, AffordanceSpec::Model { .. });
        if self.techniques.caution > 0.0 && !learned {
            return Err(
                "caution sets how sure a learned model must be: it needs affordances = model:FILE"
                    .into(),
            );
        }
        Ok(())
    }
}

/// One grid-backend run.
#[derive(Clone, Debug)]
pub struct RunSpec {
    pub scene: Scene,
    pub method: Method,
    pub sarsa: SarsaConfig,
    pub episodes: u32,
    pub max_steps: u32,
    pub seed: u64,
    /// Greedy episodes after training.
    pub eval_episodes: u32,
    /// Largest dense Q-table, in bytes.
    pub dense_budget: u64,
}

/// What a run produced.
#[derive(Clone, Debug)]
pub struct RunResult {
    pub records: Vec<EpisodeRecord>,
    pub evaluation: Evaluation,
    pub q: QTable,
}

impl RunSpec {
    /// Trains, then evaluates the greedy policy.
    pub fn run(&self) -> RunResult {
        self.run_observed(&mut NoObserver)
    }

    /// [`RunSpec::run`], with `observer` watching training.
    pub fn run_observed<O: Observer + ?Sized>(&self, observer: &mut O) -> RunResult {
        self.run_on(&mut GridEnv::new(self.scene, self.max_steps), observer)
    }

    /// A fresh agent for this run on `env`: its Q-table stored as the run's visits need.
    pub fn learner(&self, env: &impl Env) -> Learner {
        let visits = u64::from(self.episodes) * u64::from(self.max_steps);
        let q = QTable::for_run(&self.scene.grid, self.dense_budget, visits);
        Learner::new(q, self.sarsa, self.method.mode, env, self.seed)
            .with_techniques(self.method.techniques, self.max_steps)
    }

    /// Trains on `env` (any backend of this spec's scene), then evaluates the greedy policy.
    pub fn run_on<E: Env, O: Observer + ?Sized>(&self, env: &mut E, observer: &mut O) -> RunResult {
        self.run_with(env, self.affordance_source(), observer)
    }

    /// This run's affordance source, seeded from its seed.
    pub fn affordance_source(&self) -> AffordanceSource {
        self.method
            .affordances
            .build_for_run(self.scene.grid, self.seed)
    }

    /// [`RunSpec::run_on`] with an affordance source made with the environment (a camera
    /// model's, which reads the frames the environment renders).
    pub fn run_with<E: Env, O: Observer + ?Sized>(
        &self,
        env: &mut E,
        mut affordances: AffordanceSource,
        observer: &mut O,
    ) -> RunResult {
        let grid = self.scene.grid;
        let mut learner = self.learner(env);
        let records = train(&mut learner, env, &mut affordances, self.episodes, observer);
        learner.consolidate();
        let evaluation = evaluate(
            env,
            &learner.q,
            &mut learner.shielded(&mut affordances, &grid),
            self.method.mode,
            self.eval_episodes,
            self.seed,
            learner.replanner(&grid),
        );
        RunResult {
            records,
            evaluation,
            q: learner.q,
        }
    }
}

/// Runs every spec on rayon's pool and maps each result with `keep` (so that large Q-tables
/// can be dropped early); the output is in the order of `specs`, whatever the thread count.
pub fn run_all<T: Send>(
    specs: &[RunSpec],
    keep: impl Fn(&RunSpec, RunResult) -> T + Sync,
) -> Vec<T> {
    run_all_on(specs, |spec| GridEnv::new(spec.scene, spec.max_steps), keep)
}

/// [`run_all`] on environments made by `make_env` for each spec (in its worker thread).
pub fn run_all_on<E: Env, T: Send>(
    specs: &[RunSpec],
    make_env: impl Fn(&RunSpec) -> E + Sync,
    keep: impl Fn(&RunSpec, RunResult) -> T + Sync,
) -> Vec<T> {
    run_all_with(
        specs,
        |spec| (make_env(spec), spec.affordance_source()),
        keep,
    )
}

/// [`run_all`] on an environment and its affordance source, made together by `make_run` for
/// each spec (in its worker thread).
pub fn run_all_with<E: Env, T: Send>(
    specs: &[RunSpec],
    make_run: impl Fn(&RunSpec) -> (E, AffordanceSource) + Sync,
    keep: impl Fn(&RunSpec, RunResult) -> T + Sync,
) -> Vec<T> {
    specs
        .par_iter()
        .map(|spec| {
            let (mut env, source) = make_run(spec);
            keep(spec, spec.run_with(&mut env, source, &mut NoObserver))
        })
        .collect()
}

/// An online learner's update cadence in a label, when not its default.
fn every_label(every: u32) -> String {
    if every == 0 {
        String::new()
    } else {
        format!(" every {every}")
    }
}
