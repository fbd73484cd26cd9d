//! `tabletop train`: one SARSA run, written to a folder; on the physics backend it saves its
//! progress every K episodes and `--resume` goes on from there.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use anyhow::{Context, Result, anyhow, bail};
use clap::Args;
use rand_pcg::Pcg64Mcg;
use serde::{Deserialize, Serialize};
use tabletop_learn::{
    Checkpoint, EpisodeRecord, Experience, Learner, LearnerState, MeanStd, RunSpec,
    TrainingSummary, episodes_csv, evaluate, moving_average,
};
use tabletop_report::{Curve, Figure, Stroke};

use crate::backend::AnyEnv;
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
}

/// Watches training: the progress bar, and the learning curves in a recording.
struct TrainObserver {
    bar: EpisodeBar,
    curves: Option<Curves>,
}

impl tabletop_learn::Observer for TrainObserver {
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
}

impl Curves {
    fn create(path: &Path, epsilon: f64) -> Result<Curves> {
        let file = crate::output::TempFile::new(path);
        let recorder = tabletop_record::Recorder::save(file.temp(), 30.0)
            .map_err(|e| anyhow!("--rerun {}: {e}", path.display()))?;
        Ok(Curves {
            recorder,
            file,
            returns: Default::default(),
            failures: 0,
            epsilon,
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

    fn finish(self) -> Result<()> {
        self.recorder.flush();
        self.file.commit()
    }
}

/// `summary.json`.
#[derive(Serialize)]
pub struct Summary {
    pub scene: String,
    pub size: String,
    pub backend: String,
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

/// `progress.json`: where an unfinished run stands, beside its `q.bin`.
#[derive(Serialize, Deserialize)]
struct Progress {
    format: u32,
    learner: LearnerState,
    /// The affordance source's own stream (per-query oracle noise), if it has one.
    affordance_stream: Option<Pcg64Mcg>,
    records: Vec<EpisodeRecord>,
}

const PROGRESS_FORMAT: u32 = 1;

fn read_json<T: for<'de> Deserialize<'de>>(path: &Path) -> Result<T> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
    serde_json::from_str(&text)
        .map_err(|e| anyhow!("{}: not a valid progress file: {e}", path.display()))
}

fn write_checkpoint(
    out: &Path,
    spec: &RunSpec,
    learner: &Learner,
    stream: Option<Pcg64Mcg>,
    records: &[EpisodeRecord],
) -> Result<()> {
    let checkpoint = Checkpoint {
        grid: spec.scene.grid,
        q: learner.q.clone(),
    };
    write_atomic(&out.join("q.bin"), &checkpoint.to_bytes())?;
    write_experience(out, spec, learner)?;
    write_atomic(&out.join("episodes.csv"), episodes_csv(records).as_bytes())?;
    let progress = Progress {
        format: PROGRESS_FORMAT,
        learner: learner.state(),
        affordance_stream: stream,
        records: records.to_vec(),
    };
    write_atomic(
        &out.join("progress.json"),
        serde_json::to_string(&progress)?.as_bytes(),
    )
}

/// `experience.bin`: what a learner using techniques beyond the paper's keeps besides its
/// Q-table (the model of what it saw, the planning queue).
fn write_experience(out: &Path, spec: &RunSpec, learner: &Learner) -> Result<()> {
    match learner.experience() {
        Some(e) => write_atomic(&out.join(EXPERIENCE_FILE), &e.to_bytes(&spec.scene.grid)),
        None => Ok(()),
    }
}

pub const EXPERIENCE_FILE: &str = "experience.bin";

/// Reads the `experience.bin` beside a run's `q.bin`, for a run of `spec`.
pub fn read_experience(dir: &Path, spec: &RunSpec) -> Result<Experience> {
    let path = dir.join(EXPERIENCE_FILE);
    let bytes = std::fs::read(&path).with_context(|| {
        format!(
            "cannot read {}: a run with {} keeps its experience there",
            path.display(),
            spec.method.label()
        )
    })?;
    Experience::from_bytes(
        &bytes,
        &spec.scene.grid,
        spec.method.techniques,
        spec.max_steps,
    )
    .map_err(|e| anyhow!("{}: {e}", path.display()))
}

pub fn run(args: TrainArgs) -> Result<()> {
    let out = args.out.clone();
    let (config, loaded) = if args.resume {
        if out.join("summary.json").exists() {
            bail!(
                "{} holds a finished run (summary.json exists): nothing to resume",
                out.display()
            );
        }
        let config = RunConfig::read(&out.join("config.toml"))?;
        let loaded = config.loaded_scene()?;
        (config, loaded)
    } else {
        let (loaded, spec) = args.learn.resolve(args.eval_episodes)?;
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
        (config, loaded)
    };
    let spec = config.spec(&loaded);
    let grid = spec.scene.grid;
    let mut env = AnyEnv::new(&config.backend, &loaded, spec.max_steps)?;
    if !args.resume {
        // Only once the backend is known to build: a failed run writes nothing.
        prepare_dir(&out, "summary.json", args.force)?;
        write_atomic(&out.join("config.toml"), config.to_toml().as_bytes())?;
    }
    let mut affordances = spec.method.affordances.build_for_run(grid, spec.seed);
    let mut learner = spec.learner(&env);
    let mut records = Vec::new();
    if args.resume {
        let q_path = out.join("q.bin");
        let bytes =
            std::fs::read(&q_path).with_context(|| format!("cannot read {}", q_path.display()))?;
        let checkpoint =
            Checkpoint::from_bytes(&bytes).map_err(|e| anyhow!("{}: {e}", q_path.display()))?;
        if checkpoint.grid != grid {
            bail!(
                "{} is for another table than {}",
                q_path.display(),
                loaded.source
            );
        }
        let progress: Progress = read_json(&out.join("progress.json"))?;
        if progress.format != PROGRESS_FORMAT
            || progress.records.len() != progress.learner.episodes as usize
        {
            bail!(
                "{}: an inconsistent progress file",
                out.join("progress.json").display()
            );
        }
        learner.q = checkpoint.q;
        learner = learner.resume(progress.learner);
        if learner.experience().is_some() {
            learner.set_experience(read_experience(&out, &spec)?);
        }
        if let Some(stream) = progress.affordance_stream {
            affordances.set_stream(stream);
        }
        records = progress.records;
    }

    let every = args
        .checkpoint_every
        .unwrap_or(if config.backend == "physics" { 25 } else { 0 });
    let interrupted = Arc::new(AtomicBool::new(false));
    {
        let flag = interrupted.clone();
        // Ctrl-C finishes the episode under way, saves, and stops.
        let _ = ctrlc::set_handler(move || flag.store(true, Ordering::SeqCst));
    }
    let started = Instant::now();
    let done_before = records.len();
    let progress = bar(spec.episodes as u64, "episodes");
    progress.set_position(done_before as u64);
    let mut curves = match &args.rerun {
        Some(path) => {
            // A resumed run rewrites its own recording whole.
            crate::output::check_new_file(path, args.force || args.resume)?;
            Some(Curves::create(path, spec.sarsa.epsilon)?)
        }
        None => None,
    };
    if let Some(curves) = &mut curves {
        // A resumed run's recording holds the whole run.
        records.iter().for_each(|r| curves.log(r));
    }
    let mut observer = TrainObserver {
        bar: EpisodeBar(progress.clone()),
        curves,
    };
    while learner.episodes() < spec.episodes {
        records.push(learner.run_episode(&mut env, &mut affordances, &mut observer));
        let done = learner.episodes();
        let stop = interrupted.load(Ordering::SeqCst);
        if stop || (every > 0 && done.is_multiple_of(every) && done < spec.episodes) {
            write_checkpoint(&out, &spec, &learner, affordances.stream(), &records)?;
        }
        if stop {
            progress.finish_and_clear();
            if let Some(curves) = observer.curves.take() {
                curves.finish()?;
            }
            bail!(
                "interrupted after {done} of {} episodes, saved in {}: go on with `tabletop train --resume --out {}`",
                spec.episodes,
                out.display(),
                out.display()
            );
        }
    }
    progress.finish_and_clear();
    if let Some(curves) = observer.curves.take() {
        curves.finish()?;
    }
    let seconds = started.elapsed().as_secs_f64();
    learner.consolidate();

    let evaluation = evaluate(
        &mut env,
        &learner.q,
        &mut learner.shielded(&mut affordances, &grid),
        spec.method.mode,
        spec.eval_episodes,
        spec.seed,
    );
    let training = TrainingSummary::of(&records);
    let summary = Summary {
        scene: loaded.source.clone(),
        size: loaded.size(),
        backend: config.backend.clone(),
        method: spec.method.label(),
        seed: spec.seed,
        evaluation: EvaluationSummary {
            episodes: evaluation.episodes.len(),
            returns: evaluation.mean_std(),
            success_rate: evaluation.success_rate(),
            failure_rate: evaluation.failure_rate(),
        },
        q_table: QTableSummary {
            storage: learner.q.storage().name().into(),
            stored_states: learner.q.stored_states(),
            memory_bytes: learner.q.memory_bytes(),
        },
        training,
    };

    write_atomic(&out.join("episodes.csv"), episodes_csv(&records).as_bytes())?;
    write_experience(&out, &spec, &learner)?;
    let checkpoint = Checkpoint { grid, q: learner.q };
    write_atomic(&out.join("q.bin"), &checkpoint.to_bytes())?;
    let returns: Vec<f64> = records.iter().map(|r| r.ret).collect();
    let figure = learning_curve(
        &format!("{} table, {}", loaded.size(), spec.method.label()),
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
    let _ = std::fs::remove_file(out.join("progress.json"));

    let t = &summary.training;
    outln!(
        "trained {} episodes ({} steps, {} of them now) on the {} backend in {seconds:.2} s: {} final, {} failed, {} truncated; \
         mean return of the last 100: {:.3}",
        t.episodes,
        t.steps,
        t.episodes as usize - done_before,
        config.backend,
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
