//! Rerun recordings of the tabletop (rerun 0.36.3): the world in 3D frame by frame, the grid
//! steps as text and plots, training curves; to a `.rrd` file, a running viewer, or a spawned
//! one.
//!
//! Entity paths:
//! - static: `world` (Z up), `world/table`, `world/arm/<link>/<shape k>` (the URDF's visual
//!   shapes in each link's frame), `world/cup/shape`, `world/sponge/shape`;
//! - per simulated frame (timeline `sim_time`): `world/arm/<link>` and `world/cup`,
//!   `world/sponge` poses, `world/cells` (colour by dirt), `dirt/wiped` (each cell's wiped
//!   fraction, one series per cell), `world/tool_target`, `robot/suction`, and once the cup
//!   breaks `world/events/broken` and `events`;
//! - per grid step (timelines `step` and `episode`): `grid/log`, `grid/reward`, `grid/return`,
//!   `grid/q` and `grid/afforded` (one series per action), `grid/outcome`;
//! - per training episode (timeline `episode`): `training/return`,
//!   `training/moving_average`, `training/failures`, `training/epsilon`.
//!
//! ```
//! use tabletop_physics::{ArmModel, PhysicsConfig, World};
//! use tabletop_record::Recorder;
//!
//! // A recording of a world at rest, for rerun's viewer (`rerun rest.rrd`).
//! let path = std::env::temp_dir().join("tabletop-doc-rest.rrd");
//! let model = ArmModel::builtin();
//! let mut world = World::new(&PhysicsConfig::default(), 3, 1, &model, 1, 0)?;
//! let recorder = Recorder::save(&path, 30.0)?;
//! recorder.log_scene(&world, &model)?;
//! for _ in 0..240 {
//!     world.step()?;
//!     recorder.frame(&world, false)?;
//! }
//! recorder.finish()?;
//! assert!(std::fs::metadata(&path)?.len() > 0);
//! # std::fs::remove_file(&path)?;
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

mod cameras;
mod file;
mod scene;

use std::path::Path;
use std::sync::{Arc, Mutex};

use rerun::blueprint::{
    Blueprint, Horizontal, Spatial3DView, TextLogView, TimeSeriesView, Vertical,
};
use rerun::{RecordingStream, RecordingStreamBuilder};
use tabletop_camera::{Images, Renderer};
use tabletop_physics::{ArmModel, Object, StepHook, World};
use thiserror::Error;

pub use cameras::camera_path;
pub use file::read_recording;
pub use scene::{CLEAN_COLOR, DIRTY_COLOR, cell_color};

/// What can go wrong making or writing a recording.
#[derive(Debug, Error)]
pub enum RecordError {
    #[error("cannot record: {0}")]
    Rerun(#[from] rerun::RecordingStreamError),
    #[error("cannot write the recording: {0}")]
    Write(String),
    #[error("not a whole recording: {0}")]
    Read(String),
}

/// Where frames stand: the rate, the next frame's time, the offset that makes `sim_time` run on
/// across episodes (each episode's world starts its clock at 0).
#[derive(Debug)]
struct Frames {
    period: f64,
    next: f64,
    offset: f64,
    last: f64,
    count: u64,
    broken: bool,
    /// A grid step began: its first frame is logged whatever the rate.
    step_started: bool,
    /// Worlds (episodes) started so far.
    worlds: u32,
}

/// A recording stream and its frame clock. Clones share both.
#[derive(Clone)]
pub struct Recorder {
    stream: RecordingStream,
    frames: Arc<Mutex<Frames>>,
    /// Whether the per-action plots have their series names yet.
    series_named: Arc<Mutex<bool>>,
    /// The file written, for a recording saved to one.
    file: Option<file::RecordingFile>,
    /// The cameras it logs, if asked.
    cameras: Option<Arc<Mutex<cameras::CameraLog>>>,
}

/// One grid step, as the recording shows it.
#[derive(Clone, Debug)]
pub struct GridStepLog<'a> {
    pub episode: u32,
    pub step: u32,
    pub action: &'a str,
    pub reward: f32,
    pub ret: f64,
    /// `(action name, Q-value)` of the state the step started from.
    pub q_values: Vec<(&'a str, f32)>,
    /// `(action name, afforded)`.
    pub afforded: Vec<(&'a str, bool)>,
    pub outcome: String,
}

impl Recorder {
    fn with_stream(stream: RecordingStream, rate_hz: f64) -> Recorder {
        Recorder {
            stream,
            frames: Arc::new(Mutex::new(Frames {
                period: 1.0 / rate_hz,
                next: 0.0,
                offset: 0.0,
                last: 0.0,
                count: 0,
                broken: false,
                step_started: false,
                worlds: 0,
            })),
            series_named: Arc::new(Mutex::new(false)),
            file: None,
            cameras: None,
        }
    }

    /// A recording written to `path` with `layout`: nothing written is lost unseen (see
    /// [`Recorder::finish`]).
    fn save_with(path: &Path, layout: Blueprint, rate_hz: f64) -> Result<Recorder, RecordError> {
        let file = file::RecordingFile::create(path)?;
        let stream = builder(layout).set_sinks(vec![file.sink()])?;
        Ok(Recorder {
            file: Some(file),
            ..Recorder::with_stream(stream, rate_hz)
        })
    }

    /// A recording written to `path` (`.rrd`), `rate_hz` frames per simulated second.
    pub fn save(path: &Path, rate_hz: f64) -> Result<Recorder, RecordError> {
        Recorder::save_with(path, arm_layout(), rate_hz)
    }

    /// A recording of training curves only, written to `path`.
    pub fn save_curves(path: &Path) -> Result<Recorder, RecordError> {
        Recorder::save_with(path, curves_layout(), 30.0)
    }

    /// A recording streamed to a running viewer (rerun's default address when `url` is None).
    pub fn connect(url: Option<&str>, rate_hz: f64) -> Result<Recorder, RecordError> {
        let builder = builder(arm_layout());
        let stream = match url {
            Some(url) => builder.connect_grpc_opts(url.to_string())?,
            None => builder.connect_grpc()?,
        };
        Ok(Recorder::with_stream(stream, rate_hz))
    }

    /// A recording streamed to a viewer started for it (the `rerun` executable on the PATH).
    pub fn spawn(rate_hz: f64) -> Result<Recorder, RecordError> {
        let stream = builder(arm_layout()).spawn()?;
        Ok(Recorder::with_stream(stream, rate_hz))
    }

    /// Logs `renderer`'s cameras too: each one's pose at every frame, and its `images` at the
    /// first frame of each episode and of each grid step ([`Recorder::begin_step`]).
    pub fn with_cameras(
        mut self,
        renderer: Renderer,
        images: Images,
    ) -> Result<Recorder, RecordError> {
        let log = cameras::CameraLog::new(&self.stream, renderer, images)?;
        self.cameras = Some(Arc::new(Mutex::new(log)));
        Ok(self)
    }

    /// Logs frames only at the start of an episode and of a grid step (and when the cup
    /// breaks), not at a rate: for long runs, such as training.
    pub fn at_steps_only(self) -> Recorder {
        self.frames.lock().expect("not poisoned").period = f64::INFINITY;
        self
    }

    pub fn stream(&self) -> &RecordingStream {
        &self.stream
    }

    /// Frames logged so far.
    pub fn frames(&self) -> u64 {
        self.frames.lock().expect("not poisoned").count
    }

    /// The static scene: coordinates, the table, the arm's shapes, the cup and the sponge.
    pub fn log_scene(&self, world: &World, model: &ArmModel) -> Result<(), RecordError> {
        scene::log_static(&self.stream, world, model)
    }

    /// Starts an episode: its world's clock starts at 0, the recording's runs on; logs the
    /// first frame.
    pub fn start_episode(&self, episode: u32, world: &World) -> Result<(), RecordError> {
        self.next_world(episode);
        self.frame(world, true)
    }

    /// A new world's clock starts at 0: the recording's runs on past the last frame.
    fn next_world(&self, episode: u32) {
        let mut f = self.frames.lock().expect("not poisoned");
        // Frames only at steps have no rate: the next world starts a frame's time later.
        let gap = if f.period.is_finite() {
            f.period
        } else {
            1.0 / 30.0
        };
        f.offset = f.last + gap;
        f.next = 0.0;
        f.broken = false;
        f.step_started = self.cameras.is_some() || f.period.is_infinite();
        f.worlds = episode + 1;
        self.stream.set_time_sequence("episode", episode as i64);
    }

    /// A step hook for a world built without the caller seeing it (a training episode's): it
    /// starts the world's episode on the recording, then logs its frames as
    /// [`Recorder::frame_hook`] does.
    pub fn world_hook(&self) -> StepHook {
        let episode = self.frames.lock().expect("not poisoned").worlds;
        self.next_world(episode);
        self.frame_hook()
    }

    /// Logs a frame of `world` if one is due at its time (always when `force`).
    pub fn frame(&self, world: &World, force: bool) -> Result<(), RecordError> {
        let mut f = self.frames.lock().expect("not poisoned");
        let t = world.time();
        // A break is shown the moment it happens, whatever the rate.
        let breaks_now = !f.broken && world.breakage().is_some();
        let step_starts = std::mem::take(&mut f.step_started);
        if !force && !breaks_now && !step_starts && t + 1e-9 < f.next {
            return Ok(());
        }
        f.next = t + f.period;
        f.last = f.offset + t;
        f.count += 1;
        self.stream.set_duration_secs("sim_time", f.last);
        scene::log_frame(&self.stream, world)?;
        if let Some(cameras) = &self.cameras {
            let mut cameras = cameras.lock().expect("not poisoned");
            cameras.due |= step_starts;
            cameras.log(&self.stream, world, force)?;
        }
        if !f.broken
            && let Some(breakage) = world.breakage()
        {
            f.broken = true;
            scene::log_break(&self.stream, world, &breakage.to_string())?;
        }
        Ok(())
    }

    /// A step hook that logs frames at the recording's rate: give it to each world.
    pub fn frame_hook(&self) -> StepHook {
        let recorder = self.clone();
        Box::new(move |world: &World| {
            // A recording that fails to log must not stop the simulation.
            let _ = recorder.frame(world, false);
        })
    }

    /// Starts grid step `global_step`: the frames of its primitive, and a break among them,
    /// carry its number on the `step` timeline.
    pub fn begin_step(&self, global_step: u64) {
        self.stream.set_time_sequence("step", global_step as i64);
        // With cameras, or frames only at steps, a step's first frame is logged whatever the
        // rate (a plain recording keeps its rate alone).
        let mut f = self.frames.lock().expect("not poisoned");
        f.step_started = self.cameras.is_some() || f.period.is_infinite();
    }

    /// Logs one grid step (after its primitive), at `global_step` on the `step` timeline.
    pub fn log_grid_step(&self, global_step: u64, log: &GridStepLog) -> Result<(), RecordError> {
        let s = &self.stream;
        s.set_time_sequence("step", global_step as i64);
        s.set_time_sequence("episode", log.episode as i64);
        s.log(
            "grid/log",
            &rerun::TextLog::new(format!(
                "episode {} step {}: {} → {}, reward {:+.2}, return {:+.2}",
                log.episode, log.step, log.action, log.outcome, log.reward, log.ret
            )),
        )?;
        s.log("grid/outcome", &rerun::TextLog::new(log.outcome.clone()))?;
        s.log("grid/reward", &rerun::Scalars::single(log.reward as f64))?;
        s.log("grid/return", &rerun::Scalars::single(log.ret))?;
        if !log.q_values.is_empty() {
            let names: Vec<&str> = log.q_values.iter().map(|(a, _)| *a).collect();
            let mut named = self.series_named.lock().expect("not poisoned");
            if !*named {
                // One plot per quantity, a named line per action.
                s.log_static(
                    "grid/q",
                    &rerun::SeriesLines::new().with_names(names.clone()),
                )?;
                s.log_static(
                    "grid/afforded",
                    &rerun::SeriesLines::new().with_names(names),
                )?;
                *named = true;
            }
            s.log(
                "grid/q",
                &rerun::Scalars::new(log.q_values.iter().map(|(_, q)| *q as f64)),
            )?;
            s.log(
                "grid/afforded",
                &rerun::Scalars::new(log.afforded.iter().map(|(_, a)| *a as u8 as f64)),
            )?;
        }
        Ok(())
    }

    /// Logs one training episode's figures on the `episode` timeline.
    pub fn log_training_episode(
        &self,
        episode: u32,
        ret: f64,
        moving_average: f64,
        failures: u32,
        epsilon: f64,
    ) -> Result<(), RecordError> {
        let s = &self.stream;
        s.set_time_sequence("episode", episode as i64);
        s.log("training/return", &rerun::Scalars::single(ret))?;
        s.log(
            "training/moving_average",
            &rerun::Scalars::single(moving_average),
        )?;
        s.log(
            "training/failures",
            &rerun::Scalars::single(failures as f64),
        )?;
        s.log("training/epsilon", &rerun::Scalars::single(epsilon))?;
        Ok(())
    }

    /// Writes out what is buffered.
    pub fn flush(&self) {
        let _ = self.stream.flush_blocking();
    }

    /// Writes out what is buffered and, for a recording saved to a file, ends the file (the
    /// end-of-stream marker and footer): the file is then whole, or this is the first error
    /// writing it (a full disk). What clones log afterwards is dropped.
    pub fn finish(&self) -> Result<(), RecordError> {
        let flushed = self
            .stream
            .flush_blocking()
            .map_err(|e| RecordError::Write(e.to_string()));
        match &self.file {
            // The file's own error, the first, says more than the flush's.
            Some(file) => file.finish().and(flushed),
            None => flushed,
        }
    }
}

/// The object's entity path.
fn builder(layout: Blueprint) -> RecordingStreamBuilder {
    RecordingStreamBuilder::new("tabletop").with_default_blueprint(layout)
}

/// The default layout of a recording of the arm: the 3D view first and three times as wide as
/// the column beside it, which holds the grid's plots and the step log (the viewer's own
/// layout would give every entity group an equal tile).
pub fn arm_layout() -> Blueprint {
    Blueprint::new(
        Horizontal::new([
            Spatial3DView::new("arm").with_origin("/world").into(),
            Vertical::new([
                TimeSeriesView::new("return, reward, Q")
                    .with_origin("/grid")
                    .into(),
                TimeSeriesView::new("training")
                    .with_origin("/training")
                    .into(),
                TextLogView::new("steps").with_origin("/grid/log").into(),
            ])
            .into(),
        ])
        .with_column_shares([3.0, 1.0]),
    )
}

/// The default layout of a recording of training curves.
pub fn curves_layout() -> Blueprint {
    Blueprint::new(Vertical::new([TimeSeriesView::new("training")
        .with_origin("/training")
        .into()]))
}

pub fn object_path(object: Object) -> &'static str {
    match object {
        Object::Cup => "world/cup",
        Object::Sponge => "world/sponge",
    }
}
