//! The grid part of a scene file: the table, its dirt, and where things start.

use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64Mcg;
use serde::{Deserialize, Serialize};

use crate::error::GridError;
use crate::grid::Grid;
use crate::state::{Cell, State};

/// The `[table]` table of a scene file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TableSpec {
    /// Cells along x (Go Left/Right).
    pub width: u32,
    /// Cells along y (Go Up/Down).
    pub height: u32,
    /// The cells dirty at the start; every cell when absent.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dirty: Option<Vec<u32>>,
}

/// The `[start]` table of a scene file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct StartSpec {
    /// `fixed` (default) or `random`.
    #[serde(default)]
    pub placement: PlacementKind,
    /// Fixed placements only; default cell 0.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub arm: Option<u32>,
    /// Fixed placements only; default cell 0.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sponge: Option<u32>,
    /// Fixed placements only; default cell `floor(n / 2)`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cup: Option<u32>,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum PlacementKind {
    #[default]
    Fixed,
    Random,
}

/// Where the arm, the cup and the sponge start; nothing is held at the start.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Placement {
    Fixed {
        arm: Cell,
        cup: Cell,
        sponge: Cell,
    },
    /// The arm on any cell, the cup and the sponge on distinct cells, drawn from the episode's seed.
    Random,
}

/// A validated scene: the table and its initial state(s).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Scene {
    pub grid: Grid,
    /// Dirty flags at the start.
    pub dirty: u32,
    pub placement: Placement,
}

impl Scene {
    /// Checks a scene's `[table]` and `[start]`; errors name the field.
    pub fn from_spec(table: &TableSpec, start: &StartSpec) -> Result<Scene, GridError> {
        let grid = Grid::new(table.width, table.height).map_err(|e| match e {
            GridError::Side { field, value, max } => GridError::Side {
                field: if field == "width" {
                    "table.width"
                } else {
                    "table.height"
                },
                value,
                max,
            },
            other => other,
        })?;
        let cell = |field: &'static str, value: u32| -> Result<Cell, GridError> {
            if value < grid.cells() {
                Ok(value as Cell)
            } else {
                Err(GridError::Cell {
                    field,
                    value,
                    width: grid.width(),
                    height: grid.height(),
                    last: grid.cells() - 1,
                })
            }
        };
        let dirty = match &table.dirty {
            None => grid.all_dirty(),
            Some(cells) => {
                let mut mask = 0u32;
                for &c in cells {
                    mask |= 1 << cell("table.dirty", c)?;
                }
                mask
            }
        };
        if dirty == 0 {
            return Err(GridError::Scene {
                field: "table.dirty",
                message: "no cell is dirty, so the episode would start in the final state: list at least one cell, or leave the field out for all".into(),
            });
        }
        let placement = match start.placement {
            PlacementKind::Fixed => {
                let arm = cell("start.arm", start.arm.unwrap_or(0))?;
                let sponge = cell("start.sponge", start.sponge.unwrap_or(0))?;
                let cup = cell("start.cup", start.cup.unwrap_or(grid.cells() / 2))?;
                if cup == sponge {
                    return Err(GridError::Scene {
                        field: "start.cup",
                        message: format!(
                            "the cup and the sponge would both stand in cell {cup}: they need distinct cells"
                        ),
                    });
                }
                Placement::Fixed { arm, cup, sponge }
            }
            PlacementKind::Random => {
                for (field, value) in [
                    ("start.arm", start.arm),
                    ("start.sponge", start.sponge),
                    ("start.cup", start.cup),
                ] {
                    if value.is_some() {
                        return Err(GridError::Scene {
                            field,
                            message: "a cell is given only with placement = \"fixed\"; placement = \"random\" draws it".into(),
                        });
                    }
                }
                Placement::Random
            }
        };
        Ok(Scene {
            grid,
            dirty,
            placement,
        })
    }

    /// The paper's layout on a fully dirty table: arm and sponge on cell 0, cup on cell `floor(n/2)`.
    pub fn paper(width: u32, height: u32) -> Result<Scene, GridError> {
        Scene::from_spec(
            &TableSpec {
                width,
                height,
                dirty: None,
            },
            &StartSpec::default(),
        )
    }

    /// The initial state of an episode; `seed` matters only for random placements.
    pub fn initial_state(&self, seed: u64) -> State {
        let (arm, cup, sponge) = match self.placement {
            Placement::Fixed { arm, cup, sponge } => (arm, cup, sponge),
            Placement::Random => {
                let mut rng = Pcg64Mcg::seed_from_u64(seed);
                let n = self.grid.cells() as Cell;
                let arm = rng.random_range(0..n);
                let cup = rng.random_range(0..n);
                // Draw the sponge among the other n − 1 cells.
                let sponge = (cup + rng.random_range(1..n)) % n;
                (arm, cup, sponge)
            }
        };
        State {
            dirty: self.dirty,
            arm,
            cup,
            sponge,
            held: None,
        }
    }
}
