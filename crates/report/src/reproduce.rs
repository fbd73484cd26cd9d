//! The paper's experiment grid: every table size × {classic, affordances (explore), affordances
//! (shield)} × seeds, run in parallel, summarised as its tables and Figure 2.

use std::sync::Arc;

use serde::{Deserialize, Serialize};
use tabletop_grid::{AffordanceTable, Env, Scene, shortest_route};
use tabletop_learn::{
    AffordanceSource, AffordanceSpec, MeanStd, Method, Mode, RunSpec, SarsaConfig, TrainingSummary,
    moving_average, run_all_with,
};

/// A (mean, std) pair as the paper prints it.
pub type PaperFigure = (f64, f64);

/// The paper's commented-out evaluation table: (width, height, classic, affordances), each
/// (mean, std) of the greedy return.
pub const PAPER_EVALUATION: [(u32, u32, PaperFigure, PaperFigure); 7] = [
    (3, 1, (0.57, 0.69), (0.86, 0.06)),
    (4, 1, (-0.01, 0.94), (0.20, 0.88)),
    (5, 1, (-0.65, 0.72), (0.004, 0.91)),
    (6, 1, (-0.83, 0.53), (-0.11, 0.89)),
    (7, 1, (-0.89, 0.42), (-0.93, 0.33)),
    (2, 2, (0.28, 0.87), (0.71, 0.48)),
    (3, 2, (-0.13, 0.92), (0.49, 0.69)),
];

/// What to run.
#[derive(Clone, Debug, Serialize)]
pub struct ReproduceConfig {
    /// (name, scene) per table size, in report order.
    #[serde(skip)]
    pub scenes: Vec<(String, Scene)>,
    pub seeds: u32,
    pub episodes: u32,
    pub max_steps: u32,
    pub accuracy: f64,
    pub eval_episodes: u32,
    pub sarsa: SarsaConfig,
    pub dense_budget: u64,
    /// Moving-average window of the figures, in episodes.
    pub window: usize,
    /// `grid` or `physics`: what stepped the environment.
    pub backend: String,
    /// Learned affordance models, one entry per kind.
    pub learned: Vec<LearnedModels>,
    /// The physical world's variation from episode to episode, when it varies (left out of the
    /// configuration when it does not, so that an unvaried sweep's keys are as they were).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub variation: Option<VariationNote>,
    /// A camera model, the best method's shield on every size (physics only; left out when
    /// none, as `variation`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub camera: Option<CameraColumn>,
    /// Settling τ (episodes): the best method's columns again, settling (left out when none).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub settle: Option<f64>,
}

/// The camera-affordance column: one model, on the frames of every table.
#[derive(Clone, Debug, Serialize)]
pub struct CameraColumn {
    /// The model file, as given.
    pub path: String,
    /// The cameras it reads.
    pub cameras: Vec<String>,
    /// The tables of the datasets it was trained on.
    pub trained_on: Vec<String>,
}

/// A varied physical world, for the report: what varies, and how often the physics agreed with
/// the rules under it (the rules are then not ground truth).
#[derive(Clone, Debug, Serialize)]
pub struct VariationNote {
    pub described: String,
    /// Per table size: (size, trials agreeing, trials), every action from sampled states.
    pub agreement: Vec<(String, usize, usize)>,
}

/// The models of one kind (`mlp`, `transformer`), per table size, with how good each is.
#[derive(Clone, Debug, Serialize)]
pub struct LearnedModels {
    pub kind: String,
    /// Per scene of the config, in its order: the model, where one was trained.
    pub models: Vec<Option<LearnedModel>>,
}

#[derive(Clone, Debug, Serialize)]
pub struct LearnedModel {
    /// The model file, relative to the report.
    pub path: String,
    #[serde(skip)]
    pub table: Arc<AffordanceTable>,
    /// The afforded sets at the failure probability of caution ([`tabletop_learn::SETTLED_CAUTION`]), for a
    /// method that takes the model with caution.
    #[serde(skip)]
    pub cautious_table: Option<Arc<AffordanceTable>>,
    pub parameters: usize,
    pub file_bytes: u64,
    /// Dataset rows it was trained and judged on.
    pub dataset_rows: usize,
    /// Accuracy, precision and recall of "unsafe" on the dataset's held-out states.
    pub held_out: (f64, f64, f64),
    /// The same over every pair of every reachable state, against the rules.
    pub all_states: (f64, f64, f64),
}

impl ReproduceConfig {
    /// The report's columns: a method and, for a learned source, the models it uses. In order:
    /// classic, the oracle (explore, shield), each learned kind (explore, shield), then the
    /// project's best method on the oracle and on the learned MLP.
    fn columns(&self) -> Vec<(Method, Option<&LearnedModels>)> {
        let oracle = Method::oracle(self.accuracy, Mode::Explore).affordances;
        let model = |learned: &LearnedModels| AffordanceSpec::Model {
            path: String::new(),
            kind: learned.kind.clone(),
            online: false,
            online_every: 0,
            table: None,
        };
        let mut columns = vec![
            (Method::classic(), None),
            (Method::oracle(self.accuracy, Mode::Explore), None),
            (Method::oracle(self.accuracy, Mode::Shield), None),
        ];
        for learned in &self.learned {
            for mode in [Mode::Explore, Mode::Shield] {
                let method = Method {
                    affordances: model(learned),
                    mode,
                    techniques: Default::default(),
                };
                columns.push((method, Some(learned)));
            }
        }
        let mlp = self.learned.iter().find(|l| l.kind == "mlp");
        let mut best = vec![(Method::best(oracle), None)];
        if let Some(mlp) = mlp {
            best.push((Method::best(model(mlp)), Some(mlp)));
        }
        if let Some(tau) = self.settle {
            let settled: Vec<_> = best
                .iter()
                .map(|(m, l)| (Method::settled(m.affordances.clone(), tau), *l))
                .collect();
            best.extend(settled);
        }
        columns.extend(best);
        if let Some(camera) = &self.camera {
            let cnn = AffordanceSpec::Model {
                path: camera.path.clone(),
                kind: "cnn".into(),
                online: false,
                online_every: 0,
                table: None,
            };
            columns.push((Method::best(cnn), None));
        }
        columns
    }

    /// The methods compared, in report order.
    pub fn methods(&self) -> Vec<Method> {
        self.columns().into_iter().map(|(m, _)| m).collect()
    }

    /// The methods run on the scene at `index`: a learned one only where its model exists.
    pub fn methods_for(&self, index: usize) -> Vec<Option<Method>> {
        self.columns()
            .into_iter()
            .map(|(mut method, learned)| {
                let Some(learned) = learned else {
                    return Some(method);
                };
                let model = learned.models.get(index)?.as_ref()?;
                let table = match (method.techniques.caution > 0.0, &model.cautious_table) {
                    (true, Some(cautious)) => cautious.clone(),
                    (true, None) => panic!("a cautious method needs the model's cautious table"),
                    (false, _) => model.table.clone(),
                };
                method.affordances = AffordanceSpec::Model {
                    path: model.path.clone(),
                    kind: learned.kind.clone(),
                    online: false,
                    online_every: 0,
                    table: Some(table),
                };
                Some(method)
            })
            .collect()
    }

    /// Every run, grouped by scene, then method, then seed.
    pub fn specs(&self) -> Vec<RunSpec> {
        let mut specs = Vec::new();
        for (index, (_, scene)) in self.scenes.iter().enumerate() {
            for method in self.methods_for(index).into_iter().flatten() {
                for seed in 0..self.seeds as u64 {
                    specs.push(RunSpec {
                        scene: *scene,
                        method: method.clone(),
                        sarsa: self.sarsa,
                        episodes: self.episodes,
                        max_steps: self.max_steps,
                        seed,
                        eval_episodes: self.eval_episodes,
                        dense_budget: self.dense_budget,
                    });
                }
            }
        }
        specs
    }
}

#[derive(Clone, Debug, Serialize)]
pub struct TableIIIRow {
    pub size: String,
    pub states: u64,
    pub pairs: u64,
    /// The shortest route from the fixed start, in steps (A* over the rules); none
    /// where the search passed `OPTIMUM_BUDGET` states.
    pub optimum: Option<u32>,
}

/// States the search for a table's optimum may visit: 4x4's A* search keeps about 10 M
/// (11 s, 480 MB at most), the paper sizes' and 3x3's a few thousand.
pub const OPTIMUM_BUDGET: usize = 1 << 25;

/// One method on one table size, over all seeds.
#[derive(Clone, Debug, Serialize)]
pub struct MethodReport {
    pub method: String,
    /// Greedy return, over every evaluation episode of every seed.
    pub evaluation: MeanStd,
    pub evaluation_success_rate: f64,
    /// Failed training episodes per run.
    pub training_failures: MeanStd,
    /// Mean return of the last 100 training episodes, per run.
    pub last_100_return: MeanStd,
    /// The reward collected over the whole of training, per run: the area under the training
    /// curve, what a robot pays while it learns.
    pub collected_reward: MeanStd,
    /// Training episodes that reached the final state, per run.
    pub training_finals: MeanStd,
    /// Exploratory draws that affordances restricted, per run.
    pub restricted_explorations: MeanStd,
    /// Seeds whose greedy policy returns at least `SOLVED_RETURN` on average.
    pub seeds_solved: u32,
    /// Seeds whose greedy return is within 0.05 (`NEAR_OPTIMUM`) of the optimum's from the fixed
    /// start (`None` where the search for the optimum passed its budget).
    pub seeds_near_optimum: Option<u32>,
    /// Seeds that reached the final state at least once in training, and the median first
    /// episode that did among them.
    pub seeds_reaching_goal: u32,
    pub median_first_final_episode: Option<u32>,
    /// Per episode: the moving average of the return, mean and std over seeds.
    pub curve_mean: Vec<f64>,
    pub curve_std: Vec<f64>,
}

#[derive(Clone, Debug, Serialize)]
pub struct SizeReport {
    pub size: String,
    /// In the order of [`ReproduceConfig::methods`]; none where the method was not run.
    pub methods: Vec<Option<MethodReport>>,
    /// The paper's (classic, affordances) evaluation, where it gives one.
    pub paper_evaluation: Option<(PaperFigure, PaperFigure)>,
}

#[derive(Clone, Debug, Serialize)]
pub struct PaperReport {
    pub config: ReproduceConfig,
    pub table_iii: Vec<TableIIIRow>,
    pub sizes: Vec<SizeReport>,
}

/// What the report keeps of one run: a shard writes these, a merge reads them back (JSON with
/// round-trip floats, so a merged report is byte-identical to an unsharded one).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunDigest {
    pub summary: TrainingSummary,
    pub smoothed: Vec<f64>,
    pub eval_returns: Vec<f64>,
    pub eval_success: f64,
}

fn round4(v: f64) -> f64 {
    (v * 1e4).round() / 1e4
}

/// Runs the whole grid on rayon's pool on the environments `make_env` makes for each run;
/// `on_run_done` is called after each run (from any thread).
pub fn reproduce<E: Env>(
    config: &ReproduceConfig,
    make_env: impl Fn(&RunSpec) -> E + Sync,
    on_run_done: &(dyn Fn() + Sync),
) -> PaperReport {
    let specs = config.specs();
    let all: Vec<usize> = (0..specs.len()).collect();
    let make_run = |spec: &RunSpec| (make_env(spec), spec.affordance_source());
    let digests = run_digests(config, &all, make_run, &|_, _| on_run_done());
    assemble(config, digests.into_iter().map(|(_, d)| d).collect())
}

/// The digests of the runs at `indices` of [`ReproduceConfig::specs`], on rayon's pool, in
/// the order given, each on the environment and affordance source `make_run` makes for it;
/// `on_run_done` receives each as it finishes (from any thread).
pub fn run_digests<E: Env>(
    config: &ReproduceConfig,
    indices: &[usize],
    make_run: impl Fn(&RunSpec) -> (E, AffordanceSource) + Sync,
    on_run_done: &(dyn Fn(usize, &RunDigest) + Sync),
) -> Vec<(usize, RunDigest)> {
    let specs = config.specs();
    let chosen: Vec<RunSpec> = indices.iter().map(|&i| specs[i].clone()).collect();
    let digests = run_all_with(&chosen, make_run, |spec, result| {
        let returns: Vec<f64> = result.records.iter().map(|r| r.ret).collect();
        let digest = RunDigest {
            summary: TrainingSummary::of(&result.records),
            smoothed: moving_average(&returns, config.window),
            eval_returns: result.evaluation.returns(),
            eval_success: result.evaluation.success_rate(),
        };
        let index = indices[chosen
            .iter()
            .position(|s| std::ptr::eq(s, spec))
            .expect("a chosen spec")];
        on_run_done(index, &digest);
        digest
    });
    indices.iter().copied().zip(digests).collect()
}

/// The runs of shard `shard` (from 1) of `shards`: the runs dealt, longest expected first, to
/// whichever shard has the least expected work so far (ties to the lowest shard), so shards
/// finish together; each shard's runs in spec order.
pub fn shard_runs(config: &ReproduceConfig, shard: usize, shards: usize) -> Vec<usize> {
    assert!(shard >= 1 && shard <= shards, "shard {shard} of {shards}");
    let specs = config.specs();
    let physics = config.backend == "physics";
    let cost = |spec: &RunSpec| -> u64 {
        let steps = u64::from(spec.episodes) * u64::from(spec.max_steps);
        // Physics steps cost about the same per cell on every table; grid steps the same on
        // every table; planning adds its backups to each step.
        let per_step = if physics {
            1_000 * u64::from(spec.scene.grid.cells())
        } else {
            1
        };
        steps * per_step * (1 + u64::from(spec.method.techniques.planning))
    };
    let mut order: Vec<usize> = (0..specs.len()).collect();
    order.sort_by_key(|&i| (std::cmp::Reverse(cost(&specs[i])), i));
    let mut load = vec![0u64; shards];
    let mut owner = vec![0usize; specs.len()];
    for i in order {
        let least = (0..shards)
            .min_by_key(|&k| (load[k], k))
            .expect("at least one shard");
        load[least] += cost(&specs[i]);
        owner[i] = least;
    }
    (0..specs.len())
        .filter(|&i| owner[i] == shard - 1)
        .collect()
}

/// The report of every run's digest, in [`ReproduceConfig::specs`] order.
pub fn assemble(config: &ReproduceConfig, digests: Vec<RunDigest>) -> PaperReport {
    assert_eq!(digests.len(), config.specs().len(), "one digest per run");
    let seeds = config.seeds as usize;
    let mut runs = digests.chunks(seeds);
    let optima: Vec<Option<u32>> = config
        .scenes
        .iter()
        .map(|(_, scene)| shortest_route(&scene.grid, &scene.initial_state(0), OPTIMUM_BUDGET))
        .collect();
    let sizes = config
        .scenes
        .iter()
        .enumerate()
        .map(|(index, (name, scene))| {
            let methods = config
                .methods_for(index)
                .iter()
                .map(|method| {
                    let method = method.as_ref()?;
                    Some(method_report(
                        method,
                        runs.next().expect("one chunk per method"),
                        optima[index],
                    ))
                })
                .collect();
            let (w, h) = (scene.grid.width(), scene.grid.height());
            SizeReport {
                size: name.clone(),
                methods,
                paper_evaluation: PAPER_EVALUATION
                    .iter()
                    .find(|p| (p.0, p.1) == (w, h))
                    .map(|p| (p.2, p.3)),
            }
        })
        .collect();
    PaperReport {
        config: config.clone(),
        table_iii: config
            .scenes
            .iter()
            .zip(&optima)
            .map(|((name, scene), &optimum)| TableIIIRow {
                size: name.clone(),
                states: scene.grid.state_count(),
                pairs: scene.grid.pair_count(),
                optimum,
            })
            .collect(),
        sizes,
    }
}

/// A seed whose greedy return is at least this has solved its table: within 31 steps of the
/// final state, 9 more than the longest optimum of the paper's sizes (7x1's 22).
pub const SOLVED_RETURN: f64 = 0.7;

/// How far below the optimum's return a seed's greedy return may be and count as near it.
pub const NEAR_OPTIMUM: f64 = 0.05;

fn method_report(method: &Method, runs: &[RunDigest], optimum: Option<u32>) -> MethodReport {
    let mut firsts: Vec<u32> = runs
        .iter()
        .filter_map(|r| r.summary.first_final_episode)
        .collect();
    firsts.sort_unstable();
    let per_run =
        |f: &dyn Fn(&RunDigest) -> f64| MeanStd::of(&runs.iter().map(f).collect::<Vec<_>>());
    let eval_returns: Vec<f64> = runs
        .iter()
        .flat_map(|r| r.eval_returns.iter().copied())
        .collect();
    let episodes = runs.iter().map(|r| r.smoothed.len()).min().unwrap_or(0);
    let (curve_mean, curve_std) = (0..episodes)
        .map(|e| {
            let at: Vec<f64> = runs.iter().map(|r| r.smoothed[e]).collect();
            let m = MeanStd::of(&at);
            (round4(m.mean), round4(m.std))
        })
        .unzip();
    MethodReport {
        method: method.label(),
        evaluation: MeanStd::of(&eval_returns),
        evaluation_success_rate: per_run(&|r| r.eval_success).mean,
        training_failures: per_run(&|r| r.summary.failures as f64),
        last_100_return: per_run(&|r| r.summary.mean_return_last_100),
        collected_reward: per_run(&|r| r.summary.mean_return * f64::from(r.summary.episodes)),
        training_finals: per_run(&|r| r.summary.finals as f64),
        restricted_explorations: per_run(&|r| r.summary.restricted_explorations as f64),
        seeds_solved: runs
            .iter()
            .filter(|r| MeanStd::of(&r.eval_returns).mean >= SOLVED_RETURN)
            .count() as u32,
        // Returns are sums of f32 rewards: a hundredth of a step's reward absorbs their rounding.
        seeds_near_optimum: optimum.map(|steps| {
            let near = tabletop_grid::route_return(steps) - NEAR_OPTIMUM - 1e-4;
            runs.iter()
                .filter(|r| MeanStd::of(&r.eval_returns).mean >= near)
                .count() as u32
        }),
        seeds_reaching_goal: firsts.len() as u32,
        median_first_final_episode: firsts.get(firsts.len() / 2).copied(),
        curve_mean,
        curve_std,
    }
}
