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
use tabletop_report::{LearnedModel, LearnedModels, ReproduceConfig, reproduce};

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
    /// Replace a report already in --out.
    #[arg(long)]
    force: bool,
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
    let runs = config.specs().len();
    let progress = bar(runs as u64, "runs");
    let report = pool.install(|| reproduce(&config, make_env, &|| progress.inc(1)));
    progress.finish_and_clear();
    let seconds = started.elapsed().as_secs_f64();

    let out = &args.out;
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
    let dir = args.out.join("models");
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
            write_atomic(&dir.join(format!("{name}.csv")), rows.csv.as_bytes())?;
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
