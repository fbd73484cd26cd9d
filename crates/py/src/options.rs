//! The options both environment classes take, checked the same way.

use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use tabletop_grid::{Grid, Object, State, StateCode};

/// What an environment observes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Observation {
    /// The paper's state code.
    Discrete,
    /// The decoded state as flags.
    Features,
    /// Camera images, with the state code and the flags beside them (physics only).
    Cameras,
}

/// `observation=`: `discrete`, `features`, or `cameras` where the backend has cameras.
pub fn observation(observation: &str, physics: bool) -> PyResult<Observation> {
    match observation {
        "discrete" => Ok(Observation::Discrete),
        "features" => Ok(Observation::Features),
        "cameras" if physics => Ok(Observation::Cameras),
        "cameras" => Err(PyValueError::new_err(
            "observation `cameras` needs the physics backend (PhysicsEnv, PhysicsVectorEnv): the grid has no world to see",
        )),
        other => Err(PyValueError::new_err(if physics {
            format!(
                "observation `{other}` is unknown: expected discrete (the state code), features (the decoded state as flags) or cameras (camera images beside both)"
            )
        } else {
            format!(
                "observation `{other}` is unknown: expected discrete (the state code) or features (the decoded state as flags)"
            )
        })),
    }
}

/// A count that must be at least 1, such as `max_steps`.
pub fn at_least_one(name: &str, value: i64) -> PyResult<u32> {
    u32::try_from(value)
        .ok()
        .filter(|&v| v >= 1)
        .ok_or_else(|| {
            PyValueError::new_err(format!(
                "{name} {value} is out of range: expected an int ≥ 1"
            ))
        })
}

/// `max_episode_steps`: at least 1; none when not given, so that `gymnasium.make`'s
/// `TimeLimit` is then the only limit.
pub fn max_steps(value: Option<i64>) -> PyResult<u32> {
    value.map_or(Ok(u32::MAX), |n| at_least_one("max_steps", n))
}

/// `(width, height, states, actions, features)` of a table: what the spaces are built from.
pub type Table = (u32, u32, u64, usize, usize);

pub fn table(grid: &Grid) -> Table {
    (
        grid.width(),
        grid.height(),
        grid.state_count(),
        grid.action_count(),
        grid.feature_count(),
    )
}

/// The keys of a decoded start state, as `decoded_state()` gives them (`code` optional).
const STATE_KEYS: [&str; 6] = ["arm", "cup", "sponge", "held", "dirty", "code"];

/// `reset(options={"state": …})`: the paper's state code, or a decoded state (`arm`, `cup`,
/// `sponge` cells, `held` None/"cup"/"sponge", `dirty` cells; `code`, if given, must agree).
pub fn start_state(grid: &Grid, start: &Bound<'_, PyAny>) -> PyResult<State> {
    let bad = |why: String| PyValueError::new_err(format!("reset options[\"state\"]: {why}"));
    if let Ok(code) = start.extract::<u64>() {
        return grid.decode(StateCode(code)).map_err(|e| bad(e.to_string()));
    }
    let Ok(fields) = start.cast::<PyDict>() else {
        return Err(bad(format!(
            "{} is neither a state code (an int) nor a decoded state (a dict of {})",
            start.repr()?,
            STATE_KEYS[..5].join(", ")
        )));
    };
    for key in fields.keys() {
        let key: String = key.extract()?;
        if !STATE_KEYS.contains(&key.as_str()) {
            return Err(bad(format!(
                "key `{key}` is unknown: expected {}",
                STATE_KEYS.join(", ")
            )));
        }
    }
    let field = |name: &str| -> PyResult<Bound<'_, PyAny>> {
        fields.get_item(name)?.ok_or_else(|| {
            bad(format!(
                "`{name}` is missing: a decoded state gives {}",
                STATE_KEYS[..5].join(", ")
            ))
        })
    };
    let cell = |name: &str| -> PyResult<u8> {
        let value = field(name)?;
        value.extract::<u8>().map_err(|_| {
            bad(format!(
                "`{name}` = {} is not a cell number",
                value.repr().map(|r| r.to_string()).unwrap_or_default()
            ))
        })
    };
    let held = match field("held")?.extract::<Option<String>>() {
        Ok(None) => None,
        Ok(Some(h)) if h == "cup" => Some(Object::Cup),
        Ok(Some(h)) if h == "sponge" => Some(Object::Sponge),
        _ => return Err(bad("`held` must be None, \"cup\" or \"sponge\"".into())),
    };
    let dirty_cells: Vec<u32> = field("dirty")?
        .extract()
        .map_err(|_| bad("`dirty` must be a list of cell numbers".into()))?;
    let mut dirty = 0u32;
    for c in dirty_cells {
        if c >= grid.cells() {
            return Err(bad(format!(
                "dirty cell {c} is off the {}x{} table (cells 0 to {})",
                grid.width(),
                grid.height(),
                grid.cells() - 1
            )));
        }
        dirty |= 1 << c;
    }
    let state = State {
        dirty,
        arm: cell("arm")?,
        cup: cell("cup")?,
        sponge: cell("sponge")?,
        held,
    };
    if let Some(code) = fields.get_item("code")? {
        let code: u64 = code
            .extract()
            .map_err(|_| bad("`code` must be an int".into()))?;
        grid.check(&state).map_err(|e| bad(e.to_string()))?;
        if grid.encode(&state).0 != code {
            return Err(bad(format!(
                "`code` {code} is not the code of the other fields ({})",
                grid.encode(&state).0
            )));
        }
    }
    Ok(state)
}

/// [`start_state`], checked as a start ([`tabletop_grid::check_start`]).
pub fn checked_start(grid: &Grid, start: &Bound<'_, PyAny>) -> PyResult<State> {
    let state = start_state(grid, start)?;
    tabletop_grid::check_start(grid, &state)
        .map_err(|e| PyValueError::new_err(format!("reset options[\"state\"]: {e}")))?;
    Ok(state)
}

/// `reset(options={"state": …})` of a vector env: one start per environment (a list whose
/// entries are codes, decoded states or None for the scene's start), or one for all. Each is
/// checked as a start before any environment is reset.
pub fn start_states(
    grid: &Grid,
    starts: Option<&Bound<'_, PyAny>>,
    n: usize,
) -> PyResult<Vec<Option<State>>> {
    let one = |s: &Bound<'_, PyAny>| -> PyResult<Option<State>> {
        if s.is_none() {
            return Ok(None);
        }
        checked_start(grid, s).map(Some)
    };
    let Some(starts) = starts else {
        return Ok(vec![None; n]);
    };
    if starts.extract::<u64>().is_ok() || starts.cast::<PyDict>().is_ok() {
        return Ok(vec![one(starts)?; n]);
    }
    let list: Vec<Bound<'_, PyAny>> = starts.try_iter()?.collect::<PyResult<_>>()?;
    if list.len() != n {
        return Err(PyValueError::new_err(format!(
            "reset options[\"state\"]: {} start states for {n} environments: expected one per environment (None for the scene's start), or one for all",
            list.len()
        )));
    }
    list.iter().map(one).collect()
}
