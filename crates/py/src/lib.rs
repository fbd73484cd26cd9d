//! `tabletop._core`: the compiled core under the Python package's Gymnasium classes, as envpool
//! and the Arcade Learning Environment put theirs. Python writes the classes (a `#[pyclass]`
//! cannot subclass `gymnasium.Env`); this module steps environments, builds their return values
//! and masks, and trains runs. Every bad input raises a Python exception that names it; nothing
//! here may panic across the boundary.

mod cameras;
mod core;
mod errors;
mod exclusive;
mod options;
mod physics_vector;
mod scenes;
mod step_info;
mod sweep;
mod train;
mod vector;

use pyo3::prelude::*;

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<core::Core>()?;
    m.add_class::<vector::VectorCore>()?;
    m.add_class::<physics_vector::PhysicsVectorCore>()?;
    m.add_class::<sweep::SweepCore>()?;
    m.add_function(wrap_pyfunction!(scenes::shipped_scenes, m)?)?;
    m.add_function(wrap_pyfunction!(scenes::scene_info, m)?)?;
    m.add_function(wrap_pyfunction!(cameras::camera_configs, m)?)?;
    m.add_function(wrap_pyfunction!(core::time_rollout, m)?)?;
    m.add_function(wrap_pyfunction!(train::train, m)?)?;
    m.add(
        "ACTION_NAMES",
        tabletop_grid::Action::ALL.map(|a| a.name()).to_vec(),
    )?;
    m.add("VERSION", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
