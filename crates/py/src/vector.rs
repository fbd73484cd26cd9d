//! `VectorCore`: N grid environments stepped in one call, numpy arrays in and out, with
//! Gymnasium 1.x's next-step autoreset: an environment that ended on one call is reset on the
//! next, whose action for it is ignored (reward 0, neither terminated nor truncated).

use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray1, PyArray2, PyReadonlyArray1};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64Mcg;
use tabletop_grid::{Action, Affordances, Env, Grid, GridEnv, StateCode};

use crate::core::{MaskSpec, Masks};
use crate::errors::{reset_needed, to_py};
use crate::exclusive::Exclusive;
use crate::options::{self, Table};
use crate::scenes::load_scene;
use crate::step_info::step_cost;

struct Slot {
    env: GridEnv,
    masks: Masks,
    state: StateCode,
    /// Ended on the last call: reset on this one.
    ended: bool,
    /// Seeds of the episodes autoreset starts.
    seeds: Pcg64Mcg,
}

impl Slot {
    fn mask(&mut self) -> u8 {
        match &mut self.masks {
            Masks::Rules => self.env.action_mask().bits(),
            Masks::Source(source) => source.afforded(self.state).bits(),
        }
    }
}

type StepArrays<'py> = (
    Bound<'py, PyAny>,
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray1<bool>>,
    Bound<'py, PyArray1<bool>>,
    Bound<'py, PyArray2<bool>>,
    Bound<'py, PyArray1<f64>>,
);

#[pyclass(module = "tabletop._core")]
pub struct VectorCore {
    slots: Exclusive<Vec<Slot>>,
    mask_spec: MaskSpec,
    grid: Grid,
    features: bool,
    started: bool,
    #[pyo3(get)]
    source: String,
}

impl VectorCore {
    fn observations<'py>(&self, py: Python<'py>, codes: Vec<i64>) -> Bound<'py, PyAny> {
        if self.features {
            let f = self.grid.feature_count();
            let mut out = vec![0i8; codes.len() * f];
            for (row, &code) in out.chunks_exact_mut(f).zip(&codes) {
                self.grid.write_features(StateCode(code as u64), row);
            }
            Array2::from_shape_vec((codes.len(), f), out)
                .expect("one row per environment")
                .into_pyarray(py)
                .into_any()
        } else {
            codes.into_pyarray(py).into_any()
        }
    }

    fn mask_array<'py>(&self, py: Python<'py>, bits: &[u8]) -> Bound<'py, PyArray2<bool>> {
        mask_rows(py, &self.grid, bits)
    }
}

/// Masks as a `[N, actions]` bool array, one row per environment's bits.
pub fn mask_rows<'py>(py: Python<'py>, grid: &Grid, bits: &[u8]) -> Bound<'py, PyArray2<bool>> {
    let a = grid.action_count();
    let mut out = Vec::with_capacity(bits.len() * a);
    for &b in bits {
        out.extend((0..a).map(|i| b >> i & 1 == 1));
    }
    Array2::from_shape_vec((bits.len(), a), out)
        .expect("one row per environment")
        .into_pyarray(py)
}

#[pymethods]
impl VectorCore {
    #[new]
    #[pyo3(signature = (scene, num_envs, max_steps=None, affordances="rules", accuracy=0.9, oracle_noise="fixed", observation="discrete"))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        scene: &str,
        num_envs: i64,
        max_steps: Option<i64>,
        affordances: &str,
        accuracy: f64,
        oracle_noise: &str,
        observation: &str,
    ) -> PyResult<VectorCore> {
        let features = options::observation(observation, false)? == options::Observation::Features;
        let num_envs = options::at_least_one("num_envs", num_envs)? as usize;
        let max_steps = options::max_steps(max_steps)?;
        let loaded = load_scene(scene).map_err(to_py)?;
        let grid = loaded.scene.grid;
        let mask_spec =
            MaskSpec::parse(affordances, accuracy, oracle_noise, grid).map_err(to_py)?;
        let slots = (0..num_envs)
            .map(|i| Slot {
                env: GridEnv::new(loaded.scene, max_steps),
                masks: mask_spec.build(grid, i as u64),
                state: StateCode(0),
                ended: false,
                seeds: Pcg64Mcg::seed_from_u64(i as u64),
            })
            .collect();
        Ok(VectorCore {
            slots: Exclusive::new(slots),
            mask_spec,
            grid,
            features,
            started: false,
            source: loaded.source,
        })
    }

    #[getter]
    fn num_envs(&mut self) -> usize {
        self.slots.get_mut().len()
    }

    /// `(width, height, states, actions, features)`.
    #[getter]
    fn table(&self) -> Table {
        options::table(&self.grid)
    }

    /// Resets every environment: `seeds[i]` seeds environment i's episodes (placements and,
    /// when `source_seeds` is given, its affordance noise). Returns `(observations, masks)`.
    #[pyo3(signature = (seeds, source_seeds=None, starts=None))]
    fn reset<'py>(
        &mut self,
        py: Python<'py>,
        seeds: Vec<u64>,
        source_seeds: Option<Vec<u64>>,
        starts: Option<Bound<'py, PyAny>>,
    ) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyArray2<bool>>)> {
        let n = self.slots.get_mut().len();
        if seeds.len() != n || source_seeds.as_ref().is_some_and(|s| s.len() != n) {
            return Err(PyValueError::new_err(format!(
                "{} seeds for {n} environments: expected one per environment",
                seeds.len()
            )));
        }
        let grid = self.grid;
        let starts = crate::options::start_states(&grid, starts.as_ref(), n)?;
        let mut codes = Vec::with_capacity(n);
        let mut bits = Vec::with_capacity(n);
        let spec = &self.mask_spec;
        for (i, slot) in self.slots.get_mut().iter_mut().enumerate() {
            if let Some(s) = &source_seeds {
                slot.masks = spec.build(grid, s[i]);
            }
            slot.seeds = Pcg64Mcg::seed_from_u64(seeds[i]);
            let seed = slot.seeds.random();
            slot.state = match &starts[i] {
                None => slot.env.reset(seed),
                Some(start) => slot.env.reset_to(seed, start).expect("a checked start"),
            };
            slot.ended = false;
            codes.push(slot.state.0 as i64);
            bits.push(slot.mask());
        }
        self.started = true;
        Ok((self.observations(py, codes), self.mask_array(py, &bits)))
    }

    /// One action per environment: `(observations, rewards, terminated, truncated, masks,
    /// costs)`, a cost 1.0 where the step failed.
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        actions: PyReadonlyArray1<'py, i64>,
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
        let n = self.slots.get_mut().len();
        let count = self.grid.action_count() as i64;
        if actions.len() != n {
            return Err(PyValueError::new_err(format!(
                "{} actions for {n} environments: expected one per environment",
                actions.len()
            )));
        }
        if let Some((i, a)) = actions
            .iter()
            .enumerate()
            .find(|(_, a)| !(0..count).contains(*a))
        {
            return Err(PyValueError::new_err(format!(
                "action {a} of environment {i} is out of range: expected ints in [0, {count})"
            )));
        }
        let mut codes = Vec::with_capacity(n);
        let mut rewards = Vec::with_capacity(n);
        let mut terminated = Vec::with_capacity(n);
        let mut truncated = Vec::with_capacity(n);
        let mut costs = Vec::with_capacity(n);
        let mut bits = Vec::with_capacity(n);
        for (slot, &a) in self.slots.get_mut().iter_mut().zip(actions) {
            if slot.ended {
                slot.state = slot.env.reset(slot.seeds.random());
                slot.ended = false;
                rewards.push(0.0);
                terminated.push(false);
                truncated.push(false);
                costs.push(0.0);
            } else {
                let step = slot.env.step(Action::ALL[a as usize]);
                slot.state = step.observation;
                slot.ended = step.terminated || step.truncated;
                rewards.push(f64::from(step.reward));
                terminated.push(step.terminated);
                truncated.push(step.truncated);
                costs.push(step_cost(step.info.status));
            }
            codes.push(slot.state.0 as i64);
            bits.push(slot.mask());
        }
        Ok((
            self.observations(py, codes),
            rewards.into_pyarray(py),
            terminated.into_pyarray(py),
            truncated.into_pyarray(py),
            self.mask_array(py, &bits),
            costs.into_pyarray(py),
        ))
    }

    /// The current masks, `[num_envs, actions]`.
    fn action_masks<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<bool>>> {
        if !self.started {
            return Err(reset_needed(
                py,
                "action_masks() before reset(): call reset() first".into(),
            ));
        }
        let bits: Vec<u8> = self.slots.get_mut().iter_mut().map(Slot::mask).collect();
        Ok(self.mask_array(py, &bits))
    }
}
