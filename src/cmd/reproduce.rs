//! `tabletop reproduce`: the paper's experiments, every table size × method × seed.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context, Result};
use clap::Args;
use std::sync::Arc;

use rayon::prelude::*;
use tabletop_grid::GridEnv;
use tabletop_learn::{Method, RunSpec};
use tabletop_models::{Dataset, ModelKind, TrainConfig, TrainReport, evaluate};
use tabletop_report::{
    LearnedModel, LearnedModels, ReproduceConfig, RunDigest, assemble, run_digests, shard_runs,
};

use crate::cmd::affordances::{read_model, save_model};
use crate::cmd::dataset::Rows;

use crate::backend::AnyEnv;
use crate::config::SarsaArgs;
use crate::output::{prepare_dir, write_atomic, write_atomic_with};
use crate::progress::bar;
use crate::scene_file::{PAPER_SCENES, paper_scene};

#[derive(Args)]
pub struct ReproduceArgs {
    /// Output folder: report.md, report.json and one figure_<size>.png per table size.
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

fn run_path(dir: &std::path::Path, index: usize) -> PathBuf {
    dir.join("runs").join(format!("{index:05}.json"))
}

/// The run in `dir` at `index`, if it is there and belongs to this sweep.
fn read_run(dir: &std::path::Path, index: usize, key: &str) -> Option<RunDigest> {
    let text = std::fs::read_to_string(run_path(dir, index)).ok()?;
    let file: RunFile = serde_json::from_str(&text).ok()?;
    (file.key == key).then_some(file.digest)
}

pub fn run(args: ReproduceArgs) -> Result<()> {
    if !(0.0..=1.0).contains(&args.accuracy) {
        anyhow::bail!(
            "--accuracy {} is out of range: expected a number in [0, 1]",
            args.accuracy
        );
    }
    let sizes = args
        .sizes
        .clone()
        .unwrap_or_else(|| PAPER_SCENES.iter().map(|(n, _)| n.to_string()).collect());
    let loaded = sizes
        .iter()
        .map(|s| paper_scene(s))
        .collect::<Result<Vec<_>>>()?;
    let scenes = sizes
        .iter()
        .cloned()
        .zip(loaded.iter().map(|l| l.scene))
        .collect();
    let mut config = ReproduceConfig {
        scenes,
        seeds: args.seeds,
        episodes: args.episodes,
        max_steps: args.max_steps,
        accuracy: args.accuracy,
        eval_episodes: args.eval_episodes,
        sarsa: args.sarsa.config()?,
        dense_budget: tabletop_learn::DEFAULT_DENSE_BUDGET,
        window: args.window as usize,
        backend: args.backend.clone(),
        learned: Vec::new(),
    };
    let kinds = learned_kinds(&args.learned)?;
    for (flag, list) in [
        (
            "--learned-sizes",
            args.learned_sizes.as_deref().unwrap_or_default(),
        ),
        ("--transformer-sizes", &args.transformer_sizes),
    ] {
        for size in list {
            crate::cmd::parse_size(size).map_err(|e| anyhow::anyhow!("{flag}: {e}"))?;
        }
    }
    prepare_dir(&args.out, "report.json", args.force)?;
    let pool = {
        let mut builder = rayon::ThreadPoolBuilder::new();
        if let Some(n) = args.threads {
            builder = builder.num_threads(n);
        }
        builder.build().context("cannot start the worker threads")?
    };
    config.learned = pool.install(|| learn_models(&args, &config, &kinds))?;
    if args.only_models {
        let count: usize = config
            .learned
            .iter()
            .map(|l| l.models.iter().flatten().count())
            .sum();
        outln!(
            "{count} learned models in {}",
            args.out.join("models").display()
        );
        return Ok(());
    }
    // Each physics scene is checked (its arm loaded, every cell within reach) once, up front.
    let builders = match args.backend.as_str() {
        "physics" => loaded
            .iter()
            .map(|l| l.physics().map(Some))
            .collect::<Result<Vec<_>>>()?,
        _ => vec![None; loaded.len()],
    };
    let make_env = |spec: &tabletop_learn::RunSpec| -> AnyEnv {
        let at = config
            .scenes
            .iter()
            .position(|(_, s)| *s == spec.scene)
            .expect("a scene of the config");
        match &builders[at] {
            None => AnyEnv::Grid(tabletop_grid::GridEnv::new(spec.scene, spec.max_steps)),
            Some(builder) => AnyEnv::Physics(Box::new(
                tabletop_robot::PhysicsEnv::new(builder.clone(), spec.scene, spec.max_steps)
                    .expect("the scene was checked"),
            )),
        }
    };

    let started = Instant::now();
    let specs = config.specs();
    let runs = specs.len();
    let config_crc = crc32fast::hash(serde_json::to_string(&config)?.as_bytes());
    let size_of = |spec: &RunSpec| {
        let at = config.scenes.iter().position(|(_, s)| *s == spec.scene);
        config.scenes[at.expect("a scene of the config")].0.clone()
    };
    let keys: Vec<String> = specs
        .iter()
        .enumerate()
        .map(|(i, spec)| run_key(config_crc, i, spec, &size_of(spec)))
        .collect();
    let runs_dir = args.out.join("runs");
    if args.force && args.merge.is_empty() {
        // --force starts the sweep afresh: runs saved by an earlier build are not taken.
        let _ = std::fs::remove_dir_all(&runs_dir);
    }
    std::fs::create_dir_all(&runs_dir)
        .with_context(|| format!("cannot create {}", runs_dir.display()))?;
    // A shard's folders feed a merge: their runs are gathered here first.
    for dir in &args.merge {
        for (i, key) in keys.iter().enumerate() {
            if read_run(&args.out, i, key).is_none()
                && let Some(digest) = read_run(dir, i, key)
            {
                write_run(&args.out, i, key, &digest)?;
            }
        }
    }
    let share: Vec<usize> = match args.shard {
        Some((i, n)) => shard_runs(&config, i, n),
        None => (0..runs).collect(),
    };
    let mut digests: Vec<Option<RunDigest>> = keys
        .iter()
        .enumerate()
        .map(|(i, key)| read_run(&args.out, i, key))
        .collect();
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
            keys[todo[0]].splitn(3, '/').nth(2).unwrap_or("")
        );
    }
    let progress = bar(todo.len() as u64, "runs");
    let out = &args.out;
    let written = std::sync::Mutex::new(Ok(()));
    let fresh = pool.install(|| {
        run_digests(&config, &todo, make_env, &|index, digest| {
            // Each run is saved as it finishes, so a sweep killed half-way goes on from there.
            if let Err(e) = write_run(out, index, &keys[index], digest) {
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
            out.join("runs").display()
        );
        return Ok(());
    }
    let report = assemble(
        &config,
        digests
            .into_iter()
            .map(|d| d.expect("every run is done"))
            .collect(),
    );

    for size in &report.sizes {
        for (suffix, figure) in report.figures(size) {
            let path = out.join(format!("figure_{}{suffix}.png", size.size));
            write_atomic_with(&path, |temp| Ok(figure.save_png(temp, 1200, 600)?))?;
        }
    }
    let markdown = report.to_markdown();
    write_atomic(&out.join("report.md"), markdown.as_bytes())?;
    write_atomic(
        &out.join("report.json"),
        serde_json::to_string_pretty(&report)?.as_bytes(),
    )?;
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

fn write_run(dir: &std::path::Path, index: usize, key: &str, digest: &RunDigest) -> Result<()> {
    let file = RunFile {
        key: key.to_string(),
        digest: digest.clone(),
    };
    write_atomic(
        &run_path(dir, index),
        serde_json::to_string(&file)?.as_bytes(),
    )
}

fn learned_kinds(names: &[String]) -> Result<Vec<ModelKind>> {
    if names == ["none"] {
        return Ok(Vec::new());
    }
    names
        .iter()
        .map(|n| {
            ModelKind::parse(n).ok_or_else(|| {
                anyhow::anyhow!(
                    "--learned `{n}` is not a model kind: expected {} or none",
                    ModelKind::NAMES
                )
            })
        })
        .collect()
}

/// Datasets and models of the learned methods, per kind and size: a classic SARSA run's
/// dataset of each table (seed 1000, apart from the evaluated seeds), then each kind trained on
/// it in parallel, or read back from --out/models when it was trained so before.
fn learn_models(
    args: &ReproduceArgs,
    config: &ReproduceConfig,
    kinds: &[ModelKind],
) -> Result<Vec<LearnedModels>> {
    if kinds.is_empty() {
        return Ok(Vec::new());
    }
    let shipped = args.models.is_some();
    let dir = args
        .models
        .clone()
        .unwrap_or_else(|| args.out.join("models"));
    std::fs::create_dir_all(&dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let sizes_of = |kind: ModelKind| -> Vec<usize> {
        (0..config.scenes.len())
            .filter(|&i| {
                let size = &config.scenes[i].0;
                match kind {
                    ModelKind::Transformer => args.transformer_sizes.contains(size),
                    _ => match &args.learned_sizes {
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
    let progress = bar(jobs.len() as u64, "models");
    let trained: Vec<Result<LearnedModel>> = jobs
        .par_iter()
        .map(|&(kind, index, dataset)| {
            let name = format!("{}-{}.safetensors", config.scenes[index].0, kind.name());
            let path = dir.join(&name);
            let mut train_config = TrainConfig::default_for(kind);
            if let Some(steps) = args.model_steps {
                train_config.steps = steps as usize;
            }
            let cached = read_model(&path).ok().filter(|m| {
                serde_json::from_value::<TrainReport>(m.info.training.clone()).is_ok_and(|r| {
                    r.config.steps == train_config.steps && r.rows == dataset.rows.len()
                }) && m.grid() == dataset.grid
            });
            let model = match cached {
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
            let triple = |c: tabletop_models::Confusion| (c.accuracy(), c.precision(), c.recall());
            progress.inc(1);
            Ok(LearnedModel {
                path: format!("models/{name}"),
                table: Arc::new(e.table),
                parameters: model.info.parameters,
                file_bytes: std::fs::metadata(&path)?.len(),
                dataset_rows: dataset.rows.len(),
                held_out: triple(e.held_out),
                all_states: triple(e.all_states),
            })
        })
        .collect();
    progress.finish_and_clear();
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
