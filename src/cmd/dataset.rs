//! `tabletop dataset`: the paper's affordance dataset, `(state, action) → (failed, next_state)`,
//! one row per step of SARSA training.

use std::path::PathBuf;

use anyhow::Result;
use clap::Args;
use tabletop_grid::{Action, Effect, Grid, StateCode, Step};
use tabletop_learn::{EpisodeRecord, Observer};
use tabletop_models::{Dataset, Row};

use crate::backend::AnyEnv;
use crate::config::LearnArgs;
use crate::output::{check_new_file, write_atomic};
use crate::progress::{EpisodeBar, bar};

#[derive(Args)]
pub struct DatasetArgs {
    #[command(flatten)]
    learn: LearnArgs,
    /// Output CSV file.
    #[arg(long)]
    out: PathBuf,
    /// Replace --out if it exists.
    #[arg(long)]
    force: bool,
}

/// Collects the dataset as SARSA runs: each step a row, and the CSV text.
pub struct Rows {
    grid: Grid,
    pub csv: String,
    pub rows: Vec<Row>,
    episode: u32,
    step: u32,
    pub failed: u64,
    progress: Option<EpisodeBar>,
}

impl Rows {
    pub fn new(grid: Grid, progress: Option<EpisodeBar>) -> Rows {
        Rows {
            grid,
            csv: format!("{}\n", Dataset::header()),
            rows: Vec::new(),
            episode: 0,
            step: 0,
            failed: 0,
            progress,
        }
    }

    pub fn dataset(&self) -> Dataset {
        Dataset {
            grid: self.grid,
            rows: self.rows.clone(),
        }
    }
}

impl Observer for Rows {
    fn on_step(&mut self, state: StateCode, action: Action, step: &Step) {
        let row = Row {
            state,
            action,
            failed: matches!(step.info.effect, Effect::Failed(_)),
            next_state: step.observation,
            episode: self.episode,
            step: self.step,
        };
        self.failed += row.failed as u64;
        self.csv += &row.csv_line(&self.grid, &step.info.effect.name());
        self.csv.push('\n');
        self.rows.push(row);
        self.step += 1;
    }

    fn on_episode(&mut self, record: &EpisodeRecord) {
        if let Some(progress) = &mut self.progress {
            progress.on_episode(record);
        }
        self.episode += 1;
        self.step = 0;
    }
}

pub fn run(args: DatasetArgs) -> Result<()> {
    let (loaded, spec) = args.learn.resolve(0)?;
    let mut env = AnyEnv::new(&args.learn.backend, &loaded, spec.max_steps)?;
    check_new_file(&args.out, args.force)?;
    let progress = bar(spec.episodes as u64, "episodes");
    let mut rows = Rows::new(loaded.scene.grid, Some(EpisodeBar(progress.clone())));
    let result = spec.run_on(&mut env, &mut rows);
    progress.finish_and_clear();
    write_atomic(&args.out, rows.csv.as_bytes())?;
    let steps: u64 = result.records.iter().map(|r| r.steps as u64).sum();
    outln!(
        "wrote {}: {steps} rows from {} episodes on {} ({} failed steps)",
        args.out.display(),
        spec.episodes,
        loaded.source,
        rows.failed
    );
    Ok(())
}
