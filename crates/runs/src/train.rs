//! A training run in its folder: `config.toml`, `episodes.csv`, `summary.json`, `q.bin`,
//! `curve.png`, and while unfinished `progress.json`, from which it resumes.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};

use anyhow::{Context, Result, anyhow, bail};
use rand_pcg::Pcg64Mcg;
use serde::{Deserialize, Serialize};
use tabletop_grid::Affordances as _;
use tabletop_learn::{
    AffordanceSource, Checkpoint, EpisodeRecord, Experience, Learner, LearnerState, MeanStd,
    Observer, RunSpec, TrainingSummary, episodes_csv, evaluate, moving_average,
};
use tabletop_report::{Curve, Figure, Stroke};

use crate::backend::AnyEnv;
use crate::config::RunConfig;
use crate::output::{OutputLock, prepare_dir, write_atomic, write_png};
use crate::scene_file::LoadedScene;
use crate::sensing::{Eyes, SharedSight};

/// `summary.json`.
#[derive(Clone, Debug, Serialize, Deserialize)]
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

#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct EvaluationSummary {
    pub episodes: usize,
    pub returns: MeanStd,
    pub success_rate: f64,
    pub failure_rate: f64,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct QTableSummary {
    pub storage: String,
    pub stored_states: u64,
    pub memory_bytes: u64,
}

/// `progress.json`: where an unfinished run stands, beside its `q.bin`.
#[derive(Debug, PartialEq, Serialize, Deserialize)]
pub struct Progress {
    format: u32,
    learner: LearnerState,
    /// The affordance source's own stream (per-query oracle noise), if it has one.
    affordance_stream: Option<Pcg64Mcg>,
    records: Vec<EpisodeRecord>,
    /// The episodes of the checkpoint files it goes with (`progress-N.q.bin`, and
    /// `progress-N.experience.bin` for a learner that keeps experience); absent in files of
    /// earlier builds, which resumed from `q.bin` and `experience.bin`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    generation: Option<u32>,
}

const PROGRESS_FORMAT: u32 = 1;

impl Progress {
    /// A `progress.json` from its text, checked; `source` names the file in messages.
    pub fn parse(text: &str, source: &str) -> Result<Progress> {
        let progress: Progress = serde_json::from_str(text)
            .map_err(|e| anyhow!("{source}: not a valid progress file: {e}"))?;
        if progress.format != PROGRESS_FORMAT
            || progress.records.len() != progress.learner.episodes as usize
        {
            bail!("{source}: an inconsistent progress file");
        }
        Ok(progress)
    }

    pub fn to_json(&self) -> String {
        serde_json::to_string(self).expect("a progress file serialises")
    }
}

/// The files of a run folder.
pub const SUMMARY_FILE: &str = "summary.json";
pub const CONFIG_FILE: &str = "config.toml";
pub const PROGRESS_FILE: &str = "progress.json";
pub const EXPERIENCE_FILE: &str = "experience.bin";
/// What a learning affordance source (an online camera model) had learned when training ended,
/// so that `eval` plays the shield the run's own evaluation kept to.
pub const AFFORDANCES_FILE: &str = "affordances.bin";

/// A run being trained in its folder.
pub struct TrainingRun {
    pub out: PathBuf,
    pub config: RunConfig,
    pub scene: LoadedScene,
    pub spec: RunSpec,
    env: AnyEnv,
    affordances: AffordanceSource,
    learner: Learner,
    records: Vec<EpisodeRecord>,
    done_before: usize,
    /// Checkpoint every this many episodes (0: only when stopped and at the end).
    checkpoint_every: u32,
    /// Held while the run writes to its folder.
    lock: Option<OutputLock>,
}

impl TrainingRun {
    /// A new run of `config` on `scene` in `out`: refused if `out` holds a finished run, unless
    /// `force`. Only once the backend is known to build is anything written.
    pub fn create(out: &Path, config: RunConfig, scene: LoadedScene, force: bool) -> Result<Self> {
        let mut run = Self::start(out, config, scene)?;
        run.lock = Some(OutputLock::acquire(out)?);
        prepare_dir(
            out,
            SUMMARY_FILE,
            force,
            &[PROGRESS_FILE, EXPERIENCE_FILE, AFFORDANCES_FILE],
        )?;
        remove_checkpoint_files(out, None)?;
        write_atomic(&out.join(CONFIG_FILE), run.config.to_toml().as_bytes())?;
        Ok(run)
    }

    /// The unfinished run in `out`, from its last checkpoint; its `config.toml` gives the rest.
    pub fn resume(out: &Path) -> Result<Self> {
        if out.join(SUMMARY_FILE).exists() {
            // A run killed between its summary and the removal of its last checkpoint left
            // that checkpoint (and its lock): tidied here, the folder holds the run alone.
            if let Ok(_lock) = OutputLock::acquire(out) {
                let _ = std::fs::remove_file(out.join(PROGRESS_FILE));
                let _ = remove_checkpoint_files(out, None);
            }
            bail!(
                "{} holds a finished run ({SUMMARY_FILE} exists): nothing to resume",
                out.display()
            );
        }
        let lock = OutputLock::acquire(out)?;
        let config = RunConfig::read(&out.join(CONFIG_FILE))?;
        let scene = config.loaded_scene()?;
        let mut run = Self::start(out, config, scene)?;
        run.lock = Some(lock);
        let progress_path = out.join(PROGRESS_FILE);
        let text = std::fs::read_to_string(&progress_path).with_context(|| {
            format!(
                "cannot read {}: the run saved no checkpoint to resume from",
                progress_path.display()
            )
        })?;
        let progress = Progress::parse(&text, &progress_path.display().to_string())?;
        let (q_path, experience_path) = match progress.generation {
            Some(g) => (
                out.join(checkpoint_file(g, "q")),
                out.join(checkpoint_file(g, "experience")),
            ),
            None => (out.join("q.bin"), out.join(EXPERIENCE_FILE)),
        };
        let bytes =
            std::fs::read(&q_path).with_context(|| format!("cannot read {}", q_path.display()))?;
        let checkpoint =
            Checkpoint::from_bytes(&bytes).map_err(|e| anyhow!("{}: {e}", q_path.display()))?;
        if checkpoint.grid != run.spec.scene.grid {
            bail!(
                "{} is for another table than {}",
                q_path.display(),
                run.scene.source
            );
        }
        let mut learner = std::mem::replace(&mut run.learner, run.spec.learner(&run.env));
        learner.q = checkpoint.q;
        learner = learner.resume(progress.learner);
        if learner.experience().is_some() {
            learner.set_experience(read_experience_file(&experience_path, &run.spec)?);
        }
        run.learner = learner;
        if let Some(stream) = progress.affordance_stream {
            run.affordances.set_stream(stream);
        }
        if let (Some(g), Some(_)) = (progress.generation, run.affordances.learned()) {
            // What the affordance source learned before the checkpoint.
            restore_learned(
                &mut run.affordances,
                &out.join(checkpoint_file(g, "affordances")),
            )?;
        }
        run.done_before = progress.records.len();
        run.records = progress.records;
        Ok(run)
    }

    fn start(out: &Path, config: RunConfig, scene: LoadedScene) -> Result<Self> {
        let spec = config.spec(&scene);
        let (env, affordances) = crate::camera_source::run_environment(
            &config.backend,
            &scene,
            spec.max_steps,
            &spec.method,
            spec.seed,
        )?;
        let learner = spec.learner(&env);
        let checkpoint_every = if config.backend == "physics" { 25 } else { 0 };
        Ok(TrainingRun {
            out: out.to_path_buf(),
            config,
            scene,
            spec,
            env,
            affordances,
            learner,
            records: Vec::new(),
            done_before: 0,
            checkpoint_every,
            lock: None,
        })
    }

    /// Checkpoint every `every` episodes instead of the backend's default (25 on physics, only
    /// at the end on the grid).
    pub fn checkpoint_every(mut self, every: Option<u32>) -> Self {
        if let Some(every) = every {
            self.checkpoint_every = every;
        }
        self
    }

    /// The physics backend's environment (None on the grid): to watch its worlds.
    pub fn physics_env_mut(&mut self) -> Option<&mut tabletop_robot::PhysicsEnv> {
        self.env.physics_mut()
    }

    /// Makes the run's physics environment sense with `eyes` (see [`AnyEnv::sensing`]), before
    /// it trains; the grid backend refuses.
    pub fn sense(&mut self, eyes: Option<Eyes>) -> Result<SharedSight> {
        match &self.env {
            AnyEnv::Grid(_) => {
                bail!("the grid backend has no world to sense: use --backend physics")
            }
            AnyEnv::Sensing(_) => bail!(
                "the run already senses with its camera model's cameras: collect a dataset with another affordance source"
            ),
            AnyEnv::Physics(_) => {}
        }
        let (env, sight) = AnyEnv::sensing(&self.scene, self.spec.max_steps, eyes)?;
        self.env = env;
        Ok(sight)
    }

    /// The episodes run so far, those of earlier sessions included.
    pub fn records(&self) -> &[EpisodeRecord] {
        &self.records
    }

    /// Episodes the run had done when this session began.
    pub fn done_before(&self) -> usize {
        self.done_before
    }

    /// Trains until the last episode, or until `stop` is raised: then the episode under way
    /// ends, the run is saved, and this returns false.
    pub fn train(&mut self, observer: &mut dyn Observer, stop: &AtomicBool) -> Result<bool> {
        self.train_saving(&mut Watching(observer), stop)
    }

    /// [`TrainingRun::train`] with an observer that saves what it gathered before each
    /// checkpoint (a dataset's rows).
    pub fn train_saving(
        &mut self,
        observer: &mut dyn RunObserver,
        stop: &AtomicBool,
    ) -> Result<bool> {
        let every = self.checkpoint_every;
        while self.learner.episodes() < self.spec.episodes {
            let record = self
                .learner
                .run_episode(&mut self.env, &mut self.affordances, observer);
            self.records.push(record);
            let done = self.learner.episodes();
            let stopped = stop.load(Ordering::SeqCst);
            if stopped || (every > 0 && done.is_multiple_of(every) && done < self.spec.episodes) {
                observer.before_checkpoint(done)?;
                self.write_checkpoint()?;
            }
            if stopped {
                return Ok(false);
            }
        }
        Ok(true)
    }

    /// Saves where the run stands. A checkpoint's own files (`progress-N.q.bin`,
    /// `progress-N.experience.bin`) are written first, then `progress.json` naming them, then
    /// the older ones are removed: killed at any moment, `progress.json` names a whole set.
    /// `q.bin`, `experience.bin` and `episodes.csv` follow for people and `eval`.
    fn write_checkpoint(&mut self) -> Result<()> {
        let generation = self.learner.episodes();
        let checkpoint = Checkpoint {
            grid: self.spec.scene.grid,
            q: self.learner.q.clone(),
        };
        let q_bytes = checkpoint.to_bytes();
        write_atomic(&self.out.join(checkpoint_file(generation, "q")), &q_bytes)?;
        let experience = self
            .learner
            .experience()
            .map(|e| e.to_bytes(&self.spec.scene.grid));
        if let Some(bytes) = &experience {
            write_atomic(
                &self.out.join(checkpoint_file(generation, "experience")),
                bytes,
            )?;
        }
        if let Some(bytes) = self.affordances.learned() {
            write_atomic(
                &self.out.join(checkpoint_file(generation, "affordances")),
                &bytes,
            )?;
        }
        let progress = Progress {
            format: PROGRESS_FORMAT,
            learner: self.learner.state(),
            affordance_stream: self.affordances.stream(),
            records: self.records.clone(),
            generation: Some(generation),
        };
        write_atomic(&self.out.join(PROGRESS_FILE), progress.to_json().as_bytes())?;
        remove_checkpoint_files(&self.out, Some(generation))?;
        write_atomic(&self.out.join("q.bin"), &q_bytes)?;
        if let Some(bytes) = &experience {
            write_atomic(&self.out.join(EXPERIENCE_FILE), bytes)?;
        }
        write_atomic(
            &self.out.join("episodes.csv"),
            episodes_csv(&self.records).as_bytes(),
        )
    }

    /// After training: the greedy evaluation, the final files, `summary.json` last (it marks
    /// the run as complete).
    pub fn finish(mut self) -> Result<(Summary, Vec<EpisodeRecord>)> {
        if self.learner.episodes() < self.spec.episodes {
            bail!(
                "{}: {} of {} episodes trained: train to the end before finishing",
                self.out.display(),
                self.learner.episodes(),
                self.spec.episodes
            );
        }
        let spec = &self.spec;
        let grid = spec.scene.grid;
        if let Some(bytes) = self.affordances.learned() {
            write_atomic(&self.out.join(AFFORDANCES_FILE), &bytes)?;
        }
        self.learner.consolidate();
        let evaluation = evaluate(
            &mut self.env,
            &self.learner.q,
            &mut self.learner.shielded(&mut self.affordances, &grid),
            spec.method.mode,
            spec.eval_episodes,
            spec.seed,
            self.learner.replanner(&grid),
        );
        let summary = Summary {
            scene: self.scene.source.clone(),
            size: self.scene.size(),
            backend: self.config.backend.clone(),
            method: spec.method.label(),
            seed: spec.seed,
            evaluation: EvaluationSummary {
                episodes: evaluation.episodes.len(),
                returns: evaluation.mean_std(),
                success_rate: evaluation.success_rate(),
                failure_rate: evaluation.failure_rate(),
            },
            q_table: QTableSummary {
                storage: self.learner.q.storage().name().into(),
                stored_states: self.learner.q.stored_states(),
                memory_bytes: self.learner.q.memory_bytes(),
            },
            training: TrainingSummary::of(&self.records),
        };
        let out = &self.out;
        write_atomic(
            &out.join("episodes.csv"),
            episodes_csv(&self.records).as_bytes(),
        )?;
        write_experience(out, spec, &self.learner)?;
        let checkpoint = Checkpoint {
            grid,
            q: self.learner.q,
        };
        write_atomic(&out.join("q.bin"), &checkpoint.to_bytes())?;
        let returns: Vec<f64> = self.records.iter().map(|r| r.ret).collect();
        let figure = learning_curve(
            &format!("{} table, {}", self.scene.size(), spec.method.label()),
            &returns,
        );
        write_png(&out.join("curve.png"), &figure, (960, 540))?;
        write_atomic(
            &out.join(SUMMARY_FILE),
            serde_json::to_string_pretty(&summary)?.as_bytes(),
        )?;
        let _ = std::fs::remove_file(out.join(PROGRESS_FILE));
        remove_checkpoint_files(out, None)?;
        Ok((summary, self.records))
    }
}

/// An observer of a run that saves what it gathers with the run: told before each checkpoint,
/// so that its files count the episodes the checkpoint does.
pub trait RunObserver: Observer {
    fn before_checkpoint(&mut self, episodes: u32) -> Result<()>;
}

/// An observer that only watches.
struct Watching<'a>(&'a mut dyn Observer);

impl Observer for Watching<'_> {
    fn on_step(
        &mut self,
        state: tabletop_grid::StateCode,
        action: tabletop_grid::Action,
        step: &tabletop_grid::Step,
    ) {
        self.0.on_step(state, action, step)
    }

    fn on_episode(&mut self, record: &EpisodeRecord) {
        self.0.on_episode(record)
    }
}

impl RunObserver for Watching<'_> {
    fn before_checkpoint(&mut self, _episodes: u32) -> Result<()> {
        Ok(())
    }
}

/// Gives `source` back what it had learned, as saved at `path` (a checkpoint's, or a finished
/// run's [`AFFORDANCES_FILE`]).
pub fn restore_learned(source: &mut AffordanceSource, path: &Path) -> Result<()> {
    let bytes = std::fs::read(path).with_context(|| format!("cannot read {}", path.display()))?;
    source
        .restore_learned(&bytes)
        .map_err(|e| anyhow!("{}: {e}", path.display()))
}

/// `progress-N.q.bin`, `progress-N.experience.bin`, `progress-N.affordances.bin` (what a learning
/// affordance source learned): a checkpoint's own files.
fn checkpoint_file(generation: u32, what: &str) -> String {
    format!("progress-{generation}.{what}.bin")
}

/// Removes the checkpoint files in `out` of every generation but `keep`.
fn remove_checkpoint_files(out: &Path, keep: Option<u32>) -> Result<()> {
    let entries =
        std::fs::read_dir(out).with_context(|| format!("cannot list {}", out.display()))?;
    for entry in entries.flatten() {
        let name = entry.file_name().to_string_lossy().into_owned();
        let generation = name
            .strip_prefix("progress-")
            .and_then(|rest| rest.split_once('.'))
            .and_then(|(g, rest)| {
                ["q.bin", "experience.bin", "affordances.bin"]
                    .contains(&rest)
                    .then(|| g.parse::<u32>().ok())
            })
            .flatten();
        if generation.is_some() && generation != keep {
            std::fs::remove_file(entry.path())
                .with_context(|| format!("cannot remove {}", entry.path().display()))?;
        }
    }
    Ok(())
}

/// `experience.bin`: what a learner using techniques beyond the paper's keeps besides its
/// Q-table (the model of what it saw, the planning queue).
fn write_experience(out: &Path, spec: &RunSpec, learner: &Learner) -> Result<()> {
    match learner.experience() {
        Some(e) => write_atomic(&out.join(EXPERIENCE_FILE), &e.to_bytes(&spec.scene.grid)),
        None => Ok(()),
    }
}

/// Reads the `experience.bin` beside a run's `q.bin`, for a run of `spec`.
pub fn read_experience(dir: &Path, spec: &RunSpec) -> Result<Experience> {
    read_experience_file(&dir.join(EXPERIENCE_FILE), spec)
}

fn read_experience_file(path: &Path, spec: &RunSpec) -> Result<Experience> {
    let bytes = std::fs::read(path).with_context(|| {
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
        x_values: None,
    }
}
