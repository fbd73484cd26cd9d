//! Scene files (`scenes/*.toml`): reading, checking, and the paper's built-in scenes.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, anyhow};
use serde::{Deserialize, Serialize};
use tabletop_camera::Renderer;
use tabletop_grid::{Placement, PlacementKind, Scene, StartSpec, TableSpec};
use tabletop_physics::PhysicsConfig;
use tabletop_robot::{RobotConfig, WorldBuilder};

/// The whole file. Unknown fields are errors.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneFile {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub description: Option<String>,
    pub table: TableSpec,
    #[serde(default)]
    pub start: StartSpec,
    /// The physics backend's world; every field has a default.
    #[serde(default)]
    pub physics: PhysicsConfig,
    /// How the physics backend's primitives move; every field has a default.
    #[serde(default)]
    pub robot: RobotConfig,
}

/// A checked scene and where it came from.
#[derive(Clone, Debug)]
pub struct LoadedScene {
    pub source: String,
    /// The folder paths in the scene (such as `physics.arm.urdf`) are relative to.
    pub dir: PathBuf,
    pub file: SceneFile,
    pub scene: Scene,
}

impl LoadedScene {
    /// The file with every default filled in, as a run's config records it.
    pub fn resolved(&self) -> SceneFile {
        let mut file = self.file.clone();
        if let Placement::Fixed { arm, cup, sponge } = self.scene.placement {
            file.start = StartSpec {
                placement: PlacementKind::Fixed,
                arm: Some(arm as u32),
                cup: Some(cup as u32),
                sponge: Some(sponge as u32),
            };
        }
        file
    }

    /// The physics backend's world builder for this scene: its arm loaded and checked, every
    /// cell within reach.
    pub fn physics(&self) -> Result<WorldBuilder> {
        WorldBuilder::new(
            &self.dir,
            &self.file.physics,
            &self.file.robot,
            self.scene.grid,
        )
        .map_err(|e| anyhow!("scene {}: {e}", self.source))
    }

    /// The renderer of the scene's cameras (its `[[physics.camera]]`, or the default pair), set
    /// up on a world of its start state: it renders every world `builder` builds.
    pub fn renderer(&self, builder: &WorldBuilder) -> Result<Renderer> {
        let failed = |e: &dyn std::fmt::Display| anyhow!("scene {}: {e}", self.source);
        let (world, _) = builder
            .build(&self.scene.initial_state(0))
            .map_err(|e| failed(&e))?;
        Renderer::new(&world, &builder.model).map_err(|e| failed(&e))
    }

    /// `3x1`.
    pub fn size(&self) -> String {
        format!("{}x{}", self.scene.grid.width(), self.scene.grid.height())
    }
}

pub fn load(path: &Path) -> Result<LoadedScene> {
    let source = path.display().to_string();
    let text =
        std::fs::read_to_string(path).with_context(|| format!("scene {source}: cannot read it"))?;
    let mut loaded = parse(&source, &text)?;
    loaded.dir = path
        .parent()
        .map_or_else(|| PathBuf::from("."), Path::to_path_buf);
    Ok(loaded)
}

pub fn parse(source: &str, text: &str) -> Result<LoadedScene> {
    let file: SceneFile = toml::from_str(text).map_err(|e| {
        // The line and its text name the field, since toml's messages do not always.
        let line = e
            .span()
            .map(|span| {
                let number = text[..span.start].matches('\n').count() + 1;
                let content = text.lines().nth(number - 1).unwrap_or("").trim();
                format!(", line {number} (`{content}`)")
            })
            .unwrap_or_default();
        anyhow!("scene {source}{line}: {}", e.message().trim())
    })?;
    from_file(source, file)
}

pub fn from_file(source: &str, file: SceneFile) -> Result<LoadedScene> {
    let scene =
        Scene::from_spec(&file.table, &file.start).map_err(|e| anyhow!("scene {source}: {e}"))?;
    Ok(LoadedScene {
        source: source.to_string(),
        dir: PathBuf::from("."),
        file,
        scene,
    })
}

/// The paper's seven table sizes, built into the binary from `scenes/`.
pub const PAPER_SCENES: [(&str, &str); 7] = [
    ("3x1", include_str!("../../../scenes/3x1.toml")),
    ("4x1", include_str!("../../../scenes/4x1.toml")),
    ("5x1", include_str!("../../../scenes/5x1.toml")),
    ("6x1", include_str!("../../../scenes/6x1.toml")),
    ("7x1", include_str!("../../../scenes/7x1.toml")),
    ("2x2", include_str!("../../../scenes/2x2.toml")),
    ("3x2", include_str!("../../../scenes/3x2.toml")),
];

/// Shipped sizes beyond the paper's, for runs that go further.
pub const LARGER_SCENES: [(&str, &str); 2] = [
    ("3x3", include_str!("../../../scenes/3x3.toml")),
    ("4x4", include_str!("../../../scenes/4x4.toml")),
];

/// A shipped scene by its size: one of the paper's, or a larger one.
pub fn paper_scene(size: &str) -> Result<LoadedScene> {
    let (name, text) = PAPER_SCENES
        .iter()
        .chain(&LARGER_SCENES)
        .find(|(name, _)| *name == size)
        .ok_or_else(|| {
            let names: Vec<_> = PAPER_SCENES.iter().map(|(n, _)| *n).collect();
            let larger: Vec<_> = LARGER_SCENES.iter().map(|(n, _)| *n).collect();
            anyhow!(
                "unknown table size `{size}`: the paper's are {}, and {} go beyond them",
                names.join(", "),
                larger.join(" and ")
            )
        })?;
    parse(&format!("scenes/{name}.toml (built in)"), text)
}
