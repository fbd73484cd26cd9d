//! Scenes by a shipped size or a file's path, as the Python classes take them.

use std::path::Path;

use pyo3::prelude::*;
use tabletop_runs::scene_file::{self, LARGER_SCENES, LoadedScene, PAPER_SCENES};

use crate::errors::to_py;
use crate::options::{self, Table};

/// A scene by a shipped size (`3x1`) or a scene file's path.
pub fn load_scene(scene: &str) -> anyhow::Result<LoadedScene> {
    let shipped = PAPER_SCENES
        .iter()
        .chain(&LARGER_SCENES)
        .any(|(n, _)| *n == scene);
    if shipped {
        scene_file::paper_scene(scene)
    } else if Path::new(scene).exists() || scene.ends_with(".toml") {
        scene_file::load(Path::new(scene))
    } else {
        let sizes: Vec<_> = PAPER_SCENES
            .iter()
            .chain(&LARGER_SCENES)
            .map(|(n, _)| *n)
            .collect();
        anyhow::bail!(
            "unknown scene `{scene}`: give a shipped table size ({}) or a scene file (.toml)",
            sizes.join(", ")
        )
    }
}

/// The shipped table sizes: the paper's, then the larger ones.
#[pyfunction]
pub fn shipped_scenes() -> (Vec<&'static str>, Vec<&'static str>) {
    (
        PAPER_SCENES.iter().map(|(n, _)| *n).collect(),
        LARGER_SCENES.iter().map(|(n, _)| *n).collect(),
    )
}

/// `((width, height, states, actions, features), source)` of a scene, without building a
/// backend.
#[pyfunction]
pub fn scene_info(scene: &str) -> PyResult<(Table, String)> {
    let loaded = load_scene(scene).map_err(to_py)?;
    Ok((options::table(&loaded.scene.grid), loaded.source))
}
