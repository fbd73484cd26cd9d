//! `PhysicsVectorCore`: N physics environments stepped in parallel on a thread pool with the
//! GIL released, their camera frames batched into numpy arrays, with Gymnasium 1.x's
//! next-step autoreset. Each environment draws its episodes' seeds as a single `PhysicsEnv`
//! would (the Python class passes them in), so environment i steps exactly as a single
//! environment seeded alike.

use numpy::ndarray::{Array1, Array2, ArrayD, IxDyn};
use numpy::{IntoPyArray, PyArray1, PyReadonlyArray1};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use rayon::prelude::*;
use tabletop_grid::{Action, Affordances, Env, Grid, State, StateCode};
use tabletop_robot::PhysicsEnv;

use crate::cameras::{CameraRig, CameraSpec, scene_renderer};
use crate::core::{MaskSpec, Masks};
use crate::errors::{reset_needed, to_py};
use crate::exclusive::Exclusive;
use crate::options::{self, Observation, Table};
use crate::scenes::load_scene;
use crate::step_info::step_cost;
use crate::vector::mask_rows;

/// One environment, its masks, its cameras and what its last step did.
struct Slot {
    env: PhysicsEnv,
    masks: Masks,
    rig: Option<CameraRig>,
    state: StateCode,
    /// Ended on the last call: reset on this one.
    ended: bool,
    reward: f64,
    terminated: bool,
    truncated: bool,
    cost: f64,
}

impl Slot {
    fn mask(&mut self) -> u8 {
        match &mut self.masks {
            Masks::Rules => self.env.action_mask().bits(),
            Masks::Source(source) => source.afforded(self.state).bits(),
        }
    }

    /// Resets with `seed`, then renders what the observation holds.
    /// Starts an episode with `seed`, from `start` when given (checked as a start).
    fn reset(&mut self, seed: u64, start: Option<&State>) -> Result<(), String> {
        self.state = match start {
            None => self.env.reset(seed),
            Some(start) => self.env.reset_to(seed, start)?,
        };
        self.ended = false;
        self.observe();
        Ok(())
    }

    /// One call's work for this environment: `action`, or the reset it is due.
    fn advance(&mut self, action: Action, next_seed: u64) {
        if self.ended {
            self.reset(next_seed, None)
                .expect("the scene's start builds");
            (self.reward, self.terminated, self.truncated, self.cost) = (0.0, false, false, 0.0);
        } else {
            let step = self.env.step(action);
            self.state = step.observation;
            self.ended = step.terminated || step.truncated;
            (self.reward, self.terminated, self.truncated, self.cost) = (
                f64::from(step.reward),
                step.terminated,
                step.truncated,
                step_cost(step.info.status),
            );
            self.observe();
        }
    }

    fn observe(&mut self) {
        if let Some(rig) = &mut self.rig {
            rig.render_observed(self.env.world().expect("reset built a world"));
        }
    }
}

type StepArrays<'py> = (
    Bound<'py, PyAny>,
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray1<bool>>,
    Bound<'py, PyArray1<bool>>,
    Bound<'py, numpy::PyArray2<bool>>,
    Bound<'py, PyArray1<bool>>,
    Bound<'py, PyArray1<f64>>,
);

#[pyclass(module = "tabletop._core")]
pub struct PhysicsVectorCore {
    slots: Exclusive<Vec<Slot>>,
    pool: rayon::ThreadPool,
    mask_spec: MaskSpec,
    grid: Grid,
    observation: Observation,
    specs: (Vec<CameraSpec>, Vec<&'static str>),
    started: bool,
    #[pyo3(get)]
    source: String,
}

impl PhysicsVectorCore {
    /// The batched observation: codes `[N]`, flags `[N, F]`, or a dict of both and each
    /// camera image `[N, …]`.
    fn observations<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let grid = self.grid;
        let slots = self.slots.get_mut();
        let codes: Vec<i64> = slots.iter().map(|s| s.state.0 as i64).collect();
        let features = || {
            let f = grid.feature_count();
            let mut out = vec![0i8; codes.len() * f];
            for (row, &code) in out.chunks_exact_mut(f).zip(&codes) {
                grid.write_features(StateCode(code as u64), row);
            }
            Array2::from_shape_vec((codes.len(), f), out)
                .expect("one row per environment")
                .into_pyarray(py)
                .into_any()
        };
        match self.observation {
            Observation::Discrete => Ok(Array1::from(codes.clone()).into_pyarray(py).into_any()),
            Observation::Features => Ok(features()),
            Observation::Cameras => {
                let obs = PyDict::new(py);
                obs.set_item("state", Array1::from(codes.clone()).into_pyarray(py))?;
                obs.set_item("features", features())?;
                let (specs, images) = &self.specs;
                for (c, (name, width, height, _, _)) in specs.iter().enumerate() {
                    let frames = || {
                        slots
                            .iter()
                            .map(|s| &s.rig.as_ref().expect("cameras").frames()[c])
                    };
                    let n = slots.len();
                    if images.contains(&"rgb") {
                        let data: Vec<u8> = frames().flat_map(|f| f.rgb.iter().copied()).collect();
                        let a = ArrayD::from_shape_vec(IxDyn(&[n, *height, *width, 3]), data)
                            .expect("one frame per environment");
                        obs.set_item(format!("{name}_rgb"), a.into_pyarray(py))?;
                    }
                    if images.contains(&"depth") {
                        let data: Vec<f32> =
                            frames().flat_map(|f| f.depth.iter().copied()).collect();
                        let a = ArrayD::from_shape_vec(IxDyn(&[n, *height, *width]), data)
                            .expect("one frame per environment");
                        obs.set_item(format!("{name}_depth"), a.into_pyarray(py))?;
                    }
                    if images.contains(&"segmentation") {
                        let data: Vec<u16> = frames()
                            .flat_map(|f| f.segmentation.iter().copied())
                            .collect();
                        let a = ArrayD::from_shape_vec(IxDyn(&[n, *height, *width]), data)
                            .expect("one frame per environment");
                        obs.set_item(format!("{name}_segmentation"), a.into_pyarray(py))?;
                    }
                }
                Ok(obs.into_any())
            }
        }
    }

    fn masks<'py>(&mut self, py: Python<'py>) -> Bound<'py, numpy::PyArray2<bool>> {
        let bits: Vec<u8> = self.slots.get_mut().iter_mut().map(Slot::mask).collect();
        mask_rows(py, &self.grid, &bits)
    }

    /// Refuses `len` values of `what` unless one per environment.
    fn check_count(&mut self, what: &str, len: usize) -> PyResult<()> {
        let n = self.slots.get_mut().len();
        if len != n {
            return Err(PyValueError::new_err(format!(
                "{len} {what} for {n} environments: expected one per environment"
            )));
        }
        Ok(())
    }
}

#[pymethods]
impl PhysicsVectorCore {
    #[new]
    #[pyo3(signature = (scene, num_envs, max_steps=None, affordances="rules", accuracy=0.9, oracle_noise="fixed", observation="discrete", cameras=None, images=vec!["rgb".to_string(), "depth".to_string()], threads=None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        scene: &str,
        num_envs: i64,
        max_steps: Option<i64>,
        affordances: &str,
        accuracy: f64,
        oracle_noise: &str,
        observation: &str,
        cameras: Option<Vec<String>>,
        images: Vec<String>,
        threads: Option<i64>,
    ) -> PyResult<PhysicsVectorCore> {
        let observation = options::observation(observation, true)?;
        let num_envs = options::at_least_one("num_envs", num_envs)? as usize;
        let max_steps = options::max_steps(max_steps)?;
        let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
        let threads = match threads {
            None => num_envs.min(cores),
            Some(t) => options::at_least_one("threads", t)? as usize,
        };
        let loaded = load_scene(scene).map_err(to_py)?;
        let grid = loaded.scene.grid;
        let mask_spec =
            MaskSpec::parse(affordances, accuracy, oracle_noise, grid).map_err(to_py)?;
        let builder = loaded.physics().map_err(to_py)?;
        let rig = if observation == Observation::Cameras {
            let renderer = scene_renderer(py, &loaded, &builder)?;
            Some(CameraRig::new(renderer, cameras, &images, None, 1)?)
        } else {
            if cameras.is_some() {
                return Err(PyValueError::new_err(
                    "cameras choose what a cameras observation shows: pass observation='cameras'",
                ));
            }
            None
        };
        let specs = rig
            .as_ref()
            .map_or((Vec::new(), Vec::new()), |r| (r.specs(), r.image_names()));
        let slots = (0..num_envs)
            .map(|i| {
                let env = PhysicsEnv::new(builder.clone(), loaded.scene, max_steps)
                    .map_err(|e| anyhow::anyhow!("scene {}: {e}", loaded.source))?;
                Ok(Slot {
                    env,
                    masks: mask_spec.build(grid, i as u64),
                    // The renderer's shapes are shared; each environment has its own buffers.
                    rig: rig.clone(),
                    state: StateCode(0),
                    ended: false,
                    reward: 0.0,
                    terminated: false,
                    truncated: false,
                    cost: 0.0,
                })
            })
            .collect::<anyhow::Result<Vec<_>>>()
            .map_err(to_py)?;
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .thread_name(|i| format!("tabletop-physics-{i}"))
            .build()
            .map_err(|e| PyValueError::new_err(format!("threads: cannot start {threads}: {e}")))?;
        Ok(PhysicsVectorCore {
            slots: Exclusive::new(slots),
            pool,
            mask_spec,
            grid,
            observation,
            specs,
            started: false,
            source: loaded.source,
        })
    }

    #[getter]
    fn num_envs(&mut self) -> usize {
        self.slots.get_mut().len()
    }

    #[getter]
    fn threads(&self) -> usize {
        self.pool.current_num_threads()
    }

    /// `(width, height, states, actions, features)`.
    #[getter]
    fn table(&self) -> Table {
        options::table(&self.grid)
    }

    fn camera_specs(&self) -> (Vec<CameraSpec>, Vec<&'static str>) {
        self.specs.clone()
    }

    /// Resets every environment: `seeds[i]` starts environment i's episode and, when
    /// `source_seeds` is given, redraws its affordance noise. Returns `(observations, masks)`.
    #[pyo3(signature = (seeds, source_seeds=None, starts=None))]
    fn reset<'py>(
        &mut self,
        py: Python<'py>,
        seeds: Vec<u64>,
        source_seeds: Option<Vec<u64>>,
        starts: Option<Bound<'py, PyAny>>,
    ) -> PyResult<(Bound<'py, PyAny>, Bound<'py, numpy::PyArray2<bool>>)> {
        self.check_count("seeds", seeds.len())?;
        let starts = crate::options::start_states(&self.grid, starts.as_ref(), seeds.len())?;
        if let Some(s) = &source_seeds {
            self.check_count("source seeds", s.len())?;
            let (spec, grid) = (&self.mask_spec, self.grid);
            for (slot, &seed) in self.slots.get_mut().iter_mut().zip(s) {
                slot.masks = spec.build(grid, seed);
            }
        }
        let (pool, slots) = (&self.pool, self.slots.get_mut());
        py.detach(|| {
            pool.install(|| {
                slots
                    .par_iter_mut()
                    .zip(&seeds)
                    .zip(&starts)
                    .map(|((slot, &seed), start)| slot.reset(seed, start.as_ref()))
                    .collect::<Result<Vec<()>, String>>()
            })
        })
        .map_err(|e| PyValueError::new_err(format!("reset options[\"state\"]: {e}")))?;
        self.started = true;
        Ok((self.observations(py)?, self.masks(py)))
    }

    /// One action per environment; an environment that ended on the last call is reset with
    /// its `next_seeds` entry instead. Returns `(observations, rewards, terminated, truncated,
    /// masks, reset, costs)`, `reset[i]` saying that environment i was reset on this call and
    /// `costs[i]` 1.0 where its step failed.
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        actions: PyReadonlyArray1<'py, i64>,
        next_seeds: Vec<u64>,
    ) -> PyResult<StepArrays<'py>> {
        if !self.started {
            return Err(reset_needed(
                py,
                "step() before reset(): call reset() to start the episodes".into(),
            ));
        }
        let actions = actions
            .as_slice()
            .map_err(|_| PyValueError::new_err("actions must be a contiguous array"))?;
        self.check_count("actions", actions.len())?;
        self.check_count("next seeds", next_seeds.len())?;
        let count = self.grid.action_count() as i64;
        if let Some((i, a)) = actions
            .iter()
            .enumerate()
            .find(|(_, a)| !(0..count).contains(*a))
        {
            return Err(PyValueError::new_err(format!(
                "action {a} of environment {i} is out of range: expected ints in [0, {count})"
            )));
        }
        let (pool, slots) = (&self.pool, self.slots.get_mut());
        let reset: Vec<bool> = slots.iter().map(|s| s.ended).collect();
        py.detach(|| {
            pool.install(|| {
                slots
                    .par_iter_mut()
                    .zip(actions)
                    .zip(&next_seeds)
                    .for_each(|((slot, &a), &seed)| slot.advance(Action::ALL[a as usize], seed))
            })
        });
        let slots = self.slots.get_mut();
        let rewards: Vec<f64> = slots.iter().map(|s| s.reward).collect();
        let terminated: Vec<bool> = slots.iter().map(|s| s.terminated).collect();
        let truncated: Vec<bool> = slots.iter().map(|s| s.truncated).collect();
        let costs: Vec<f64> = slots.iter().map(|s| s.cost).collect();
        Ok((
            self.observations(py)?,
            rewards.into_pyarray(py),
            terminated.into_pyarray(py),
            truncated.into_pyarray(py),
            self.masks(py),
            reset.into_pyarray(py),
            costs.into_pyarray(py),
        ))
    }

    /// The current masks, `[num_envs, actions]`.
    fn action_masks<'py>(
        &mut self,
        py: Python<'py>,
    ) -> PyResult<Bound<'py, numpy::PyArray2<bool>>> {
        if !self.started {
            return Err(reset_needed(
                py,
                "action_masks() before reset(): call reset() first".into(),
            ));
        }
        Ok(self.masks(py))
    }
}
