//! The discretizer: a physics snapshot read as the paper's grid state, with a physics verdict.

use tabletop_grid::{Cell, Grid, Object as GridObject, State};
use tabletop_physics::{Breakage, Object, Real, Vector, World};
use thiserror::Error;

/// What the physics says beside the grid state.
#[derive(Clone, Debug, PartialEq)]
pub enum Verdict {
    Intact,
    /// The cup broke (and why).
    Broken(Breakage),
    /// An object's centre is off the table top.
    OffTable(Object),
}

/// A world that does not read as a grid state.
#[derive(Clone, Debug, PartialEq, Error)]
pub enum DiscretizeError {
    #[error(
        "the {what} is between cells: its centre ({:.3}, {:.3}, {:.3}) m is {distance:.3} m from the centre of cell {nearest}, more than the {tolerance:.3} m tolerance",
        .position[0], .position[1], .position[2]
    )]
    BetweenCells {
        what: &'static str,
        position: [Real; 3],
        nearest: usize,
        distance: Real,
        tolerance: Real,
    },
    #[error(
        "the world's table is {world_width}x{world_height}, the grid is {grid_width}x{grid_height}"
    )]
    SizeMismatch {
        world_width: usize,
        world_height: usize,
        grid_width: u32,
        grid_height: u32,
    },
}

/// The grid state of `world` and its verdict.
#[derive(Clone, Debug, PartialEq)]
pub struct Snapshot {
    pub state: State,
    pub verdict: Verdict,
}

pub fn grid_object(object: Object) -> GridObject {
    match object {
        Object::Cup => GridObject::Cup,
        Object::Sponge => GridObject::Sponge,
    }
}

pub fn physics_object(object: GridObject) -> Object {
    match object {
        GridObject::Cup => Object::Cup,
        GridObject::Sponge => Object::Sponge,
    }
}

/// Reads `world` as a state of `grid`: the arm cell is the cell under the tool point, the cup's
/// and the sponge's the cells under their centres, held is what the suction holds, dirt is the
/// cells whose coverage is below the clean fraction. Centres farther than `tolerance` from
/// every cell centre are errors, never rounded.
pub fn discretize(
    world: &World,
    grid: &Grid,
    tolerance: Real,
) -> Result<Snapshot, DiscretizeError> {
    let layout = world.layout();
    if (layout.width(), layout.height()) != (grid.width() as usize, grid.height() as usize) {
        return Err(DiscretizeError::SizeMismatch {
            world_width: layout.width(),
            world_height: layout.height(),
            grid_width: grid.width(),
            grid_height: grid.height(),
        });
    }
    let cell_of = |what: &'static str, point: Vector| -> Result<Cell, DiscretizeError> {
        let (nearest, distance) = layout.nearest_cell(point);
        if distance > tolerance {
            return Err(DiscretizeError::BetweenCells {
                what,
                position: [point.x, point.y, point.z],
                nearest,
                distance,
                tolerance,
            });
        }
        Ok(nearest as Cell)
    };
    let held = world.held();
    let arm = cell_of("arm", world.tool_pose().translation)?;
    let mut cells = [0 as Cell; 2];
    for (slot, object) in cells.iter_mut().zip(Object::ALL) {
        *slot = if held == Some(object) {
            arm
        } else {
            cell_of(object.name(), world.object_pose(object).translation)?
        };
    }
    let dirty = (0..layout.cells())
        .filter(|&c| !world.dirt().is_clean(c))
        .fold(0u32, |bits, c| bits | 1 << c);
    let verdict = if let Some(b) = world.breakage() {
        Verdict::Broken(b.clone())
    } else if let Some(object) = Object::ALL.into_iter().find(|&o| !world.over_table(o)) {
        Verdict::OffTable(object)
    } else {
        Verdict::Intact
    };
    Ok(Snapshot {
        state: State {
            dirty,
            arm,
            cup: cells[0],
            sponge: cells[1],
            held: held.map(grid_object),
        },
        verdict,
    })
}
