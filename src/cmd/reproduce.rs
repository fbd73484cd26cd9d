//! `tabletop reproduce`: the paper's experiments, every table size × method × seed.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context, Result};
use clap::Args;
use tabletop_report::{ReproduceConfig, reproduce};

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
    let config = ReproduceConfig {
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
    };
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
    prepare_dir(&args.out, "report.json", args.force)?;
    let pool = {
        let mut builder = rayon::ThreadPoolBuilder::new();
        if let Some(n) = args.threads {
            builder = builder.num_threads(n);
        }
        builder.build().context("cannot start the worker threads")?
    };

    let started = Instant::now();
    let runs = config.specs().len();
    let progress = bar(runs as u64, "runs");
    let report = pool.install(|| reproduce(&config, make_env, &|| progress.inc(1)));
    progress.finish_and_clear();
    let seconds = started.elapsed().as_secs_f64();

    let out = &args.out;
    for size in &report.sizes {
        let figure = report.figure(size);
        let path = out.join(format!("figure_{}.png", size.size));
        write_atomic_with(&path, |temp| Ok(figure.save_png(temp, 960, 600)?))?;
    }
    let markdown = report.to_markdown();
    write_atomic(&out.join("report.md"), markdown.as_bytes())?;
    write_atomic(
        &out.join("report.json"),
        serde_json::to_string_pretty(&report)?.as_bytes(),
    )?;
    outln!(
        "{runs} runs ({} sizes × 3 methods × {} seeds) in {seconds:.1} s on {} threads",
        config.scenes.len(),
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
