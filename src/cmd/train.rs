//! `tabletop train`: one SARSA run, written to a folder.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::Result;
use clap::Args;
use serde::Serialize;
use tabletop_learn::{Checkpoint, MeanStd, TrainingSummary, episodes_csv, moving_average};
use tabletop_report::{Curve, Figure, Stroke};

use crate::config::{CONFIG_FORMAT, LearnArgs, RunConfig};
use crate::output::{prepare_dir, write_atomic, write_atomic_with};
use crate::progress::{EpisodeBar, bar};

#[derive(Args)]
pub struct TrainArgs {
    #[command(flatten)]
    learn: LearnArgs,
    /// Greedy episodes played after training.
    #[arg(long, default_value_t = 10)]
    eval_episodes: u32,
    /// Output folder: config.toml, episodes.csv, summary.json, q.bin, curve.png.
    #[arg(long)]
    out: PathBuf,
    /// Replace a run already in --out.
    #[arg(long)]
    force: bool,
}

/// `summary.json`.
#[derive(Serialize)]
pub struct Summary {
    pub scene: String,
    pub size: String,
    pub method: String,
    pub seed: u64,
    pub training: TrainingSummary,
    pub evaluation: EvaluationSummary,
    pub q_table: QTableSummary,
}

#[derive(Serialize)]
pub struct EvaluationSummary {
    pub episodes: usize,
    pub returns: MeanStd,
    pub success_rate: f64,
    pub failure_rate: f64,
}

#[derive(Serialize)]
pub struct QTableSummary {
    pub storage: String,
    pub stored_states: u64,
    pub memory_bytes: u64,
}

pub fn run(args: TrainArgs) -> Result<()> {
    let (loaded, spec) = args.learn.resolve(args.eval_episodes)?;
    prepare_dir(&args.out, "summary.json", args.force)?;
    let config = RunConfig {
        format: CONFIG_FORMAT,
        backend: args.learn.backend.clone(),
        scene_path: loaded.source.clone(),
        seed: spec.seed,
        episodes: spec.episodes,
        max_steps: spec.max_steps,
        eval_episodes: spec.eval_episodes,
        dense_budget_bytes: spec.dense_budget,
        method: spec.method.clone(),
        sarsa: spec.sarsa,
        scene: loaded.resolved(),
    };
    write_atomic(&args.out.join("config.toml"), config.to_toml().as_bytes())?;
    let method = &spec.method;

    let started = Instant::now();
    let progress = bar(config.episodes as u64, "episodes");
    let result = spec.run_observed(&mut EpisodeBar(progress.clone()));
    progress.finish_and_clear();
    let seconds = started.elapsed().as_secs_f64();

    let training = TrainingSummary::of(&result.records);
    let summary = Summary {
        scene: loaded.source.clone(),
        size: loaded.size(),
        method: method.label(),
        seed: config.seed,
        evaluation: EvaluationSummary {
            episodes: result.evaluation.episodes.len(),
            returns: result.evaluation.mean_std(),
            success_rate: result.evaluation.success_rate(),
            failure_rate: result.evaluation.failure_rate(),
        },
        q_table: QTableSummary {
            storage: result.q.storage().name().into(),
            stored_states: result.q.stored_states(),
            memory_bytes: result.q.memory_bytes(),
        },
        training,
    };

    let out = &args.out;
    write_atomic(
        &out.join("episodes.csv"),
        episodes_csv(&result.records).as_bytes(),
    )?;
    let checkpoint = Checkpoint {
        grid: loaded.scene.grid,
        q: result.q,
    };
    write_atomic(&out.join("q.bin"), &checkpoint.to_bytes())?;
    let returns: Vec<f64> = result.records.iter().map(|r| r.ret).collect();
    let figure = learning_curve(
        &format!("{} table, {}", loaded.size(), method.label()),
        &returns,
    );
    write_atomic_with(&out.join("curve.png"), |temp| {
        Ok(figure.save_png(temp, 960, 540)?)
    })?;
    // Last: summary.json marks the run as complete.
    write_atomic(
        &out.join("summary.json"),
        serde_json::to_string_pretty(&summary)?.as_bytes(),
    )?;

    let t = &summary.training;
    outln!(
        "trained {} episodes ({} steps) in {seconds:.2} s: {} final, {} failed, {} truncated; \
         mean return of the last 100: {:.3}",
        t.episodes,
        t.steps,
        t.finals,
        t.failures,
        t.truncations,
        t.mean_return_last_100
    );
    outln!(
        "greedy evaluation over {} episodes: return {}, success {:.0}%",
        summary.evaluation.episodes,
        summary.evaluation.returns,
        100.0 * summary.evaluation.success_rate
    );
    outln!("wrote {}", out.display());
    Ok(())
}

/// Return per episode, faint, under its 20-episode moving average.
pub fn learning_curve(title: &str, returns: &[f64]) -> Figure {
    let raw = Curve {
        width: 1,
        opacity: 0.3,
        ..Curve::line("return", 0, Stroke::Solid, returns.to_vec())
    };
    let smooth = Curve::line(
        "moving average (20)",
        0,
        Stroke::Solid,
        moving_average(returns, 20),
    );
    Figure {
        title: title.into(),
        x_label: "episode".into(),
        y_label: "return".into(),
        curves: vec![raw, smooth],
        y_range: Some((-2.1, 1.1)),
    }
}
