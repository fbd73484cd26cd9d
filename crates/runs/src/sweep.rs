//! A sweep: the paper's experiments, every table size × method × seed, as `tabletop reproduce`
//! runs them — whole, as one shard of many, or merged from shards — and as the Python package
//! drives them. Each finished run is saved as `runs/NNNNN.json`, keyed by the sweep.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use anyhow::{Context, Result, anyhow};
use rayon::prelude::*;
use tabletop_grid::{Grid, GridEnv};
use tabletop_learn::{AffordanceSource, AffordanceSpec, Method, RunSpec, SarsaConfig};
use tabletop_models::{Dataset, ModelKind, TrainConfig, TrainReport, evaluate};
use tabletop_physics::VariationConfig;
use tabletop_report::{
    CameraColumn, LearnedModel, LearnedModels, PaperReport, ReproduceConfig, RunDigest,
    VariationNote, assemble, run_digests, shard_runs,
};
use tabletop_robot::{Agreement, WorldBuilder, trials};

use crate::backend::AnyEnv;
use crate::camera_source::run_environment;
use crate::dataset::Rows;
use crate::model_file::{read_model, save_model};
use crate::output::{write_atomic, write_png};
use crate::scene_file::{LoadedScene, PAPER_SCENES, paper_scene};
use crate::sensing::Eyes;

/// What a sweep runs: the options of `tabletop reproduce` that define it.
#[derive(Clone, Debug)]
pub struct SweepOptions {
    /// Table sizes; the paper's seven when None.
    pub sizes: Option<Vec<String>>,
    pub seeds: u32,
    pub episodes: u32,
    pub max_steps: u32,
    pub accuracy: f64,
    pub eval_episodes: u32,
    /// Moving-average window of the figures, in episodes.
    pub window: usize,
    /// `grid` or `physics`.
    pub backend: String,
    pub sarsa: SarsaConfig,
    /// Learned model kinds by name (`mlp`, `transformer`), or `["none"]`.
    pub learned: Vec<String>,
    /// Sizes that get a learned MLP; every paper size when None.
    pub learned_sizes: Option<Vec<String>>,
    pub transformer_sizes: Vec<String>,
    pub model_steps: Option<u64>,
    /// The physical world's variation (physics only; none when None).
    pub variation: Option<VariationConfig>,
    /// A camera model file, the best method's shield in a column of its own (physics only).
    pub camera_model: Option<String>,
    /// Settling τ: the best method's columns again, settling after τ episodes.
    pub settle: Option<f64>,
}

/// Where a sweep's learned models are: trained into `dir` and reused when they match, or,
/// `shipped`, only read from it (a missing or stale one is an error).
#[derive(Clone, Debug)]
pub struct ModelsDir {
    pub dir: PathBuf,
    pub shipped: bool,
}

/// A sweep ready to run: its configuration with the learned models, its scenes checked.
pub struct Sweep {
    pub config: ReproduceConfig,
    builders: Vec<Option<WorldBuilder>>,
    /// The scenes, varied as the sweep says: a camera model's runs render them.
    scenes: Vec<LoadedScene>,
    keys: Vec<String>,
}

/// `WxH` as a grid.
pub fn parse_size(s: &str) -> Result<Grid> {
    let bad = || anyhow!("table size `{s}` is not WxH, such as 3x1 or 2x2");
    let (w, h) = s.split_once('x').ok_or_else(bad)?;
    let (w, h) = (w.parse().map_err(|_| bad())?, h.parse().map_err(|_| bad())?);
    Grid::new(w, h).map_err(|e| anyhow!("table size `{s}`: {e}"))
}

impl Sweep {
    /// Checks the options, trains (or reads) the learned models — on the caller's rayon pool,
    /// `progress(done, total)` after each — and checks each physics scene once.
    pub fn prepare(
        options: &SweepOptions,
        models: &ModelsDir,
        progress: &(dyn Fn(usize, usize) + Sync),
    ) -> Result<Sweep> {
        if !(0.0..=1.0).contains(&options.accuracy) {
            anyhow::bail!(
                "--accuracy {} is out of range: expected a number in [0, 1]",
                options.accuracy
            );
        }
        let sizes = options
            .sizes
            .clone()
            .unwrap_or_else(|| PAPER_SCENES.iter().map(|(n, _)| n.to_string()).collect());
        let mut loaded = sizes
            .iter()
            .map(|s| paper_scene(s))
            .collect::<Result<Vec<_>>>()?;
        let variation = options.variation.clone().filter(|v| !v.is_off());
        if let Some(v) = &variation {
            if options.backend != "physics" {
                anyhow::bail!("--variation varies the physical world: it needs --backend physics");
            }
            for l in &mut loaded {
                l.file.physics.variation = v.clone();
            }
        }
        let scenes = sizes
            .iter()
            .cloned()
            .zip(loaded.iter().map(|l| l.scene))
            .collect();
        let mut config = ReproduceConfig {
            scenes,
            seeds: options.seeds,
            episodes: options.episodes,
            max_steps: options.max_steps,
            accuracy: options.accuracy,
            eval_episodes: options.eval_episodes,
            sarsa: options.sarsa,
            dense_budget: tabletop_learn::DEFAULT_DENSE_BUDGET,
            window: options.window,
            backend: options.backend.clone(),
            learned: Vec::new(),
            variation: None,
            camera: None,
            settle: options.settle,
        };
        if let Some(tau) = options.settle
            && !(tau > 0.0 && tau.is_finite())
        {
            anyhow::bail!("--settle {tau} is out of range: expected a number of episodes > 0");
        }
        if let Some(path) = &options.camera_model {
            config.camera = Some(camera_column(path, &options.backend, &loaded)?);
        }
        let kinds = learned_kinds(&options.learned)?;
        for (flag, list) in [
            (
                "--learned-sizes",
                options.learned_sizes.as_deref().unwrap_or_default(),
            ),
            ("--transformer-sizes", &options.transformer_sizes),
        ] {
            for size in list {
                parse_size(size).map_err(|e| anyhow!("{flag}: {e}"))?;
            }
        }
        config.learned = learn_models(options, models, &config, &kinds, progress)?;
        // Each physics scene is checked (its arm loaded, every cell within reach) once, up front.
        let builders = match options.backend.as_str() {
            "physics" => loaded
                .iter()
                .map(|l| l.physics().map(Some))
                .collect::<Result<Vec<_>>>()?,
            _ => vec![None; loaded.len()],
        };
        if let Some(v) = &variation {
            config.variation = Some(VariationNote {
                described: v.describe(),
                agreement: sizes
                    .iter()
                    .zip(&builders)
                    .map(|(size, b)| {
                        let builder = b.as_ref().expect("a physics sweep has builders");
                        let tally = measured_agreement(builder).total;
                        (size.clone(), tally.agree, tally.trials)
                    })
                    .collect(),
            });
        }
        let specs = config.specs();
        let config_crc = crc32fast::hash(serde_json::to_string(&config)?.as_bytes());
        let size_of = |spec: &RunSpec| {
            let at = config.scenes.iter().position(|(_, s)| *s == spec.scene);
            config.scenes[at.expect("a scene of the config")].0.clone()
        };
        let keys = specs
            .iter()
            .enumerate()
            .map(|(i, spec)| run_key(config_crc, i, spec, &size_of(spec)))
            .collect();
        Ok(Sweep {
            config,
            builders,
            scenes: loaded,
            keys,
        })
    }

    /// How many runs the sweep has.
    pub fn runs(&self) -> usize {
        self.keys.len()
    }

    /// The key of run `index`, which its saved file must carry.
    pub fn key(&self, index: usize) -> &str {
        &self.keys[index]
    }

    /// The runs of shard `shard` (from 1) of `shards`.
    pub fn shard(&self, shard: usize, shards: usize) -> Vec<usize> {
        shard_runs(&self.config, shard, shards)
    }

    /// Runs `indices` on the caller's rayon pool; `on_done` gets each as it finishes.
    pub fn run(
        &self,
        indices: &[usize],
        on_done: &(dyn Fn(usize, &RunDigest) + Sync),
    ) -> Vec<(usize, RunDigest)> {
        let make_run = |spec: &RunSpec| -> (AnyEnv, AffordanceSource) {
            let at = self
                .config
                .scenes
                .iter()
                .position(|(_, s)| *s == spec.scene)
                .expect("a scene of the config");
            if is_camera_model(&spec.method) {
                return run_environment(
                    "physics",
                    &self.scenes[at],
                    spec.max_steps,
                    &spec.method,
                    spec.seed,
                )
                .expect("the camera model was checked on every scene");
            }
            let env = match &self.builders[at] {
                None => AnyEnv::Grid(GridEnv::new(spec.scene, spec.max_steps)),
                Some(builder) => AnyEnv::Physics(Box::new(
                    tabletop_robot::PhysicsEnv::new(builder.clone(), spec.scene, spec.max_steps)
                        .expect("the scene was checked"),
                )),
            };
            (env, spec.affordance_source())
        };
        run_digests(&self.config, indices, make_run, on_done)
    }

    /// The report of every run's digest, in run order.
    pub fn report(&self, digests: Vec<RunDigest>) -> PaperReport {
        assemble(&self.config, digests)
    }
}

/// Whether `method` reads a camera model (whose runs render what it reads).
fn is_camera_model(method: &Method) -> bool {
    matches!(&method.affordances, AffordanceSpec::Model { kind, .. } if kind == "cnn")
}

/// The camera column of `--camera-model PATH`: a camera model, checked on every scene.
fn camera_column(path: &str, backend: &str, scenes: &[LoadedScene]) -> Result<CameraColumn> {
    if backend != "physics" {
        anyhow::bail!(
            "--camera-model {path}: a camera model reads what the arm sees: it needs --backend physics"
        );
    }
    let model = read_model(Path::new(path))?;
    if model.kind() != ModelKind::Cnn {
        anyhow::bail!(
            "--camera-model {path} is a {} model: expected a camera model (`tabletop affordances train --model cnn`)",
            model.kind().name()
        );
    }
    for scene in scenes {
        let renderer = scene.renderer(&scene.physics()?)?;
        Eyes::for_model(&renderer, model.cameras(), path)
            .with_context(|| format!("--camera-model on {}", scene.source))?;
    }
    let report: Option<TrainReport> = serde_json::from_value(model.info.training.clone()).ok();
    let trained_on = match report {
        Some(r) if !r.tables.is_empty() => r.tables,
        _ => vec![format!("{}x{}", model.info.width, model.info.height)],
    };
    Ok(CameraColumn {
        path: path.to_string(),
        cameras: model.cameras().iter().map(|c| c.name.clone()).collect(),
        trained_on,
    })
}

/// States sampled to measure a varied world's agreement with the rules.
const AGREEMENT_SAMPLES: usize = 40;

/// The agreement of `builder`'s varied physics with the rules: every action from
/// [`AGREEMENT_SAMPLES`] reachable states (a fixed sample), each trial with its own draw.
fn measured_agreement(builder: &WorldBuilder) -> Agreement {
    let all: Vec<_> = builder.grid.reachable_states().collect();
    let step = all.len().div_ceil(AGREEMENT_SAMPLES).max(1);
    let states: Vec<_> = all.into_iter().step_by(step).collect();
    Agreement::of(&trials(builder, &states, 0))
}

/// Writes a report's figures, `report.md` and `report.json` into `out`; returns the Markdown.
pub fn write_report(out: &Path, report: &PaperReport) -> Result<String> {
    for size in &report.sizes {
        for (suffix, figure) in report.figures(size) {
            let path = out.join(format!("figure_{}{suffix}.png", size.size));
            write_png(&path, &figure, (1200, 600))?;
        }
    }
    let markdown = report.to_markdown();
    write_atomic(&out.join("report.md"), markdown.as_bytes())?;
    write_atomic(
        &out.join("report.json"),
        serde_json::to_string_pretty(report)?.as_bytes(),
    )?;
    Ok(markdown)
}

/// `runs/NNNNN.json`: one finished run of a sweep, keyed by the sweep's configuration.
#[derive(serde::Serialize, serde::Deserialize)]
struct RunFile {
    /// CRC-32 of the sweep's configuration (as report.json gives it) and the run's place in it.
    key: String,
    digest: RunDigest,
}

fn run_key(config_crc: u32, index: usize, spec: &RunSpec, size: &str) -> String {
    format!(
        "{}/{config_crc:08x}/{index}/{size}/{}/seed {}",
        env!("CARGO_PKG_VERSION"),
        spec.method.label(),
        spec.seed
    )
}

pub fn run_path(dir: &std::path::Path, index: usize) -> PathBuf {
    dir.join("runs").join(format!("{index:05}.json"))
}

/// The run in `dir` at `index`, if it is there and belongs to this sweep.
pub fn read_run(dir: &std::path::Path, index: usize, key: &str) -> Option<RunDigest> {
    let text = std::fs::read_to_string(run_path(dir, index)).ok()?;
    parse_run(&text, key)
}

/// A run file's digest, if the text is one and belongs to the sweep keyed `key`.
pub fn parse_run(text: &str, key: &str) -> Option<RunDigest> {
    let file: RunFile = serde_json::from_str(text).ok()?;
    (file.key == key).then_some(file.digest)
}

/// The text of a run file.
pub fn run_text(key: &str, digest: &RunDigest) -> String {
    let file = RunFile {
        key: key.to_string(),
        digest: digest.clone(),
    };
    serde_json::to_string(&file).expect("a run file serialises")
}

pub fn write_run(dir: &std::path::Path, index: usize, key: &str, digest: &RunDigest) -> Result<()> {
    write_atomic(&run_path(dir, index), run_text(key, digest).as_bytes())
}

pub fn learned_kinds(names: &[String]) -> Result<Vec<ModelKind>> {
    if names == ["none"] {
        return Ok(Vec::new());
    }
    names
        .iter()
        .map(|n| match ModelKind::parse(n) {
            Some(kind) if kind != ModelKind::Cnn => Ok(kind),
            _ => Err(anyhow::anyhow!(
                "--learned `{n}` is not a model kind of the grid: expected mlp, transformer or none (a cnn learns from a physical dataset's frames)"
            )),
        })
        .collect()
}

/// Datasets and models of the learned methods, per kind and size: a classic SARSA run's
/// dataset of each table (seed 1000, apart from the evaluated seeds), then each kind trained on
/// it in parallel, or read back from --out/models when it was trained so before.
fn learn_models(
    options: &SweepOptions,
    models: &ModelsDir,
    config: &ReproduceConfig,
    kinds: &[ModelKind],
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<Vec<LearnedModels>> {
    if kinds.is_empty() {
        return Ok(Vec::new());
    }
    let shipped = models.shipped;
    let dir = models.dir.clone();
    std::fs::create_dir_all(&dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let sizes_of = |kind: ModelKind| -> Vec<usize> {
        (0..config.scenes.len())
            .filter(|&i| {
                let size = &config.scenes[i].0;
                match kind {
                    ModelKind::Transformer => options.transformer_sizes.contains(size),
                    _ => match &options.learned_sizes {
                        Some(sizes) => sizes.contains(size),
                        None => PAPER_SCENES.iter().any(|(name, _)| name == size),
                    },
                }
            })
            .collect()
    };
    let mut learned_at: Vec<usize> = kinds.iter().flat_map(|&k| sizes_of(k)).collect();
    learned_at.sort_unstable();
    learned_at.dedup();
    let datasets: Vec<(usize, Dataset)> = learned_at
        .iter()
        .map(|&i| {
            let (name, scene) = &config.scenes[i];
            let spec = RunSpec {
                scene: *scene,
                method: Method::classic(),
                sarsa: config.sarsa,
                episodes: config.episodes,
                max_steps: config.max_steps,
                seed: 1000,
                eval_episodes: 1,
                dense_budget: config.dense_budget,
            };
            let mut rows = Rows::new(scene.grid, None);
            spec.run_on(&mut GridEnv::new(*scene, spec.max_steps), &mut rows);
            if !shipped {
                write_atomic(&dir.join(format!("{name}.csv")), rows.csv.as_bytes())?;
            }
            Ok((i, rows.dataset()))
        })
        .collect::<Result<_>>()?;
    let jobs: Vec<(ModelKind, usize, &Dataset)> = kinds
        .iter()
        .flat_map(|&k| {
            let at = sizes_of(k);
            datasets
                .iter()
                .filter(move |(i, _)| at.contains(i))
                .map(move |(i, d)| (k, *i, d))
        })
        .collect();
    let total = jobs.len();
    let done = std::sync::atomic::AtomicUsize::new(0);
    let trained: Vec<Result<LearnedModel>> = jobs
        .par_iter()
        .map(|&(kind, index, dataset)| {
            let name = format!("{}-{}.safetensors", config.scenes[index].0, kind.name());
            let path = dir.join(&name);
            let mut train_config = TrainConfig::default_for(kind);
            if let Some(steps) = options.model_steps {
                train_config.steps = steps as usize;
            }
            let cached = read_model(&path).ok().filter(|m| {
                serde_json::from_value::<TrainReport>(m.info.training.clone()).is_ok_and(|r| {
                    r.config.steps == train_config.steps && r.rows == dataset.rows.len()
                }) && m.grid() == dataset.grid
            });
            let mut model = match cached {
                Some(model) => model,
                None if shipped => anyhow::bail!(
                    "--models: {} is missing or was trained on other data or steps: make the models with the same options first (an unsharded run, or one with --shard 1/1)",
                    path.display()
                ),
                None => {
                    let model =
                        tabletop_models::train(kind, dataset, &train_config, &mut |_, _| {})?;
                    save_model(&model, &path)?;
                    model
                }
            };
            let e = evaluate(&model, dataset, train_config.split)?;
            // The settled MLP column takes the model's answers with caution: its own table.
            let cautious_table = match (kind, config.settle) {
                (ModelKind::Mlp, Some(_)) => {
                    let threshold = model.info.threshold;
                    model.info.threshold = tabletop_learn::SETTLED_CAUTION as f32;
                    let cautious = model.tabulate();
                    model.info.threshold = threshold;
                    Some(Arc::new(cautious?))
                }
                _ => None,
            };
            let triple = |c: tabletop_models::Confusion| (c.accuracy(), c.precision(), c.recall());
            progress(done.fetch_add(1, std::sync::atomic::Ordering::SeqCst) + 1, total);
            Ok(LearnedModel {
                path: format!("models/{name}"),
                table: Arc::new(e.table),
                cautious_table,
                parameters: model.info.parameters,
                file_bytes: std::fs::metadata(&path)?.len(),
                dataset_rows: dataset.rows.len(),
                held_out: triple(e.held_out),
                all_states: triple(e.all_states),
            })
        })
        .collect();
    let mut trained = trained.into_iter();
    kinds
        .iter()
        .map(|kind| {
            let mut models = vec![None; config.scenes.len()];
            for i in sizes_of(*kind) {
                models[i] = Some(trained.next().expect("one per job")?);
            }
            Ok(LearnedModels {
                kind: kind.name().to_string(),
                models,
            })
        })
        .collect()
}
