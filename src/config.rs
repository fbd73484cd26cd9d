//! A training run's resolved configuration, written as `config.toml` beside its outputs, and the
//! command-line arguments it is built from.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use anyhow::{Context, Result, anyhow, bail};
use clap::Args;
use serde::{Deserialize, Serialize};
use tabletop_grid::Grid;
use tabletop_learn::{
    AffordanceSpec, DEFAULT_DENSE_BUDGET, Exploration, Method, Mode, OracleNoise, RunSpec,
    SarsaConfig, Techniques,
};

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
        let mut config: RunConfig = toml::from_str(&text)
            .map_err(|e| anyhow!("{}: {}", path.display(), e.message().trim()))?;
        if config.format != CONFIG_FORMAT {
            bail!(
                "{}: config format {} is not supported: this build reads format {CONFIG_FORMAT}",
                path.display(),
                config.format
            );
        }
        let table = &config.scene.table;
        let grid = Grid::new(table.width, table.height)
            .map_err(|e| anyhow!("{}: scene.table: {e}", path.display()))?;
        config
            .method
            .validate()
            .map_err(|e| anyhow!("{}: method.{e}", path.display()))?;
        load_affordances(&mut config.method, grid)
            .map_err(|e| anyhow!("{}: method.affordances: {e}", path.display()))?;
        Ok(config)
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

fn parse_mode(s: &str) -> Result<Mode, String> {
    Mode::parse(s)
}

fn parse_noise(s: &str) -> Result<OracleNoise, String> {
    OracleNoise::parse(s)
}

fn parse_exploration(s: &str) -> Result<Exploration, String> {
    Exploration::parse(s)
}

fn parse_planning(s: &str) -> Result<u32, String> {
    s.parse::<i64>()
        .ok()
        .and_then(|n| u32::try_from(n).ok())
        .ok_or_else(|| format!("`{s}` is out of range: expected a whole number of backups ≥ 0"))
}

fn parse_source(s: &str) -> Result<String, String> {
    match s {
        "none" | "oracle" => Ok(s.to_string()),
        _ if s.strip_prefix("model:").is_some_and(|p| !p.is_empty()) => Ok(s.to_string()),
        _ => Err(format!(
            "unknown affordance source `{s}`: expected none, oracle or model:FILE (a model from `tabletop affordances train`)"
        )),
    }
}

/// Loads a model source's file and works out its afforded sets for every state of `grid`;
/// other sources need nothing.
pub fn load_affordances(method: &mut Method, grid: Grid) -> Result<()> {
    if let AffordanceSpec::Model { path, kind, table } = &mut method.affordances {
        let model = crate::cmd::affordances::read_model(Path::new(path.as_str()))?;
        if model.grid() != grid {
            bail!(
                "model {path} is for a {}x{} table, but the scene is {}x{}: train a model on a dataset of this table",
                model.info.width,
                model.info.height,
                grid.width(),
                grid.height()
            );
        }
        *kind = model.kind().name().to_string();
        *table = Some(Arc::new(
            model.tabulate().map_err(|e| anyhow!("model {path}: {e}"))?,
        ));
    }
    Ok(())
}

/// How the agent learns: affordance source and mode.
#[derive(Args, Clone, Debug)]
pub struct MethodArgs {
    /// Affordance source: `none` (classic SARSA), `oracle` (the true rules, with label noise) or
    /// `model:FILE` (a learned model, from `tabletop affordances train`).
    #[arg(long, default_value = "none", value_parser = parse_source)]
    pub affordances: String,
    /// The oracle's label accuracy, in [0, 1] (the paper's is 0.9).
    #[arg(long, default_value_t = 0.9, allow_negative_numbers = true)]
    pub accuracy: f64,
    /// When the oracle's wrong labels are drawn: `fixed` (once per state and action) or `per-query`.
    #[arg(long, default_value = "fixed", value_parser = parse_noise)]
    pub oracle_noise: OracleNoise,
    /// `explore` (the paper's Algorithm 2: affordances restrict exploration), `shield` (they
    /// restrict the greedy choice too) or `adaptive` (a shield that experience corrects; needs
    /// `--exploration frontier`).
    #[arg(long, default_value = "explore", value_parser = parse_mode)]
    pub mode: Mode,
    /// Trace decay λ of SARSA(λ), in [0, 1] (0: the paper's one-step SARSA).
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    pub lambda: f64,
    /// Prioritized-sweeping backups on the model of the transitions seen so far, after each
    /// environment step (0: no planning).
    #[arg(long, default_value = "0", value_parser = parse_planning, allow_negative_numbers = true)]
    pub planning: u32,
    /// `epsilon-greedy` (the paper's) or `frontier` (until the goal is first reached, return to
    /// the deepest known state with an untried afforded action and try it).
    #[arg(long, default_value = "epsilon-greedy", value_parser = parse_exploration)]
    pub exploration: Exploration,
    /// The project's best method: `--exploration frontier --planning 50 --mode adaptive`.
    #[arg(long, conflicts_with_all = ["mode", "lambda", "planning", "exploration"])]
    pub best: bool,
}

impl MethodArgs {
    pub fn method(&self) -> Result<Method> {
        let affordances = match self.affordances.as_str() {
            "oracle" => AffordanceSpec::Oracle {
                accuracy: self.accuracy,
                noise: self.oracle_noise,
            },
            "none" => AffordanceSpec::None,
            model => AffordanceSpec::Model {
                path: model.trim_start_matches("model:").to_string(),
                kind: String::new(),
                table: None,
            },
        };
        if !(0.0..=1.0).contains(&self.accuracy) {
            bail!(
                "--accuracy {} is out of range: expected a number in [0, 1]",
                self.accuracy
            );
        }
        let method = if self.best {
            Method::frontier(affordances)
        } else {
            Method {
                affordances,
                mode: self.mode,
                techniques: Techniques {
                    lambda: self.lambda,
                    planning: self.planning,
                    exploration: self.exploration,
                },
            }
        };
        method
            .validate()
            .map_err(|e| anyhow!("--{}", e.replacen(" = ", " ", 1)))?;
        Ok(method)
    }
}

/// The paper's SARSA hyper-parameters.
#[derive(Args, Clone, Debug)]
pub struct SarsaArgs {
    /// Learning rate α, in (0, 1].
    #[arg(long, default_value_t = 0.3, allow_negative_numbers = true)]
    pub alpha: f64,
    /// Discount γ, in [0, 1].
    #[arg(long, default_value_t = 0.9, allow_negative_numbers = true)]
    pub gamma: f64,
    /// Exploration rate ε, in [0, 1].
    #[arg(long, default_value_t = 0.1, allow_negative_numbers = true)]
    pub epsilon: f64,
}

impl SarsaArgs {
    pub fn config(&self) -> Result<SarsaConfig> {
        let config = SarsaConfig {
            alpha: self.alpha,
            gamma: self.gamma,
            epsilon: self.epsilon,
        };
        config.validate().map_err(|e| anyhow!("--{e}"))?;
        Ok(config)
    }
}

/// Everything a SARSA run on a scene needs: `train` and `dataset` share these.
#[derive(Args, Clone, Debug)]
pub struct LearnArgs {
    /// Scene file, such as scenes/3x1.toml.
    #[arg(long)]
    pub scene: Option<PathBuf>,
    /// Backend that steps the environment: `grid` (the rules) or `physics` (rapier, the arm's
    /// motion primitives).
    #[arg(long, default_value = "grid", value_parser = crate::backend::BACKENDS)]
    pub backend: String,
    #[command(flatten)]
    pub method: MethodArgs,
    #[command(flatten)]
    pub length: RunLengthArgs,
    #[command(flatten)]
    pub sarsa: SarsaArgs,
}

impl LearnArgs {
    /// Reads the scene and checks every option; nothing is written before this succeeds.
    pub fn resolve(&self, eval_episodes: u32) -> Result<(LoadedScene, RunSpec)> {
        let scene = self.scene.as_ref().ok_or_else(|| {
            anyhow!("--scene is missing: give a scene file, such as scenes/3x1.toml")
        })?;
        let loaded = crate::scene_file::load(scene)?;
        let mut method = self.method.method()?;
        load_affordances(&mut method, loaded.scene.grid)?;
        let spec = RunSpec {
            scene: loaded.scene,
            method,
            sarsa: self.sarsa.config()?,
            episodes: self.length.episodes,
            max_steps: self.length.max_steps,
            seed: self.length.seed,
            eval_episodes,
            dense_budget: self.length.q_budget_mib << 20,
        };
        Ok((loaded, spec))
    }
}

/// How long a run is and how it is seeded.
#[derive(Args, Clone, Debug)]
pub struct RunLengthArgs {
    /// Training episodes.
    #[arg(long, default_value_t = 1000, value_parser = clap::value_parser!(u32).range(1..))]
    pub episodes: u32,
    /// Steps after which an episode is truncated.
    #[arg(long, default_value_t = 100, value_parser = clap::value_parser!(u32).range(1..))]
    pub max_steps: u32,
    /// Seed of every random draw of the run.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Largest dense Q-table in MiB; larger tables are stored sparsely (visited states only).
    #[arg(long, default_value_t = DEFAULT_DENSE_BUDGET >> 20)]
    pub q_budget_mib: u64,
}
