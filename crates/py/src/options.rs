//! The options both environment classes take, checked the same way.

use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use tabletop_grid::Grid;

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
