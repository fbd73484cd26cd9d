//! `tabletop reproduce`: the paper's experiments, every table size × method × seed — whole, as
//! one shard of many, or merged from shards (`tabletop_runs::sweep` does the work).

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context, Result};
use clap::Args;
use tabletop_physics::VariationConfig;
use tabletop_report::RunDigest;
use tabletop_runs::sweep::{ModelsDir, Sweep, SweepOptions, read_run, write_report, write_run};

use crate::config::SarsaArgs;
use crate::output::prepare_dir;
use crate::progress::bar;

#[derive(Args)]
pub struct ReproduceArgs {
    /// Output folder: report.md, report.json and one `figure_<size>.png` per table size.
    #[arg(long)]
    out: PathBuf,
    /// Seeds per table size and method.
    #[arg(long, default_value_t = 10, value_parser = clap::value_parser!(u32).range(1..))]
    seeds: u32,
    /// Training episodes per run.
    #[arg(long, default_value_t = 1000, value_parser = clap::value_parser!(u32).range(1..))]
    episodes: u32,
    /// Steps after which an episode is truncated.
    #[arg(long, default_value_t = 100, value_parser = clap::value_parser!(u32).range(1..))]
    max_steps: u32,
    /// The oracle's label accuracy, in [0, 1].
    #[arg(long, default_value_t = 0.9, allow_negative_numbers = true)]
    accuracy: f64,
    /// Greedy evaluation episodes per run.
    #[arg(long, default_value_t = 10, value_parser = clap::value_parser!(u32).range(1..))]
    eval_episodes: u32,
    /// Moving-average window of the figures, in episodes.
    #[arg(long, default_value_t = 20, value_parser = clap::value_parser!(u64).range(1..))]
    window: u64,
    /// Table sizes, comma separated; the paper's seven by default.
    #[arg(long, value_delimiter = ',')]
    sizes: Option<Vec<String>>,
    /// Worker threads; all cores by default.
    #[arg(long)]
    threads: Option<usize>,
    /// Backend that steps the environments: `grid` (the rules) or `physics` (slower by about
    /// 10⁵: pick a few sizes and seeds).
    #[arg(long, default_value = "grid", value_parser = crate::backend::BACKENDS)]
    backend: String,
    /// With --backend physics, a physical world that varies from episode to episode:
    /// `robosuite` (placements ±3 cm with any heading, masses ±2 %, frictions ±10 %, the arm's
    /// start ±0.02 rad), `hard` (those, masses ±20 %, fragility ±30 %), or a scene file whose
    /// `[physics.variation]` to take.
    #[arg(long)]
    variation: Option<String>,
    /// With --backend physics, a camera model (`tabletop affordances train --model cnn`) as the
    /// best method's shield, in a column of its own on every size: one model may serve every
    /// table, as it reads frames.
    #[arg(long)]
    camera_model: Option<String>,
    /// Add the best method's columns again, settling after τ episodes (`--settle` of `train`).
    #[arg(long)]
    settle: Option<f64>,
    #[command(flatten)]
    sarsa: SarsaArgs,
    /// Learned affordance models compared beside the oracle, comma separated: mlp, transformer,
    /// or none. Each is trained on a classic SARSA run's dataset of its table (kept, with the
    /// models, in --out/models and reused when it matches).
    #[arg(long, value_delimiter = ',', default_value = "mlp,transformer")]
    learned: Vec<String>,
    /// Table sizes that get a learned MLP, among --sizes [default: every paper size].
    #[arg(long, value_delimiter = ',')]
    learned_sizes: Option<Vec<String>>,
    /// Table sizes that get a learned transformer, among --sizes (it takes minutes per table).
    #[arg(long, value_delimiter = ',', default_value = "3x1,2x2,3x2")]
    transformer_sizes: Vec<String>,
    /// Optimiser steps per model [default: those of `tabletop affordances train`].
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..))]
    model_steps: Option<u64>,
    /// Replace a report already in --out, running every run afresh (without it, runs saved in
    /// --out/runs by an unfinished sweep are taken as they are).
    #[arg(long)]
    force: bool,
    /// Run only shard I of N (`--shard 2/4`): its share of the runs, balanced by expected
    /// cost, each written to --out/runs; `--merge` then makes the report. Runs already in
    /// --out/runs are not run again.
    #[arg(long, value_parser = parse_shard)]
    shard: Option<(usize, usize)>,
    /// Make the report from the runs that shards wrote in these folders (comma separated):
    /// their runs are gathered into --out/runs, and none is run here.
    #[arg(long, value_delimiter = ',')]
    merge: Vec<PathBuf>,
    /// Take the learned models from this folder (a sweep's, trained once before the shards
    /// start) instead of --out/models; a missing or stale model is then an error, not trained.
    #[arg(long)]
    models: Option<PathBuf>,
    /// Train (or check) the learned models into --out/models and stop: the step before a
    /// sharded sweep fans out, so that every shard takes the same models (`--models`).
    #[arg(long, conflicts_with_all = ["shard", "merge", "models"])]
    only_models: bool,
}

fn parse_shard(s: &str) -> Result<(usize, usize), String> {
    let bad = || format!("`{s}`: expected I/N with 1 ≤ I ≤ N, such as 2/4");
    let (i, n) = s.split_once('/').ok_or_else(bad)?;
    let (i, n) = (
        i.parse::<usize>().map_err(|_| bad())?,
        n.parse::<usize>().map_err(|_| bad())?,
    );
    if i == 0 || i > n {
        return Err(bad());
    }
    Ok((i, n))
}

/// `--variation`: a preset by name, or the `[physics.variation]` of a scene file.
fn variation_by_name(name: &str) -> Result<VariationConfig> {
    if let Some(v) = VariationConfig::preset(name) {
        return Ok(v);
    }
    if name.ends_with(".toml") || std::path::Path::new(name).is_file() {
        let loaded = crate::scene_file::load(std::path::Path::new(name))
            .map_err(|e| anyhow::anyhow!("--variation: {e}"))?;
        return Ok(loaded.file.physics.variation);
    }
    anyhow::bail!(
        "--variation {name}: expected {} or a scene file (.toml) whose [physics.variation] to take",
        VariationConfig::PRESETS.join(", ")
    )
}

pub fn run(args: ReproduceArgs) -> Result<()> {
    let options = SweepOptions {
        sizes: args.sizes.clone(),
        seeds: args.seeds,
        episodes: args.episodes,
        max_steps: args.max_steps,
        accuracy: args.accuracy,
        eval_episodes: args.eval_episodes,
        window: args.window as usize,
        backend: args.backend.clone(),
        sarsa: args.sarsa.config()?,
        learned: args.learned.clone(),
        learned_sizes: args.learned_sizes.clone(),
        transformer_sizes: args.transformer_sizes.clone(),
        model_steps: args.model_steps,
        variation: args
            .variation
            .as_deref()
            .map(variation_by_name)
            .transpose()?,
        camera_model: args.camera_model.clone(),
        settle: args.settle,
    };
    let _lock = tabletop_runs::output::OutputLock::acquire(&args.out)?;
    prepare_dir(&args.out, "report.json", args.force, &[])?;
    let pool = {
        let mut builder = rayon::ThreadPoolBuilder::new();
        if let Some(n) = args.threads {
            builder = builder.num_threads(n);
        }
        builder.build().context("cannot start the worker threads")?
    };
    let models = ModelsDir {
        dir: args
            .models
            .clone()
            .unwrap_or_else(|| args.out.join("models")),
        shipped: args.models.is_some(),
    };
    let model_bar = bar(0, "models");
    let sweep = pool.install(|| {
        Sweep::prepare(&options, &models, &|done, total| {
            model_bar.set_length(total as u64);
            model_bar.set_position(done as u64);
        })
    })?;
    model_bar.finish_and_clear();
    if args.only_models {
        let count: usize = sweep
            .config
            .learned
            .iter()
            .map(|l| l.models.iter().flatten().count())
            .sum();
        outln!("{count} learned models in {}", models.dir.display());
        return Ok(());
    }

    let started = Instant::now();
    let runs = sweep.runs();
    let out = &args.out;
    let runs_dir = out.join("runs");
    if args.force && args.merge.is_empty() {
        // --force starts the sweep afresh: runs saved by an earlier build are not taken.
        let _ = std::fs::remove_dir_all(&runs_dir);
    }
    std::fs::create_dir_all(&runs_dir)
        .with_context(|| format!("cannot create {}", runs_dir.display()))?;
    // A shard's folders feed a merge: their runs are gathered here first.
    for dir in &args.merge {
        for i in 0..runs {
            let key = sweep.key(i);
            if read_run(out, i, key).is_none()
                && let Some(digest) = read_run(dir, i, key)
            {
                write_run(out, i, key, &digest)?;
            }
        }
    }
    let share: Vec<usize> = match args.shard {
        Some((i, n)) => sweep.shard(i, n),
        None => (0..runs).collect(),
    };
    let mut digests: Vec<Option<RunDigest>> =
        (0..runs).map(|i| read_run(out, i, sweep.key(i))).collect();
    let todo: Vec<usize> = share
        .iter()
        .copied()
        .filter(|&i| digests[i].is_none())
        .collect();
    if !args.merge.is_empty() && !todo.is_empty() {
        anyhow::bail!(
            "--merge: {} of the {runs} runs are in none of {} (the first: run {}, {}): run the shards that hold them first, with the same options",
            todo.len(),
            args.merge
                .iter()
                .map(|d| d.display().to_string())
                .collect::<Vec<_>>()
                .join(", "),
            todo[0],
            sweep.key(todo[0]).splitn(3, '/').nth(2).unwrap_or("")
        );
    }
    let progress = bar(todo.len() as u64, "runs");
    let written = std::sync::Mutex::new(Ok(()));
    let fresh = pool.install(|| {
        sweep.run(&todo, &|index, digest| {
            // Each run is saved as it finishes, so a sweep killed half-way goes on from there.
            if let Err(e) = write_run(out, index, sweep.key(index), digest) {
                *written.lock().expect("no panics while saving") = Err(e);
            }
            progress.inc(1);
        })
    });
    progress.finish_and_clear();
    written.into_inner().expect("no panics while saving")?;
    for (i, digest) in fresh {
        digests[i] = Some(digest);
    }
    let seconds = started.elapsed().as_secs_f64();
    if let Some((i, n)) = args.shard
        && n > 1
    {
        outln!(
            "shard {i}/{n}: {} runs ({} of them now) in {seconds:.1} s, in {}; make the report with the same options and --merge over every shard's folder",
            share.len(),
            todo.len(),
            runs_dir.display()
        );
        return Ok(());
    }
    let report = sweep.report(
        digests
            .into_iter()
            .map(|d| d.expect("every run is done"))
            .collect(),
    );
    let markdown = write_report(out, &report)?;
    let config = &sweep.config;
    outln!(
        "{runs} runs ({} sizes × up to {} methods × {} seeds) in {seconds:.1} s on {} threads",
        config.scenes.len(),
        config.methods().len(),
        config.seeds,
        pool.current_num_threads()
    );
    // The evaluation table, as in the report.
    if let Some(section) = markdown
        .split("\n## ")
        .find(|s| s.starts_with("Evaluation: greedy"))
    {
        outln!("\n## {}", section.trim_end());
    }
    outln!("\nwrote {}", out.join("report.md").display());
    Ok(())
}
