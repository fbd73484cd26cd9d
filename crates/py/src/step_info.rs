//! What a step gives Python besides the observation: interned names of effects, failures and
//! statuses, the mask as a fresh array, the action parsed from any integer, the cost, and an
//! episode's variation.

use numpy::PyArray1;
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::intern;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyInt, PyString};
use tabletop_grid::{Action, ActionMask, Effect, Failure, Object, Status};

/// Interned strings of what a step did, built once.
pub struct Names {
    effects: Vec<(Effect, Py<PyString>)>,
    failures: Vec<(Failure, Py<PyString>)>,
    statuses: [Py<PyString>; 3],
    pub step_limit: Py<PyString>,
}

impl Names {
    pub fn new(py: Python<'_>) -> Names {
        let mut effects = vec![Effect::Moved, Effect::NoOp, Effect::Cleaned];
        for o in [Object::Cup, Object::Sponge] {
            effects.push(Effect::Picked(o));
            effects.push(Effect::Placed(o));
        }
        effects.extend(Failure::ALL.map(Effect::Failed));
        let intern = |s: &str| PyString::intern(py, s).unbind();
        Names {
            effects: effects
                .into_iter()
                .map(|e| (e, intern(&e.name())))
                .collect(),
            failures: Failure::ALL
                .iter()
                .map(|&f| (f, intern(f.name())))
                .collect(),
            statuses: ["running", "final", "failed"].map(intern),
            step_limit: intern("step limit"),
        }
    }

    pub fn effect<'py>(&self, py: Python<'py>, effect: Effect) -> Bound<'py, PyString> {
        let (_, name) = self
            .effects
            .iter()
            .find(|(e, _)| *e == effect)
            .expect("every effect is named");
        name.bind(py).clone()
    }

    pub fn failure<'py>(&self, py: Python<'py>, effect: Effect) -> Option<Bound<'py, PyString>> {
        match effect {
            Effect::Failed(f) => self
                .failures
                .iter()
                .find(|(g, _)| *g == f)
                .map(|(_, n)| n.bind(py).clone()),
            _ => None,
        }
    }

    pub fn status<'py>(&self, py: Python<'py>, status: Status) -> Bound<'py, PyString> {
        let i = match status {
            Status::Running => 0,
            Status::Final => 1,
            Status::Failed => 2,
        };
        self.statuses[i].bind(py).clone()
    }
}

/// The mask as a fresh numpy bool array.
pub fn mask_array<'py>(
    py: Python<'py>,
    mask: ActionMask,
    actions: usize,
) -> Bound<'py, PyArray1<bool>> {
    let mut bools = [false; 7];
    for (i, b) in bools.iter_mut().enumerate().take(actions) {
        *b = mask.bits() >> i & 1 == 1;
    }
    PyArray1::from_slice(py, &bools[..actions])
}

/// An action given from Python: an integer (Python's or numpy's) in `0..actions`.
pub fn parse_action(action: &Bound<'_, PyAny>, actions: usize) -> PyResult<Action> {
    // A bool is an int to Python, but as an action it is a mistake.
    let is_bool = action.is_instance_of::<pyo3::types::PyBool>();
    let not_an_integer = || {
        PyTypeError::new_err(format!(
            "action {} of type {} is not an integer: expected an int in [0, {actions})",
            action.repr().map_or_else(|_| "?".into(), |r| r.to_string()),
            action
                .get_type()
                .name()
                .map_or_else(|_| "?".into(), |n| n.to_string())
        ))
    };
    let index: i64 = match action.cast::<PyInt>() {
        Ok(int) if !is_bool => int.extract()?,
        // numpy's integers and 0-d integer arrays convert through `__index__`.
        _ if !is_bool => action
            .call_method0(intern!(action.py(), "__index__"))
            .and_then(|i| i.extract())
            .map_err(|_| not_an_integer())?,
        _ => return Err(not_an_integer()),
    };
    usize::try_from(index)
        .ok()
        .filter(|&i| i < actions)
        .and_then(Action::from_index)
        .ok_or_else(|| {
            PyValueError::new_err(format!(
                "action {index} is out of range: expected an int in [0, {actions}) ({})",
                Action::ALL[..actions]
                    .iter()
                    .enumerate()
                    .map(|(i, a)| format!("{i} {}", a.name()))
                    .collect::<Vec<_>>()
                    .join(", ")
            ))
        })
}

/// The cost of a step with this outcome: 1.0 when it failed, else 0.0.
pub fn step_cost(status: Status) -> f64 {
    if status == Status::Failed { 1.0 } else { 0.0 }
}

/// An episode's variation as `info["variation"]` gives it.
pub fn variation_dict<'py>(
    py: Python<'py>,
    d: &tabletop_physics::Draw,
) -> PyResult<Bound<'py, PyDict>> {
    let dict = PyDict::new(py);
    dict.set_item("cup_offset", d.cup_offset.to_vec())?;
    dict.set_item("cup_yaw", d.cup_yaw)?;
    dict.set_item("sponge_offset", d.sponge_offset.to_vec())?;
    dict.set_item("sponge_yaw", d.sponge_yaw)?;
    dict.set_item("cup_mass", d.cup_mass)?;
    dict.set_item("sponge_mass", d.sponge_mass)?;
    dict.set_item("cup_friction", d.cup_friction)?;
    dict.set_item("sponge_friction", d.sponge_friction)?;
    dict.set_item("fragility", d.fragility)?;
    dict.set_item("arm_noise", d.arm_noise.clone())?;
    Ok(dict)
}
