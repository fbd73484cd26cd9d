//! A ready pose and posture for an arm whose scene gives none: inverse kinematics to the grid's
//! centre at hover height, tool down, from a fixed list of seeds; of the solutions from which
//! every cell is reachable within a posture of ±90° around them, the one whose arm stays
//! highest above the table (its lowest elbow and shoulder joint, over every cell at table
//! height), so that the arm reaches down without sweeping through what stands on neighbouring
//! cells. The seeds and their order are fixed, so a redundant (7-joint) arm resolves the same
//! way every time.

use std::f64::consts::{FRAC_PI_2, PI};

use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64Mcg;
use tabletop_grid::Grid;
use tabletop_physics::{ArmModel, PhysicsConfig, Vector, World};

use crate::arm::ArmKinematics;
use crate::config::RobotConfig;
use crate::reach::{BuildError, check_reach_from};

/// Seeds tried after the zero pose.
const SEEDS: usize = 256;

/// `(ready pose, posture)` for `model`, in the physics' joint order.
pub fn work_out(
    model: &ArmModel,
    physics: &PhysicsConfig,
    robot: &RobotConfig,
    grid: Grid,
) -> Result<(Vec<f64>, Vec<[f64; 2]>), BuildError> {
    let (w, h) = (grid.width() as usize, grid.height() as usize);
    let mut open = physics.clone();
    open.arm.ready_pose = Vec::new();
    open.arm.posture = Vec::new();
    let world = World::new(&open, w, h, model, 0, 1)?;
    let limits: Vec<[f64; 2]> = world
        .arm()
        .joints
        .iter()
        .map(|j| [(j.limits[0] as f64).max(-PI), (j.limits[1] as f64).min(PI)])
        .collect();
    let free = ArmKinematics::new(model, &open, &world)?;
    let [cx, cy] = physics.table.grid_center;
    let centre = Vector::new(cx, cy, world.layout().top_height() + robot.hover_height);
    let mut draws = Pcg64Mcg::seed_from_u64(0);
    let seeds = std::iter::once(vec![0.0; limits.len()]).chain((0..SEEDS).map(|_| {
        limits
            .iter()
            .map(|&[lo, hi]| lo + (hi - lo) * draws.random::<f64>())
            .collect::<Vec<f64>>()
    }));
    let mut best: Option<(f64, Vec<f64>, Vec<[f64; 2]>)> = None;
    for seed in seeds {
        let Ok(ready) = free.solve(centre, robot.tool_yaw, &seed) else {
            continue;
        };
        let posture: Vec<[f64; 2]> = limits
            .iter()
            .zip(&ready)
            .map(|(&[lo, hi], &q)| [lo.max(q - FRAC_PI_2), hi.min(q + FRAC_PI_2)])
            .collect();
        let mut candidate = open.clone();
        candidate.arm.ready_pose = ready.clone();
        candidate.arm.posture = posture.clone();
        let arm = ArmKinematics::new(model, &candidate, &world)?;
        let Some(clearance) = reach_clearance(&world, &arm, robot, &ready) else {
            continue;
        };
        if best.as_ref().is_none_or(|(c, _, _)| clearance > *c + 1e-6) {
            best = Some((clearance, ready, posture));
        }
    }
    if let Some((_, ready, posture)) = best {
        return Ok((ready, posture));
    }
    Err(BuildError::State(format!(
        "physics.arm of {}: no pose with the tool pointing down over the grid's centre ({cx}, {cy}) reaches every cell (tried {} seeds): move physics.table.grid_center, or give physics.arm.ready_pose and posture",
        model.source_name,
        SEEDS + 1
    )))
}

/// The wrist joints left out of the clearance: they sit near the tool point by design.
const WRIST: usize = 3;

/// With the arm reaching every cell from `ready` (hover and table height, cells in order as
/// [`check_reach_from`] walks them), the lowest height of its non-wrist joints above the base;
/// `None` when some cell is out of reach.
fn reach_clearance(
    world: &World,
    arm: &ArmKinematics,
    robot: &RobotConfig,
    ready: &[f64],
) -> Option<f64> {
    check_reach_from(world, arm, robot, ready.to_vec()).ok()?;
    let mut seed = ready.to_vec();
    let mut low = f64::INFINITY;
    for cell in 0..world.layout().cells() {
        for height in [robot.hover_height, 0.0] {
            seed = arm
                .solve(
                    crate::reach::above_cell(world, cell, height),
                    robot.tool_yaw,
                    &seed,
                )
                .ok()?;
            low = low.min(arm.lowest_joint(&seed, WRIST));
        }
    }
    Some(low)
}
