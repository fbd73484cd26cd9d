//! `tabletop train`: one SARSA run, written to a folder; on the physics backend it saves its
//! progress every K episodes and `--resume` goes on from there.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use anyhow::{Result, anyhow, bail};
use clap::Args;
use tabletop_camera::Images;
use tabletop_learn::EpisodeRecord;
use tabletop_runs::config::RunConfig;
use tabletop_runs::train::TrainingRun;

use crate::config::LearnArgs;
use crate::progress::{EpisodeBar, bar};

#[derive(Args)]
pub struct TrainArgs {
    #[command(flatten)]
    learn: LearnArgs,
    /// Greedy episodes played after training.
    #[arg(long, default_value_t = 10)]
    eval_episodes: u32,
    /// Output folder: config.toml, episodes.csv, summary.json, q.bin, curve.png (and
    /// progress.json while the run is unfinished).
    #[arg(long)]
    out: PathBuf,
    /// Replace a run already in --out.
    #[arg(long)]
    force: bool,
    /// Save the Q-table and the run's progress every this many episodes (default: 25 on the
    /// physics backend, only at the end on the grid).
    #[arg(long)]
    checkpoint_every: Option<u32>,
    /// Go on with the unfinished run in --out, from its last checkpoint: its config.toml gives
    /// everything else.
    #[arg(long)]
    resume: bool,
    /// Also write the learning curves (return, moving average, failures, ε) to this rerun
    /// recording (`.rrd`).
    #[arg(long)]
    rerun: Option<PathBuf>,
    /// With --rerun on the physics backend: record the arm too, one frame at every grid step,
    /// with each camera's pose and its RGB, depth and segmentation images.
    #[arg(long, requires = "rerun")]
    cameras: bool,
}

/// Watches training: the progress bar, and the learning curves in a recording.
struct TrainObserver {
    bar: EpisodeBar,
    curves: Option<Curves>,
}

impl tabletop_learn::Observer for TrainObserver {
    fn on_step(
        &mut self,
        _: tabletop_grid::StateCode,
        _: tabletop_grid::Action,
        _: &tabletop_grid::Step,
    ) {
        if let Some(curves) = &mut self.curves
            && curves.arm
        {
            curves.steps += 1;
            curves.recorder.begin_step(curves.steps);
        }
    }

    fn on_episode(&mut self, record: &EpisodeRecord) {
        self.bar.on_episode(record);
        if let Some(curves) = &mut self.curves {
            curves.log(record);
        }
    }
}

/// The learning curves of `--rerun`, written to a temporary file and moved into place at the
/// end (or at an interruption, with the episodes so far).
struct Curves {
    recorder: tabletop_record::Recorder,
    file: crate::output::TempFile,
    returns: std::collections::VecDeque<f64>,
    failures: u32,
    epsilon: f64,
    /// Whether it records the arm and its cameras, one frame per grid step.
    arm: bool,
    steps: u64,
}

impl Curves {
    /// The curves alone, or (`run` given) the arm of its physics environment and its cameras
    /// too.
    fn create(path: &Path, epsilon: f64, run: Option<&mut TrainingRun>) -> Result<Curves> {
        // A run killed before its curves were moved into place left their temporary file.
        crate::output::remove_stale_temps_of(path);
        let file = crate::output::TempFile::new(path);
        let failed = |e: &dyn std::fmt::Display| anyhow!("--rerun {}: {e}", path.display());
        let arm = run.is_some();
        let recorder = match run {
            None => tabletop_record::Recorder::save_curves(file.temp()).map_err(|e| failed(&e))?,
            Some(run) => {
                let scene = &run.scene;
                let builder = scene.physics()?;
                let renderer = scene.renderer(&builder)?;
                let (world, _) = builder
                    .build(&scene.scene.initial_state(run.spec.seed))
                    .map_err(|e| anyhow!("scene {}: {e}", scene.source))?;
                let recorder = tabletop_record::Recorder::save(file.temp(), 30.0)
                    .map_err(|e| failed(&e))?
                    .at_steps_only()
                    .with_cameras(renderer, Images::ALL)
                    .map_err(|e| failed(&e))?;
                recorder
                    .log_scene(&world, &builder.model)
                    .map_err(|e| failed(&e))?;
                let hooks = recorder.clone();
                run.physics_env_mut()
                    .ok_or_else(|| {
                        anyhow!("--cameras records the arm: it needs --backend physics")
                    })?
                    .set_hooks(Some(Box::new(move || hooks.world_hook())));
                recorder
            }
        };
        Ok(Curves {
            arm,
            recorder,
            file,
            returns: Default::default(),
            failures: 0,
            epsilon,
            steps: 0,
        })
    }

    fn log(&mut self, record: &EpisodeRecord) {
        self.returns.push_back(record.ret);
        if self.returns.len() > 20 {
            self.returns.pop_front();
        }
        self.failures += (record.outcome == tabletop_learn::Outcome::Failed) as u32;
        let average = self.returns.iter().sum::<f64>() / self.returns.len() as f64;
        let _ = self.recorder.log_training_episode(
            record.episode,
            record.ret,
            average,
            self.failures,
            self.epsilon,
        );
    }

    fn finish(self, path: &Path) -> Result<()> {
        // Ended and checked before it is moved into place: never a torn file under its name.
        self.recorder
            .finish()
            .map_err(|e| anyhow!("--rerun {}: {e}", path.display()))?;
        self.file.commit()
    }
}

pub fn run(args: TrainArgs) -> Result<()> {
    let out = args.out.clone();
    let run = if args.resume {
        TrainingRun::resume(&out)?
    } else {
        let (loaded, spec) = args.learn.resolve(args.eval_episodes)?;
        let config = RunConfig::new(&args.learn.backend, &loaded, &spec);
        TrainingRun::create(&out, config, loaded, args.force)?
    };
    let mut run = run.checkpoint_every(args.checkpoint_every);
    let episodes = run.spec.episodes;
    let interrupted = Arc::new(AtomicBool::new(false));
    {
        let flag = interrupted.clone();
        // Ctrl-C finishes the episode under way, saves, and stops.
        let _ = ctrlc::set_handler(move || flag.store(true, Ordering::SeqCst));
    }
    let started = Instant::now();
    let done_before = run.done_before();
    let progress = bar(episodes as u64, "episodes");
    progress.set_position(done_before as u64);
    let mut curves = match &args.rerun {
        Some(path) => {
            // A resumed run rewrites its own recording whole.
            crate::output::check_new_file(path, args.force || args.resume)?;
            let epsilon = run.spec.sarsa.epsilon;
            Some(Curves::create(
                path,
                epsilon,
                args.cameras.then_some(&mut run),
            )?)
        }
        None => None,
    };
    if let Some(curves) = &mut curves {
        // A resumed run's recording holds the whole run.
        run.records().iter().for_each(|r| curves.log(r));
    }
    let mut observer = TrainObserver {
        bar: EpisodeBar(progress.clone()),
        curves,
    };
    let finished = run.train(&mut observer, &interrupted)?;
    progress.finish_and_clear();
    if let (Some(curves), Some(path)) = (observer.curves.take(), &args.rerun) {
        curves.finish(path)?;
    }
    if !finished {
        bail!(
            "interrupted after {} of {episodes} episodes, saved in {}: go on with `tabletop train --resume --out {}`",
            run.records().len(),
            out.display(),
            out.display()
        );
    }
    let seconds = started.elapsed().as_secs_f64();
    let backend = run.config.backend.clone();
    let (summary, _) = run.finish()?;

    let t = &summary.training;
    outln!(
        "trained {} episodes ({} steps, {} of them now) on the {} backend in {seconds:.2} s: {} final, {} failed, {} truncated; \
         mean return of the last 100: {:.3}",
        t.episodes,
        t.steps,
        t.episodes as usize - done_before,
        backend,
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
