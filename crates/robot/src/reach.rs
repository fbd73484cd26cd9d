//! What a world needs of the arm before it is built: every cell in reach at hover height and
//! down to the table, from the ready pose; and why a build fails.

use tabletop_physics::{PhysicsError, Real, Vector, World};
use thiserror::Error;

use crate::arm::ArmKinematics;
use crate::config::RobotConfig;
use crate::kinematics::{IkError, KinematicsError};

#[derive(Debug, Error)]
pub enum BuildError {
    #[error(transparent)]
    Physics(#[from] PhysicsError),
    #[error(transparent)]
    Kinematics(#[from] KinematicsError),
    #[error("{0}")]
    State(String),
    #[error(
        "cell {cell} of the {width}x{height} grid is out of the arm's reach at {what} height (the tool at ({:.3}, {:.3}, {:.3}) m): {error}; move physics.table.grid_center or shrink physics.table.cell_size",
        .target[0], .target[1], .target[2]
    )]
    Unreachable {
        cell: usize,
        width: usize,
        height: usize,
        what: &'static str,
        target: [Real; 3],
        error: IkError,
    },
}

/// The tool point above `cell` at `height` over the table top.
pub fn above_cell(world: &World, cell: usize, height: Real) -> Vector {
    world.layout().cell_center(cell) + Vector::new(0.0, 0.0, height)
}

/// Checks that the arm reaches every cell at hover height and down to the table, from the ready
/// pose, as motion would (neighbouring cells seeded from each other).
pub fn check_reach(
    world: &World,
    arm: &ArmKinematics,
    robot: &RobotConfig,
) -> Result<(), BuildError> {
    let ready: Vec<f64> = world.arm().targets().iter().map(|&q| q as f64).collect();
    check_reach_from(world, arm, robot, ready)
}

/// [`check_reach`] from the joints `seed`.
pub fn check_reach_from(
    world: &World,
    arm: &ArmKinematics,
    robot: &RobotConfig,
    mut seed: Vec<f64>,
) -> Result<(), BuildError> {
    let layout = world.layout();
    for cell in 0..layout.cells() {
        for (what, height) in [("hover", robot.hover_height), ("table", 0.0)] {
            let target = above_cell(world, cell, height);
            seed = arm.solve(target, robot.tool_yaw, &seed).map_err(|error| {
                BuildError::Unreachable {
                    cell,
                    width: layout.width(),
                    height: layout.height(),
                    what,
                    target: [target.x, target.y, target.z],
                    error,
                }
            })?;
        }
    }
    Ok(())
}
