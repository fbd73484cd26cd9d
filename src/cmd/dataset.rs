//! `tabletop dataset`: the paper's affordance dataset, `(state, action) → (failed, next_state)`,
//! one row per step of SARSA training.

use std::fmt::Write as _;
use std::path::PathBuf;

use anyhow::Result;
use clap::Args;
use tabletop_grid::{Action, Effect, Grid, Object, StateCode, Step};
use tabletop_learn::{EpisodeRecord, Observer};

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

/// The columns: the paper's four, then decoded ones for people to read, then where the row
/// sits in its episode (for models that read histories).
pub const HEADER: &str =
    "state,action,failed,next_state,arm,cup,sponge,held,dirty,action_name,effect,episode,step";

struct Rows {
    grid: Grid,
    csv: String,
    episode: u32,
    step: u32,
    failed: u64,
    progress: EpisodeBar,
}

impl Observer for Rows {
    fn on_step(&mut self, state: StateCode, action: Action, step: &Step) {
        let s = self.grid.decode_fields(state);
        let held = match s.held {
            None => "none",
            Some(Object::Cup) => "cup",
            Some(Object::Sponge) => "sponge",
        };
        let dirty: String = (0..self.grid.cells() as u8)
            .map(|c| if s.is_dirty(c) { '1' } else { '0' })
            .collect();
        let failed = matches!(step.info.effect, Effect::Failed(_)) as u8;
        self.failed += failed as u64;
        let _ = writeln!(
            self.csv,
            "{},{},{failed},{},{},{},{},{held},{dirty},{},{},{},{}",
            state,
            action.index(),
            step.observation,
            s.arm,
            s.cup,
            s.sponge,
            action.name(),
            step.info.effect.name(),
            self.episode,
            self.step
        );
        self.step += 1;
    }

    fn on_episode(&mut self, record: &EpisodeRecord) {
        self.progress.on_episode(record);
        self.episode += 1;
        self.step = 0;
    }
}

pub fn run(args: DatasetArgs) -> Result<()> {
    let (loaded, spec) = args.learn.resolve(0)?;
    let mut env = AnyEnv::new(&args.learn.backend, &loaded, spec.max_steps)?;
    check_new_file(&args.out, args.force)?;
    let progress = bar(spec.episodes as u64, "episodes");
    let mut rows = Rows {
        grid: loaded.scene.grid,
        csv: format!("{HEADER}\n"),
        episode: 0,
        step: 0,
        failed: 0,
        progress: EpisodeBar(progress.clone()),
    };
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
