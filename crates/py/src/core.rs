//! `Core`: one environment on either backend, with its affordance source, observation kind and
//! optional rerun recording. The Python `GridEnv` and `PhysicsEnv` are thin classes over it.

use std::path::Path;

use numpy::PyArray1;
use pyo3::exceptions::{PyOSError, PyValueError};
use pyo3::intern;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use tabletop_grid::{Action, ActionMask, Affordances, Env, Grid, StateCode, Status, Truncation};
use tabletop_learn::{AffordanceSource, OracleNoise};
use tabletop_record::{GridStepLog, Recorder};
use tabletop_robot::{PhysicsEnv, WorldBuilder};
use tabletop_runs::config::{affordance_spec, load_affordances};
use tabletop_runs::{AnyEnv, BACKENDS};

use crate::cameras::{CameraRig, CameraSpec, scene_renderer};
use crate::errors::{reset_needed, to_py};
use crate::exclusive::Exclusive;
use crate::options::{self, Observation, Table};
use crate::scenes::load_scene;
use crate::step_info::{Names, mask_array, parse_action, step_cost, variation_dict};

/// Where an environment's masks come from.
pub enum Masks {
    /// The rules' true safe set in the backend's current state.
    Rules,
    Source(AffordanceSource),
}

/// A mask source by name, checked against the scene (a model must be for its table).
pub struct MaskSpec {
    spec: Option<tabletop_learn::AffordanceSpec>,
}

impl MaskSpec {
    pub fn parse(source: &str, accuracy: f64, noise: &str, grid: Grid) -> anyhow::Result<MaskSpec> {
        if source == "rules" {
            return Ok(MaskSpec { spec: None });
        }
        if source == "online" || source.starts_with("online:") {
            anyhow::bail!(
                "affordances: {source} learns from the frames and outcomes of a run: use it with `tabletop train --backend physics --affordances {source}`; an env's masks take rules, none, oracle or model:FILE"
            );
        }
        let noise = OracleNoise::parse(noise).map_err(|e| anyhow::anyhow!("oracle_noise: {e}"))?;
        let spec = affordance_spec(source, accuracy, noise).map_err(|e| {
            anyhow::anyhow!(
                "affordances: {}",
                e.to_string()
                    .replace(" none, oracle", " rules, none, oracle")
            )
        })?;
        let mut method = tabletop_learn::Method {
            affordances: spec,
            ..tabletop_learn::Method::classic()
        };
        load_affordances(&mut method, grid).map_err(|e| e.context("affordances"))?;
        if tabletop_runs::camera_source::camera_model(&method)?.is_some() {
            anyhow::bail!(
                "affordances: {source} is a camera model, whose masks come from the frames a run renders: use it with `tabletop train --backend physics --affordances {source}`, or give a state model (mlp, transformer)"
            );
        }
        Ok(MaskSpec {
            spec: Some(method.affordances),
        })
    }

    /// The source, its noise (if any) drawn from `seed`.
    pub fn build(&self, grid: Grid, seed: u64) -> Masks {
        match &self.spec {
            None => Masks::Rules,
            Some(spec) => Masks::Source(spec.build(grid, seed)),
        }
    }
}

/// Gymnasium's `(observation, reward, terminated, truncated, info)`.
type StepTuple<'py> = (Bound<'py, PyAny>, f64, bool, bool, Bound<'py, PyDict>);

struct Recording {
    recorder: Recorder,
    episodes: u32,
    step: u32,
    global_step: u64,
    ret: f64,
}

/// Where the episode stands, for the order of calls Gymnasium expects.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Phase {
    NeverReset,
    Running,
    Ended,
}

#[pyclass(module = "tabletop._core")]
pub struct Core {
    env: Exclusive<AnyEnv>,
    masks: Exclusive<Masks>,
    mask_spec: MaskSpec,
    grid: Grid,
    state: StateCode,
    observation: Observation,
    physics: bool,
    /// The cameras of a `cameras` observation or of `rgb_array` renders.
    cameras: Option<CameraRig>,
    /// Builds the world a grid environment renders (`rgb_array` on the grid).
    grid_worlds: Option<WorldBuilder>,
    phase: Phase,
    names: Names,
    recording: Option<Exclusive<Recording>>,
    #[pyo3(get)]
    source: String,
}

impl Core {
    fn mask(&mut self) -> ActionMask {
        match self.masks.get_mut() {
            Masks::Rules => self.env.get_mut().action_mask(),
            Masks::Source(source) => source.afforded(self.state),
        }
    }

    fn feature_array<'py>(&self, py: Python<'py>, state: StateCode) -> Bound<'py, PyAny> {
        let mut out = vec![0i8; self.grid.feature_count()];
        self.grid.write_features(state, &mut out);
        PyArray1::from_vec(py, out).into_any()
    }

    /// The observation of `state`; a `cameras` one holds the frames last rendered.
    fn observation<'py>(&self, py: Python<'py>, state: StateCode) -> PyResult<Bound<'py, PyAny>> {
        match self.observation {
            Observation::Discrete => Ok(state.0.into_pyobject(py)?.into_any()),
            Observation::Features => Ok(self.feature_array(py, state)),
            Observation::Cameras => {
                let obs = PyDict::new(py);
                obs.set_item(intern!(py, "state"), state.0)?;
                obs.set_item(intern!(py, "features"), self.feature_array(py, state))?;
                self.cameras
                    .as_ref()
                    .expect("a cameras observation has cameras")
                    .add_observation(py, &obs)?;
                Ok(obs.into_any())
            }
        }
    }

    /// Renders the observed cameras when the observation holds them (without the GIL, the
    /// environment's world being in `env`).
    fn observe_cameras(env: &AnyEnv, cameras: Option<&mut CameraRig>, observation: Observation) {
        if let (Observation::Cameras, Some(rig), AnyEnv::Physics(env)) = (observation, cameras, env)
        {
            rig.render_observed(env.world().expect("reset built a world"));
        }
    }
}

#[pymethods]
impl Core {
    /// `scene`: a shipped size or a scene file; `backend`: grid or physics; `affordances`: see
    /// [`MASK_SOURCES`]; `observation`: `discrete` (the state code) or `features`;
    /// `rerun`: a `.rrd` path to save a recording to, or `rerun+http://…` / `connect` to stream.
    #[new]
    /// `cameras`, `images`, `render_camera`, `camera_threads`: the cameras of a `cameras`
    /// observation and of `rgb_array` renders (`rgb_array`), see [`CameraRig::new`].
    #[pyo3(signature = (scene, backend="grid", max_steps=None, affordances="rules", accuracy=0.9, oracle_noise="fixed", observation="discrete", rerun=None, cameras=None, images=vec!["rgb".to_string(), "depth".to_string()], render_camera=None, rgb_array=false, camera_threads=1))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        scene: &str,
        backend: &str,
        max_steps: Option<i64>,
        affordances: &str,
        accuracy: f64,
        oracle_noise: &str,
        observation: &str,
        rerun: Option<&str>,
        cameras: Option<Vec<String>>,
        images: Vec<String>,
        render_camera: Option<&str>,
        rgb_array: bool,
        camera_threads: i64,
    ) -> PyResult<Core> {
        if !BACKENDS.contains(&backend) {
            return Err(PyValueError::new_err(format!(
                "backend `{backend}` is unknown: expected {}",
                BACKENDS.join(" or ")
            )));
        }
        let observation = options::observation(observation, backend == "physics")?;
        let camera_threads = options::at_least_one("camera_threads", camera_threads)? as usize;
        let max_steps = options::max_steps(max_steps)?;
        let loaded = load_scene(scene).map_err(to_py)?;
        let grid = loaded.scene.grid;
        let mask_spec =
            MaskSpec::parse(affordances, accuracy, oracle_noise, grid).map_err(to_py)?;
        let physics = backend == "physics";
        if rerun.is_some() && !physics {
            return Err(PyValueError::new_err(
                "render_mode rerun records the arm: it needs the physics backend",
            ));
        }
        let env = py
            .detach(|| AnyEnv::new(backend, &loaded, max_steps))
            .map_err(to_py)?;
        let recording = match rerun {
            None => None,
            Some(target) => {
                let recorder = if target.starts_with("rerun") || target == "connect" {
                    Recorder::connect((target != "connect").then_some(target), 30.0)
                } else {
                    Recorder::save(Path::new(target), 30.0)
                }
                .map_err(|e| PyValueError::new_err(format!("rerun {target}: {e}")))?;
                Some(Exclusive::new(Recording {
                    recorder,
                    episodes: 0,
                    step: 0,
                    global_step: 0,
                    ret: 0.0,
                }))
            }
        };
        let wants_cameras = observation == Observation::Cameras || rgb_array;
        let (camera_rig, grid_worlds) = if wants_cameras {
            let builder = loaded.physics().map_err(to_py)?;
            let renderer = scene_renderer(py, &loaded, &builder)?;
            let rig = CameraRig::new(renderer, cameras, &images, render_camera, camera_threads)?;
            (Some(rig), (!physics).then_some(builder))
        } else {
            if cameras.is_some() || render_camera.is_some() {
                return Err(PyValueError::new_err(
                    "cameras and render_camera choose what a cameras observation or an rgb_array render shows: pass observation='cameras' or render_mode='rgb_array'",
                ));
            }
            (None, None)
        };
        let masks = mask_spec.build(grid, 0);
        let mut core = Core {
            env: Exclusive::new(env),
            masks: Exclusive::new(masks),
            mask_spec,
            grid,
            state: StateCode(0),
            observation,
            physics,
            cameras: camera_rig,
            grid_worlds,
            phase: Phase::NeverReset,
            names: Names::new(py),
            recording,
            source: loaded.source,
        };
        if let Some(recording) = core.recording.as_mut() {
            let hooks = recording.get_mut().recorder.clone();
            if let AnyEnv::Physics(env) = core.env.get_mut() {
                env.set_hooks(Some(Box::new(move || hooks.frame_hook())));
            }
        }
        Ok(core)
    }

    /// `(width, height, states, actions, features)`.
    #[getter]
    fn table(&self) -> Table {
        options::table(&self.grid)
    }

    /// Checks a start state as `reset` would take it, changing nothing.
    fn check_start(&self, start: Bound<'_, PyAny>) -> PyResult<()> {
        options::checked_start(&self.grid, &start).map(|_| ())
    }

    /// Starts an episode: `seed` draws random placements, `source_seed` (when given) redraws
    /// the affordance source's noise, `start` (a state code or a decoded state) replaces the
    /// scene's start. Returns `(observation, info)`.
    #[pyo3(signature = (seed, source_seed=None, start=None))]
    fn reset<'py>(
        &mut self,
        py: Python<'py>,
        seed: u64,
        source_seed: Option<u64>,
        start: Option<Bound<'py, PyAny>>,
    ) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyDict>)> {
        // Refused before anything changes.
        let start = start
            .map(|s| options::checked_start(&self.grid, &s))
            .transpose()?;
        if let Some(s) = source_seed {
            *self.masks.get_mut() = self.mask_spec.build(self.grid, s);
        }
        let env = self.env.get_mut();
        let (cameras, observation) = (self.cameras.as_mut(), self.observation);
        let begin = |env: &mut AnyEnv| match &start {
            None => Ok(env.reset(seed)),
            Some(start) => env.reset_to(seed, start),
        };
        self.state = if self.physics {
            py.detach(|| {
                let state = begin(env)?;
                Core::observe_cameras(env, cameras, observation);
                Ok::<_, String>(state)
            })
        } else {
            begin(env)
        }
        .map_err(|e| PyValueError::new_err(format!("reset options[\"state\"]: {e}")))?;
        self.phase = Phase::Running;
        if let Some(recording) = self.recording.as_mut() {
            let recording = recording.get_mut();
            if let AnyEnv::Physics(env) = self.env.get_mut() {
                let world = env.world().expect("reset built a world");
                if recording.episodes == 0 {
                    recording
                        .recorder
                        .log_scene(world, &env.builder().model)
                        .map_err(|e| PyValueError::new_err(format!("rerun: {e}")))?;
                }
                recording
                    .recorder
                    .start_episode(recording.episodes, world)
                    .map_err(|e| PyValueError::new_err(format!("rerun: {e}")))?;
            }
            recording.episodes += 1;
            recording.step = 0;
            recording.ret = 0.0;
        }
        let mask = self.mask();
        let info = PyDict::new(py);
        info.set_item(
            intern!(py, "action_mask"),
            mask_array(py, mask, self.grid.action_count()),
        )?;
        info.set_item(
            intern!(py, "status"),
            self.names.status(py, Status::Running),
        )?;
        if let AnyEnv::Physics(env) = self.env.get_mut()
            && !env.builder().physics.variation.is_off()
        {
            info.set_item(intern!(py, "variation"), variation_dict(py, env.draw())?)?;
        }
        Ok((self.observation(py, self.state)?, info))
    }

    /// One action: `(observation, reward, terminated, truncated, info)`, as Gymnasium's `step`.
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        action: &Bound<'py, PyAny>,
    ) -> PyResult<StepTuple<'py>> {
        let actions = self.grid.action_count();
        let action = parse_action(action, actions)?;
        match self.phase {
            Phase::Running => {}
            Phase::NeverReset => return Err(reset_needed(py, "step() before reset(): call reset() to start an episode".into())),
            Phase::Ended => return Err(reset_needed(py, "step() after the episode ended (terminated or truncated): call reset() to start another".into())),
        }
        if let Some(recording) = self.recording.as_mut() {
            let recording = recording.get_mut();
            recording.global_step += 1;
            recording.recorder.begin_step(recording.global_step);
        }
        let env = self.env.get_mut();
        let (cameras, observation) = (self.cameras.as_mut(), self.observation);
        let step = if self.physics {
            py.detach(|| {
                let step = env.step(action);
                Core::observe_cameras(env, cameras, observation);
                step
            })
        } else {
            env.step(action)
        };
        let afforded = self.mask();
        if let Some(recording) = self.recording.as_mut() {
            let recording = recording.get_mut();
            recording.ret += step.reward as f64;
            recording
                .recorder
                .log_grid_step(
                    recording.global_step,
                    &GridStepLog {
                        episode: recording.episodes.saturating_sub(1),
                        step: recording.step,
                        action: action.name(),
                        reward: step.reward,
                        ret: recording.ret,
                        q_values: Vec::new(),
                        afforded: Vec::new(),
                        outcome: match &step.info.truncation {
                            Some(why) => format!("truncated ({why})"),
                            None => step.info.effect.name(),
                        },
                    },
                )
                .map_err(|e| PyValueError::new_err(format!("rerun: {e}")))?;
            recording.step += 1;
        }
        self.state = step.observation;
        if step.terminated || step.truncated {
            self.phase = Phase::Ended;
        }
        let info = PyDict::new(py);
        info.set_item(
            intern!(py, "action_mask"),
            mask_array(py, afforded, actions),
        )?;
        info.set_item(
            intern!(py, "effect"),
            self.names.effect(py, step.info.effect),
        )?;
        info.set_item(
            intern!(py, "failure"),
            self.names.failure(py, step.info.effect),
        )?;
        info.set_item(
            intern!(py, "status"),
            self.names.status(py, step.info.status),
        )?;
        // Safety-Gymnasium's and OmniSafe's convention: a cost of 1 on a step that failed.
        info.set_item(intern!(py, "cost"), step_cost(step.info.status))?;
        let breakage = self
            .env
            .get_mut()
            .physics()
            .and_then(|env| env.breakage().map(|b| b.to_string()));
        info.set_item(intern!(py, "breakage"), breakage)?;
        match &step.info.truncation {
            None => info.set_item(intern!(py, "truncation"), py.None())?,
            Some(Truncation::StepLimit) => {
                info.set_item(intern!(py, "truncation"), self.names.step_limit.bind(py))?
            }
            Some(other) => info.set_item(intern!(py, "truncation"), other.to_string())?,
        }
        Ok((
            self.observation(py, step.observation)?,
            f64::from(step.reward),
            step.terminated,
            step.truncated,
            info,
        ))
    }

    /// The afforded set in the current state, as a fresh bool array (MaskablePPO's
    /// `action_masks`).
    fn action_masks<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<bool>>> {
        if self.phase == Phase::NeverReset {
            return Err(reset_needed(
                py,
                "action_masks() before reset(): call reset() first".into(),
            ));
        }
        let mask = self.mask();
        Ok(mask_array(py, mask, self.grid.action_count()))
    }

    /// The current state, decoded: `{"code", "dirty", "arm", "cup", "sponge", "held"}`.
    fn state<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let s = self.grid.decode_fields(self.state);
        let d = PyDict::new(py);
        d.set_item("code", self.state.0)?;
        d.set_item(
            "dirty",
            s.dirty_cells()
                .map(u32::from)
                .filter(|&c| c < self.grid.cells())
                .collect::<Vec<_>>(),
        )?;
        d.set_item("arm", s.arm)?;
        d.set_item("cup", s.cup)?;
        d.set_item("sponge", s.sponge)?;
        d.set_item("held", s.held.map(|o| o.name()))?;
        Ok(d)
    }

    /// The features of a state code, as the `features` observation gives them.
    fn features<'py>(&self, py: Python<'py>, code: u64) -> PyResult<Bound<'py, PyArray1<i8>>> {
        self.grid
            .decode(StateCode(code))
            .map_err(|e| PyValueError::new_err(e.to_string()))?;
        let mut out = vec![0i8; self.grid.feature_count()];
        self.grid.write_features(StateCode(code), &mut out);
        Ok(PyArray1::from_vec(py, out))
    }

    /// `(name, width, height, far, segment names)` of each observed camera, and the images
    /// each gives: what a `cameras` observation's spaces are built from.
    fn camera_specs(&self) -> (Vec<CameraSpec>, Vec<&'static str>) {
        match &self.cameras {
            Some(rig) => (rig.specs(), rig.image_names()),
            None => (Vec::new(), Vec::new()),
        }
    }

    /// The render camera's RGB of the current state (H×W×3 uint8): on the physics backend the
    /// world as it stands, on the grid the world built in the grid state (the arm at hover
    /// height over its cell, nothing stepped but the settling of a new world).
    fn render_rgb<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        if self.phase == Phase::NeverReset {
            return Err(reset_needed(
                py,
                "render() before reset(): call reset() first".into(),
            ));
        }
        let Some(rig) = self.cameras.as_mut() else {
            return Err(PyValueError::new_err(
                "render_mode is not rgb_array: this environment has no camera to render",
            ));
        };
        let env = self.env.get_mut();
        match (&self.grid_worlds, env) {
            (None, AnyEnv::Physics(env)) => {
                let (env, shown): (&mut PhysicsEnv, &mut CameraRig) = (env, &mut *rig);
                py.detach(move || shown.render_shown(env.world().expect("reset built a world")))
            }
            (Some(builder), _) => {
                let state = self
                    .grid
                    .decode(self.state)
                    .map_err(|e| PyValueError::new_err(e.to_string()))?;
                py.detach(|| {
                    let (world, _) = builder.build(&state).map_err(|e| e.to_string())?;
                    rig.render_shown(&world);
                    Ok::<_, String>(())
                })
                .map_err(|e| PyValueError::new_err(format!("render: {e}")))?;
            }
            (None, _) => {
                unreachable!("a grid environment's cameras come with its builder")
            }
        }
        Ok(rig.shown_rgb(py))
    }

    /// Ends a recording: writes out what it holds and, saved to a file, the file's end. A write
    /// that failed on the way (a full disk) is an `OSError` here rather than a torn file passed
    /// off as whole; closing again does nothing.
    fn close(&mut self) -> PyResult<()> {
        match self.recording.take() {
            Some(recording) => recording
                .into_inner()
                .recorder
                .finish()
                .map_err(|e| PyOSError::new_err(e.to_string())),
            None => Ok(()),
        }
    }
}

/// Seconds the Rust `Env` takes for `actions` on `scene` (reset when an episode ends): the
/// benchmark's reference for the same steps from Python.
#[pyfunction]
pub fn time_rollout(
    py: Python<'_>,
    scene: &str,
    backend: &str,
    actions: Vec<usize>,
    seed: u64,
) -> PyResult<f64> {
    let loaded = load_scene(scene).map_err(to_py)?;
    let mut env = AnyEnv::new(backend, &loaded, 100).map_err(to_py)?;
    let count = loaded.scene.grid.action_count();
    let actions = actions
        .into_iter()
        .map(|a| Action::ALL.get(a).copied().filter(|x| x.index() < count))
        .collect::<Option<Vec<_>>>()
        .ok_or_else(|| PyValueError::new_err(format!("actions must be in [0, {count})")))?;
    Ok(py.detach(|| {
        env.reset(seed);
        let start = std::time::Instant::now();
        for &a in &actions {
            let step = env.step(a);
            if step.terminated || step.truncated {
                env.reset(seed);
            }
        }
        start.elapsed().as_secs_f64()
    }))
}
