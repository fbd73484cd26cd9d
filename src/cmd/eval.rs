//! `tabletop eval`: the greedy policy of a checkpoint.

use std::path::PathBuf;

use anyhow::{Context, Result, anyhow, bail};
use clap::Args;
use serde::Serialize;
use tabletop_learn::{Checkpoint, MeanStd, Method, SarsaConfig, evaluate};

use crate::config::RunConfig;
use crate::scene_file::{self, LoadedScene};
use tabletop_runs::camera_source::run_environment;
use tabletop_runs::train::AFFORDANCES_FILE;

#[derive(Args)]
pub struct EvalArgs {
    /// A Q-table checkpoint, such as runs/NAME/q.bin. The run's config.toml beside it gives the
    /// scene and the method.
    #[arg(long)]
    policy: PathBuf,
    /// Scene to play in, instead of the run's.
    #[arg(long)]
    scene: Option<PathBuf>,
    /// Backend that plays the policy: `grid` (the rules) or `physics` (a policy trained on
    /// either, carried out by the arm).
    #[arg(long, default_value = "grid", value_parser = crate::backend::BACKENDS)]
    backend: String,
    /// Greedy episodes.
    #[arg(long, default_value_t = 10, value_parser = clap::value_parser!(u32).range(1..))]
    episodes: u32,
    /// Steps after which an episode is truncated (the run's, or 100).
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..))]
    max_steps: Option<u32>,
    /// Seed of tie-breaking and random placements.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Print JSON.
    #[arg(long)]
    json: bool,
}

#[derive(Serialize)]
struct EvalReport {
    policy: String,
    scene: String,
    backend: String,
    method: String,
    episodes: u32,
    returns: MeanStd,
    success_rate: f64,
    failure_rate: f64,
    mean_steps: f64,
    per_episode: Vec<f64>,
}

pub fn run(args: EvalArgs) -> Result<()> {
    let policy = args.policy.display().to_string();
    let bytes =
        std::fs::read(&args.policy).with_context(|| format!("policy {policy}: cannot read it"))?;
    let checkpoint = Checkpoint::from_bytes(&bytes).map_err(|e| anyhow!("policy {policy}: {e}"))?;
    let config_path = args.policy.with_file_name("config.toml");
    let config = config_path
        .exists()
        .then(|| RunConfig::read(&config_path))
        .transpose()?;
    let loaded: LoadedScene = match (&args.scene, &config) {
        (Some(path), _) => scene_file::load(path)?,
        (None, Some(config)) => config.loaded_scene()?,
        (None, None) => {
            bail!("policy {policy}: no config.toml beside it to name its scene: pass --scene")
        }
    };
    let (grid, scene_grid) = (checkpoint.grid, loaded.scene.grid);
    if grid != scene_grid {
        bail!(
            "policy {policy} is for a {}x{} table, but scene {} is {}: pass a scene of the same size",
            grid.width(),
            grid.height(),
            loaded.source,
            loaded.size()
        );
    }
    let method = config
        .as_ref()
        .map_or_else(Method::classic, |c| c.method.clone());
    let max_steps = args
        .max_steps
        .or(config.as_ref().map(|c| c.max_steps))
        .unwrap_or(100);
    // The oracle of the training run, with the same wrong labels; a camera model seeing.
    let run_seed = config.as_ref().map_or(0, |c| c.seed);
    let gamma = config
        .as_ref()
        .map_or(SarsaConfig::default().gamma, |c| c.sarsa.gamma) as f32;
    let (mut env, mut affordances) =
        run_environment(&args.backend, &loaded, max_steps, &method, run_seed)?;
    // The shield the run's evaluation kept to: what its source had learned by the end.
    let learned = args.policy.with_file_name(AFFORDANCES_FILE);
    if learned.exists() {
        tabletop_runs::train::restore_learned(&mut affordances, &learned)?;
    }
    // An adaptive shield acts on the labels its experience corrected; a planning agent plans
    // again on its model where the shield keeps out what its values would take.
    let experience =
        tabletop_runs::policy::run_experience(&args.policy, config.as_ref(), &method, &loaded)?;
    let mut shielded = tabletop_learn::Shielded {
        source: &mut affordances,
        model: tabletop_runs::policy::shield_model(&method, experience.as_ref()),
        all: grid.all_actions(),
        vote: method.techniques.vote.then_some(grid.cells()),
        votes: None,
    };
    let evaluation = evaluate(
        &mut env,
        &checkpoint.q,
        &mut shielded,
        method.mode,
        args.episodes,
        args.seed,
        experience.as_ref().and_then(|e| e.replanner(&grid, gamma)),
    );
    let steps: Vec<f64> = evaluation.episodes.iter().map(|e| e.steps as f64).collect();
    let report = EvalReport {
        policy,
        scene: loaded.source.clone(),
        backend: args.backend.clone(),
        method: method.label(),
        episodes: args.episodes,
        returns: evaluation.mean_std(),
        success_rate: evaluation.success_rate(),
        failure_rate: evaluation.failure_rate(),
        mean_steps: MeanStd::of(&steps).mean,
        per_episode: evaluation.returns(),
    };
    if args.json {
        outln!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        outln!(
            "{} on {} ({} backend, {}), {} greedy episodes: return {}, success {:.0}%, failed {:.0}%, {:.1} steps on average",
            report.policy,
            report.scene,
            report.backend,
            report.method,
            report.episodes,
            report.returns,
            100.0 * report.success_rate,
            100.0 * report.failure_rate,
            report.mean_steps
        );
    }
    Ok(())
}
