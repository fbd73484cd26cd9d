//! `tabletop dataset`: the paper's affordance dataset, `(state, action) → (failed, next_state)`,
//! one row per step of SARSA training.

use std::path::PathBuf;

use anyhow::Result;
use clap::Args;
use tabletop_learn::{EpisodeRecord, Observer};
use tabletop_runs::dataset::Rows;

use crate::backend::AnyEnv;
use crate::config::LearnArgs;
use crate::output::{claim_new_file, write_atomic};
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

pub fn run(args: DatasetArgs) -> Result<()> {
    let (loaded, spec) = args.learn.resolve(0)?;
    let mut env = AnyEnv::new(&args.learn.backend, &loaded, spec.max_steps)?;
    // Held until the file is in place: a second `dataset` on the same file is refused.
    let _lock = claim_new_file(&args.out, args.force)?;
    let progress = bar(spec.episodes as u64, "episodes");
    let mut bar_of_rows = EpisodeBar(progress.clone());
    let mut rows = Rows::new(
        loaded.scene.grid,
        Some(Box::new(move |r: &EpisodeRecord| bar_of_rows.on_episode(r))),
    );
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
