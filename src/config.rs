//! The command-line flags a training run is built from; the run's configuration itself, and
//! the checks, are `tabletop_runs`'s, which the Python package shares.

use std::path::PathBuf;

use anyhow::Result;
use clap::Args;
use tabletop_learn::{DEFAULT_DENSE_BUDGET, Exploration, Mode, OracleNoise, RunSpec, SarsaConfig};
use tabletop_runs::config::{LearnOptions, MethodOptions, option_error};
use tabletop_runs::scene_file::LoadedScene;

pub use tabletop_runs::config::{RunConfig, parse_source};

/// `max_steps` → `--max-steps`: how an option's error names it here.
pub fn flag(field: &str) -> String {
    format!("--{}", field.replace('_', "-"))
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
    /// `--exploration frontier` or `guided`).
    #[arg(long, default_value = "explore", value_parser = parse_mode)]
    pub mode: Mode,
    /// Trace decay λ of SARSA(λ), in [0, 1] (0: the paper's one-step SARSA).
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    pub lambda: f64,
    /// Prioritized-sweeping backups on the model of the transitions seen so far, after each
    /// environment step (0: no planning).
    #[arg(long, default_value = "0", value_parser = parse_planning, allow_negative_numbers = true)]
    pub planning: u32,
    /// `epsilon-greedy` (the paper's), `frontier` (until the goal is first reached, return to
    /// the deepest known state with an untried afforded action and try it) or `guided`
    /// (frontier, then a search for shorter routes guided by a learned estimate of the steps to
    /// the goal).
    #[arg(long, default_value = "epsilon-greedy", value_parser = parse_exploration)]
    pub exploration: Exploration,
    /// Take each affordance label by majority over the state and the states one dirty cell
    /// away: a source's wrong labels that are independent of their neighbours' are outvoted.
    #[arg(long)]
    pub vote: bool,
    /// Settle after τ episodes: once the goal is known, an episode explores with probability
    /// exp(−k/τ), k the episodes since the known route last got shorter, and otherwise follows
    /// the greedy policy (0: off; needs the guided exploration, as `--best` has).
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    pub settle: f64,
    /// With a learned model: a pair whose failure probability reaches P is unsafe, in place of
    /// the model's own threshold, until the adaptive shield sees it safe (0: off; P in (0, 1))
    #[arg(
        long,
        default_value_t = 0.0,
        allow_negative_numbers = true,
        value_name = "P"
    )]
    pub caution: f64,
    /// Remember a failure for the objects' placement it happened in (the arm's, cup's and
    /// sponge's cells, what is held), whatever the dirt: the adaptive shield keeps the action
    /// out in every such state but one that has seen it safe
    #[arg(long)]
    pub failures_by_objects: bool,
    /// The guided search counts the steps from a state to the goal in a model of what each
    /// action does to the objects' placement whatever the dirt, learned from the pairs tried,
    /// where it knows a way (its fitted estimate elsewhere; needs the guided exploration)
    #[arg(long)]
    pub objects_model: bool,
    /// With an online source: its learner takes its AdamW steps after every N of the run's
    /// steps (16 by default; fewer updates, a cheaper run)
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u32).range(1..=1_000_000))]
    pub online_every: Option<u32>,
    /// The project's best method: `--exploration guided --planning 50 --vote --mode adaptive`.
    #[arg(long, conflicts_with_all = ["mode", "lambda", "planning", "exploration", "vote"])]
    pub best: bool,
}

impl MethodArgs {
    pub fn options(&self) -> MethodOptions {
        MethodOptions {
            affordances: self.affordances.clone(),
            accuracy: self.accuracy,
            oracle_noise: self.oracle_noise,
            mode: self.mode,
            lambda: self.lambda,
            planning: self.planning,
            exploration: self.exploration,
            vote: self.vote,
            settle: self.settle,
            caution: self.caution,
            failures_by_objects: self.failures_by_objects,
            objects_model: self.objects_model,
            online_every: self.online_every.unwrap_or(0),
            best: self.best,
        }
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
        config.validate().map_err(|e| option_error(&e, &flag))?;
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
    pub fn options(&self) -> LearnOptions {
        LearnOptions {
            scene: self.scene.clone(),
            backend: self.backend.clone(),
            method: self.method.options(),
            sarsa: SarsaConfig {
                alpha: self.sarsa.alpha,
                gamma: self.sarsa.gamma,
                epsilon: self.sarsa.epsilon,
            },
            episodes: self.length.episodes,
            max_steps: self.length.max_steps,
            seed: self.length.seed,
            q_budget_mib: self.length.q_budget_mib,
        }
    }

    /// Reads the scene and checks every option; nothing is written before this succeeds.
    pub fn resolve(&self, eval_episodes: u32) -> Result<(LoadedScene, RunSpec)> {
        self.options().resolve(eval_episodes, &flag)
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

#[cfg(test)]
mod tests {
    use clap::Parser;

    use super::*;

    #[derive(Parser)]
    struct Flags {
        #[command(flatten)]
        learn: LearnArgs,
    }

    #[test]
    fn the_flags_defaults_are_the_shared_options_defaults() {
        let flags = Flags::try_parse_from(["tabletop"]).unwrap();
        assert_eq!(flags.learn.options(), LearnOptions::default());
    }
}
