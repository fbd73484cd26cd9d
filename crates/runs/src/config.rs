//! A training run's resolved configuration, written as `config.toml` beside its outputs, and the
//! options it is built from (the command line's flags, the Python package's keywords).

use std::path::{Path, PathBuf};
use std::sync::Arc;

use anyhow::{Context, Result, anyhow, bail};
use serde::{Deserialize, Serialize};
use tabletop_grid::Grid;
use tabletop_learn::{
    AffordanceSpec, DEFAULT_DENSE_BUDGET, Exploration, Method, Mode, OracleNoise, RunSpec,
    SarsaConfig, Techniques,
};

use crate::backend::BACKENDS;
use crate::scene_file::{LoadedScene, SceneFile};

/// Version of the `config.toml` layout.
pub const CONFIG_FORMAT: u32 = 1;

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunConfig {
    pub format: u32,
    pub backend: String,
    /// Where the scene was read from; `scene` below is what was read, with defaults filled in.
    pub scene_path: String,
    pub seed: u64,
    pub episodes: u32,
    pub max_steps: u32,
    pub eval_episodes: u32,
    pub dense_budget_bytes: u64,
    pub method: Method,
    pub sarsa: SarsaConfig,
    pub scene: SceneFile,
}

impl RunConfig {
    /// The configuration of `spec` on `scene` with `backend`.
    pub fn new(backend: &str, scene: &LoadedScene, spec: &RunSpec) -> RunConfig {
        RunConfig {
            format: CONFIG_FORMAT,
            backend: backend.to_string(),
            scene_path: scene.source.clone(),
            seed: spec.seed,
            episodes: spec.episodes,
            max_steps: spec.max_steps,
            eval_episodes: spec.eval_episodes,
            dense_budget_bytes: spec.dense_budget,
            method: spec.method.clone(),
            sarsa: spec.sarsa,
            scene: scene.resolved(),
        }
    }

    /// The run it describes, on `scene`.
    pub fn spec(&self, scene: &LoadedScene) -> RunSpec {
        RunSpec {
            scene: scene.scene,
            method: self.method.clone(),
            sarsa: self.sarsa,
            episodes: self.episodes,
            max_steps: self.max_steps,
            seed: self.seed,
            eval_episodes: self.eval_episodes,
            dense_budget: self.dense_budget_bytes,
        }
    }

    pub fn to_toml(&self) -> String {
        toml::to_string(self).expect("a run config serialises")
    }

    pub fn read(path: &Path) -> Result<RunConfig> {
        let text = std::fs::read_to_string(path)
            .with_context(|| format!("cannot read {}", path.display()))?;
        let source = path.display().to_string();
        let (mut config, grid) = RunConfig::parse(&text, &source)?;
        load_affordances(&mut config.method, grid)
            .map_err(|e| anyhow!("{source}: method.affordances: {e}"))?;
        Ok(config)
    }

    /// A run's `config.toml` from its text, checked; a model it names is not loaded yet.
    /// `source` names the file in messages.
    pub fn parse(text: &str, source: &str) -> Result<(RunConfig, Grid)> {
        let config: RunConfig =
            toml::from_str(text).map_err(|e| anyhow!("{source}: {}", e.message().trim()))?;
        if config.format != CONFIG_FORMAT {
            bail!(
                "{source}: config format {} is not supported: this build reads format {CONFIG_FORMAT}",
                config.format
            );
        }
        let table = &config.scene.table;
        let grid = Grid::new(table.width, table.height)
            .map_err(|e| anyhow!("{source}: scene.table: {e}"))?;
        config
            .method
            .validate()
            .map_err(|e| anyhow!("{source}: method.{e}"))?;
        Ok((config, grid))
    }

    /// The scene as the run resolved it; paths in it stay relative to the original file's folder.
    pub fn loaded_scene(&self) -> Result<LoadedScene> {
        let mut loaded = crate::scene_file::from_file(&self.scene_path, self.scene.clone())?;
        if let Some(dir) = Path::new(&self.scene_path).parent().filter(|d| d.is_dir()) {
            loaded.dir = dir.to_path_buf();
        }
        Ok(loaded)
    }
}

/// What `--affordances` and `affordances=` accept.
pub const AFFORDANCE_SOURCES: &str = "none, oracle or model:FILE (a model from `tabletop affordances train`); on the physics backend also online or online:FILE (a camera model that learns from the run's own outcomes, fresh or from FILE)";

/// Checks an affordance source's name: `none`, `oracle`, `model:FILE`, `online`,
/// `online:FILE`.
pub fn parse_source(s: &str) -> Result<String, String> {
    let file = |prefix: &str| s.strip_prefix(prefix).is_some_and(|p| !p.is_empty());
    match s {
        "none" | "oracle" | "online" => Ok(s.to_string()),
        _ if file("model:") || file("online:") => Ok(s.to_string()),
        _ => Err(format!(
            "unknown affordance source `{s}`: expected {AFFORDANCE_SOURCES}"
        )),
    }
}

/// The affordance source a name gives, its model not yet read.
pub fn affordance_spec(source: &str, accuracy: f64, noise: OracleNoise) -> Result<AffordanceSpec> {
    let source = parse_source(source).map_err(|e| anyhow!(e))?;
    if !(0.0..=1.0).contains(&accuracy) {
        bail!("accuracy = {accuracy} is out of range: expected a number in [0, 1]");
    }
    Ok(match source.as_str() {
        "oracle" => AffordanceSpec::Oracle { accuracy, noise },
        "none" => AffordanceSpec::None,
        "online" => AffordanceSpec::Model {
            path: String::new(),
            kind: "cnn".into(),
            online: true,
            online_every: 0,
            table: None,
        },
        other => match other.strip_prefix("online:") {
            Some(path) => AffordanceSpec::Model {
                path: path.to_string(),
                kind: String::new(),
                online: true,
                online_every: 0,
                table: None,
            },
            None => AffordanceSpec::Model {
                path: other.trim_start_matches("model:").to_string(),
                kind: String::new(),
                online: false,
                online_every: 0,
                table: None,
            },
        },
    })
}

/// Loads a model source's file and works out its afforded sets for every state of `grid`;
/// other sources need nothing.
pub fn load_affordances(method: &mut Method, grid: Grid) -> Result<()> {
    let caution = method.techniques.caution;
    if let AffordanceSpec::Model {
        path,
        kind,
        online,
        table,
        ..
    } = &mut method.affordances
    {
        if *online && path.is_empty() {
            // A fresh camera model, made when the run starts.
            *kind = "cnn".into();
            return Ok(());
        }
        let model = crate::model_file::read_method_model(Path::new(path.as_str()), caution)?;
        if *online && model.kind() != tabletop_models::ModelKind::Cnn {
            bail!(
                "model {path} is a {}: only a camera model (cnn) learns online; train one with `tabletop affordances train --model cnn`",
                model.kind().name()
            );
        }
        // A camera model reads frames, which any table gives.
        if model.kind() != tabletop_models::ModelKind::Cnn && model.grid() != grid {
            bail!(
                "model {path} is for a {}x{} table, but the scene is {}x{}: train a model on a dataset of this table",
                model.info.width,
                model.info.height,
                grid.width(),
                grid.height()
            );
        }
        *kind = model.kind().name().to_string();
        // A camera model answers from frames as the run goes (`TrainingRun` sets it up).
        if model.kind() != tabletop_models::ModelKind::Cnn {
            *table = Some(Arc::new(
                model.tabulate().map_err(|e| anyhow!("model {path}: {e}"))?,
            ));
        }
    }
    Ok(())
}

/// How the agent learns: affordance source and mode, and the techniques beyond the paper's.
#[derive(Clone, Debug, PartialEq)]
pub struct MethodOptions {
    /// `none`, `oracle` or `model:FILE`.
    pub affordances: String,
    pub accuracy: f64,
    pub oracle_noise: OracleNoise,
    pub mode: Mode,
    pub lambda: f64,
    pub planning: u32,
    pub exploration: Exploration,
    /// The neighbours' vote on each affordance label.
    pub vote: bool,
    /// Settling τ, in episodes (0: off); it may go with `best`, as may the next two.
    pub settle: f64,
    /// Caution with a learned model: the failure probability at which a pair is unsafe until
    /// seen safe (0: the model's threshold).
    pub caution: f64,
    /// Failures remembered by the objects' placement, whatever the dirt.
    pub failures_by_objects: bool,
    /// The guided search's steps counted in a model of the objects' placement.
    pub objects_model: bool,
    /// An online source's steps between its learner's updates (0: the learner's default).
    pub online_every: u32,
    /// The project's best method; the mode and the other techniques must then be left as they
    /// are.
    pub best: bool,
}

impl Default for MethodOptions {
    fn default() -> MethodOptions {
        MethodOptions {
            affordances: "none".into(),
            accuracy: 0.9,
            oracle_noise: OracleNoise::Fixed,
            mode: Mode::Explore,
            lambda: 0.0,
            planning: 0,
            exploration: Exploration::EpsilonGreedy,
            vote: false,
            settle: 0.0,
            caution: 0.0,
            failures_by_objects: false,
            objects_model: false,
            online_every: 0,
            best: false,
        }
    }
}

impl MethodOptions {
    /// The method, checked; a model source's file is not yet read (see [`load_affordances`]).
    pub fn method(&self) -> Result<Method> {
        let mut affordances = affordance_spec(&self.affordances, self.accuracy, self.oracle_noise)?;
        if self.online_every != 0 {
            let AffordanceSpec::Model {
                online: true,
                online_every,
                ..
            } = &mut affordances
            else {
                bail!(
                    "online_every = {} is the cadence of an online learner: it needs --affordances online or online:FILE, not {}",
                    self.online_every,
                    self.affordances
                );
            };
            *online_every = self.online_every;
        }
        let method = if self.best {
            let plain = MethodOptions::default();
            if self.mode != plain.mode
                || self.lambda != plain.lambda
                || self.planning != plain.planning
                || self.exploration != plain.exploration
                || self.vote != plain.vote
            {
                bail!(
                    "best = true is the project's best method (guided exploration, planning 50, the neighbours' vote, adaptive mode): it cannot be used with mode, lambda, planning, exploration or vote"
                );
            }
            let mut best = Method::best(affordances);
            best.techniques.settle = self.settle;
            best.techniques.caution = self.caution;
            best.techniques.failures_by_objects = self.failures_by_objects;
            best.techniques.objects_model = self.objects_model;
            best
        } else {
            Method {
                affordances,
                mode: self.mode,
                techniques: Techniques {
                    lambda: self.lambda,
                    planning: self.planning,
                    exploration: self.exploration,
                    vote: self.vote,
                    settle: self.settle,
                    caution: self.caution,
                    failures_by_objects: self.failures_by_objects,
                    objects_model: self.objects_model,
                },
            }
        };
        method.validate().map_err(|e| anyhow!(e))?;
        Ok(method)
    }
}

/// Everything a SARSA run on a scene needs: the options of `train` and `dataset`, and of the
/// Python package's `tabletop.train`.
#[derive(Clone, Debug, PartialEq)]
pub struct LearnOptions {
    pub scene: Option<PathBuf>,
    /// `grid` or `physics`.
    pub backend: String,
    pub method: MethodOptions,
    pub sarsa: SarsaConfig,
    pub episodes: u32,
    pub max_steps: u32,
    pub seed: u64,
    /// Largest dense Q-table in MiB.
    pub q_budget_mib: u64,
}

impl Default for LearnOptions {
    fn default() -> LearnOptions {
        LearnOptions {
            scene: None,
            backend: "grid".into(),
            method: MethodOptions::default(),
            sarsa: SarsaConfig {
                alpha: 0.3,
                gamma: 0.9,
                epsilon: 0.1,
            },
            episodes: 1000,
            max_steps: 100,
            seed: 0,
            q_budget_mib: DEFAULT_DENSE_BUDGET >> 20,
        }
    }
}

impl LearnOptions {
    /// Reads the scene and checks every option; nothing is written before this succeeds. An
    /// option's error names it as `name` spells it (`--max-steps` on the command line,
    /// `max_steps` in Python).
    pub fn resolve(
        &self,
        eval_episodes: u32,
        name: &dyn Fn(&str) -> String,
    ) -> Result<(LoadedScene, RunSpec)> {
        let scene = self.scene.as_ref().ok_or_else(|| {
            anyhow!(
                "{} is missing: give a scene file, such as scenes/3x1.toml",
                name("scene")
            )
        })?;
        self.check(name)?;
        let loaded = crate::scene_file::load(scene)?;
        self.resolve_scene(loaded, eval_episodes, name)
    }

    /// As [`LearnOptions::resolve`], on a scene already read (a shipped one, say); `scene` is
    /// not looked at.
    pub fn resolve_scene(
        &self,
        loaded: LoadedScene,
        eval_episodes: u32,
        name: &dyn Fn(&str) -> String,
    ) -> Result<(LoadedScene, RunSpec)> {
        self.check(name)?;
        let mut method = self
            .method
            .method()
            .map_err(|e| option_error(&e.to_string(), name))?;
        load_affordances(&mut method, loaded.scene.grid)?;
        let spec = RunSpec {
            scene: loaded.scene,
            method,
            sarsa: self.sarsa,
            episodes: self.episodes,
            max_steps: self.max_steps,
            seed: self.seed,
            eval_episodes,
            dense_budget: self.q_budget_mib << 20,
        };
        Ok((loaded, spec))
    }

    /// The options that need no scene.
    fn check(&self, name: &dyn Fn(&str) -> String) -> Result<()> {
        if !BACKENDS.contains(&self.backend.as_str()) {
            bail!(
                "{} `{}` is unknown: expected {}",
                name("backend"),
                self.backend,
                BACKENDS.join(" or ")
            );
        }
        for (field, value) in [("episodes", self.episodes), ("max_steps", self.max_steps)] {
            if value == 0 {
                bail!("{} = 0 is out of range: expected at least 1", name(field));
            }
        }
        self.method
            .method()
            .map_err(|e| option_error(&e.to_string(), name))?;
        self.sarsa.validate().map_err(|e| option_error(&e, name))?;
        Ok(())
    }
}

/// `lambda = 1.5 is out of range…` as a front end names its option: `--lambda 1.5 is out of
/// range…`, or `lambda = 1.5` kept.
pub fn option_error(message: &str, name: &dyn Fn(&str) -> String) -> anyhow::Error {
    match message.split_once(" = ") {
        Some((field, rest)) if !field.contains(' ') => {
            let named = name(field);
            if named.starts_with("--") {
                anyhow!("{named} {rest}")
            } else {
                anyhow!("{named} = {rest}")
            }
        }
        _ => anyhow!("{message}"),
    }
}
