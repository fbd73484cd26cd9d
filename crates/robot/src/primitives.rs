//! Motion primitives: each grid action as a sequence of tool waypoints over the cells.
//!
//! The failures of the grid rules are not scripted here. Each primitive moves as if the action
//! were safe; a held cup driven into the table, a wipe through a standing cup, a sponge pressed
//! onto the cup or a cup set on the sponge break the cup physically, and the breakage check
//! sees it.

use tabletop_grid::{Action, Grid};
use tabletop_physics::{Object, Real, Vector, World};

use crate::arm::ArmKinematics;
use crate::config::RobotConfig;
use crate::motion::{MotionError, MoveEnd, Mover};
use crate::reach::above_cell;

/// How a primitive went.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PrimitiveReport {
    /// Simulated seconds it took.
    pub seconds: f64,
    /// Whether the cup broke during it (the arm then stopped).
    pub broke: bool,
}

/// How far off its cell's centre an object may stand before a pick aims at it rather than at
/// the centre, m: beyond what settling moves an object set down at a centre.
const AIM_TOLERANCE: Real = 0.002;

/// How far a sponge may be turned from square to its cell before a pick turns the tool to it,
/// rad: beyond what settling turns a sponge set down square.
const TURN_TOLERANCE: f64 = 0.02;

/// The sponge's heading from square to the table's cells, wrapped to a half turn either way
/// (a box is the same turned by π); 0 within [`TURN_TOLERANCE`].
fn sponge_turn(world: &World) -> f64 {
    let yaw = |r: tabletop_physics::Rotation| r.to_euler(tabletop_physics::EulerRot::ZYX).0 as f64;
    let relative =
        yaw(world.object_pose(Object::Sponge).rotation) - yaw(world.layout().frame().rotation);
    let half = std::f64::consts::FRAC_PI_2;
    let wrapped = (relative + half).rem_euclid(std::f64::consts::PI) - half;
    if wrapped.abs() > TURN_TOLERANCE {
        wrapped
    } else {
        0.0
    }
}

/// The object standing (not held) in `cell`, by where its centre is.
fn standing_in(world: &World, cell: usize) -> Option<Object> {
    let held = world.held();
    Object::ALL.into_iter().find(|&o| {
        held != Some(o) && world.layout().cell_under(world.object_pose(o).translation) == Some(cell)
    })
}

/// Height of `object`'s top above its centre, and its full height.
fn height_of(world: &World, object: Object) -> Real {
    let config = world.config();
    match object {
        Object::Cup => config.cup.height,
        Object::Sponge => config.sponge.size[2],
    }
}

/// Carries out `action` with the arm over `cell` (the arm's cell of the current grid state).
pub fn execute(
    world: &mut World,
    arm: &ArmKinematics,
    config: &RobotConfig,
    grid: &Grid,
    cell: usize,
    action: Action,
) -> Result<PrimitiveReport, MotionError> {
    let started = world.time();
    let mut mover = Mover::new(world, arm, config);
    let end = run(&mut mover, config, grid, cell, action)?;
    let world = mover.world;
    Ok(PrimitiveReport {
        seconds: world.time() - started,
        broke: end == MoveEnd::Broken || world.breakage().is_some(),
    })
}

fn run(
    mover: &mut Mover,
    config: &RobotConfig,
    grid: &Grid,
    cell: usize,
    action: Action,
) -> Result<MoveEnd, MotionError> {
    let hover = config.hover_height;
    match action {
        Action::GoLeft | Action::GoRight | Action::GoUp | Action::GoDown => {
            match grid.neighbour(cell as u8, action) {
                Some(next) => {
                    let target = above_cell(mover.world, next as usize, hover);
                    mover.move_straight(target, config.travel_speed, false)
                }
                // At the table's edge: no motion.
                None => Ok(MoveEnd::Arrived),
            }
        }
        Action::PickUp => {
            // Down onto whatever stands in the cell, as a free gripper would; a held object
            // goes first. Guarded: stops where it meets resistance.
            let standing = standing_in(mover.world, cell);
            let top = standing.map_or(0.0, |o| height_of(mover.world, o));
            let mut grasp = above_cell(mover.world, cell, top + config.grasp_gap);
            if let Some(object) = standing {
                // Onto where the object stands, when it stands off its cell's centre (a varied
                // placement, a push): held centred under the tool, it wipes the whole cell and
                // is set down at the centre. Within the tolerance the aim stays the centre.
                let at = mover.world.object_pose(object).translation;
                let off = Vector::new(at.x - grasp.x, at.y - grasp.y, 0.0);
                if off.length() > AIM_TOLERANCE {
                    grasp += off;
                }
            }
            // A sponge turned on the table is picked with the tool turned to it (modulo a half
            // turn) and turned back once lifted: held square to the cell, its wipe covers it.
            let turn = match standing {
                Some(Object::Sponge) => sponge_turn(mover.world),
                _ => 0.0,
            };
            if turn != 0.0 && mover.turn_to(config.tool_yaw + turn)? == MoveEnd::Broken {
                return Ok(MoveEnd::Broken);
            }
            let end = mover.approach(grasp, true)?;
            if end == MoveEnd::Broken {
                return Ok(end);
            }
            mover.world.suction_on();
            let end = mover.move_straight(
                above_cell(mover.world, cell, hover),
                config.travel_speed,
                false,
            )?;
            if turn == 0.0 || end != MoveEnd::Arrived {
                return Ok(end);
            }
            mover.turn_to(config.tool_yaw)
        }
        Action::PutDown => {
            let Some(held) = mover.world.held() else {
                // Nothing held: nothing to do.
                return Ok(MoveEnd::Arrived);
            };
            // Down until the held object rests just above the table, then let go.
            let release = above_cell(
                mover.world,
                cell,
                height_of(mover.world, held) + config.release_gap,
            );
            let end = mover.approach(release, true)?;
            if end == MoveEnd::Broken {
                return Ok(end);
            }
            mover.world.suction_off();
            mover.move_straight(
                above_cell(mover.world, cell, hover),
                config.travel_speed,
                false,
            )
        }
        Action::Clean => {
            // Down to wiping height, the height of a held sponge pressed onto the table, with
            // whatever is held (a bare tool a little higher); then a loop covering the cell.
            let sponge = mover.world.config().sponge.clone();
            let wipe_height = match mover.world.held() {
                None => sponge.size[2] - config.wipe_press + config.bare_wipe_clearance,
                // Where the held sponge actually hangs below the tool point: the suction holds it
                // at whatever gap the pick left, which the solver's stepping shifts by a few mm.
                // Read to a tenth of a millimetre, so that the wipes of one hold are the same
                // moves (and found in the line cache).
                Some(Object::Sponge) => {
                    let tool = mover.world.tool_pose().translation.z;
                    let underside = mover.world.object_pose(Object::Sponge).translation.z
                        - sponge.size[2] / 2.0;
                    ((tool - underside) * 1e4).round() / 1e4 - config.wipe_press
                }
                // A held cup is driven down as deep as a sponge would be: the rule breaks it.
                Some(Object::Cup) => sponge.size[2] - config.wipe_press,
            };
            let center = above_cell(mover.world, cell, wipe_height);
            let end = mover.approach(center, false)?;
            if end == MoveEnd::Broken {
                return Ok(end);
            }
            let corners = wipe_loop(mover.world, &sponge.size).map(|offset| center + offset);
            if mover.pass_through(&corners, config.wipe_speed)? == MoveEnd::Broken {
                return Ok(MoveEnd::Broken);
            }
            mover.move_straight(
                above_cell(mover.world, cell, hover),
                config.travel_speed,
                false,
            )
        }
    }
}

/// The sponge-centre offsets of a loop that covers every dirt patch of a cell and none of its
/// neighbours: the footprint's edge reaches just past the outermost patch centres.
fn wipe_loop(world: &World, sponge: &[Real; 3]) -> [Vector; 5] {
    let layout = world.layout();
    let c = layout.cell_size();
    let patch = c / world.dirt().patches_per_side() as Real;
    let outermost = c / 2.0 - patch / 2.0;
    let margin = 0.002;
    let dx = (outermost - sponge[0] / 2.0 + margin).max(0.0);
    let dy = (outermost - sponge[1] / 2.0 + margin).max(0.0);
    let r = layout.frame().rotation;
    let at = |x: Real, y: Real| r * Vector::new(x, y, 0.0);
    [
        at(-dx, -dy),
        at(dx, -dy),
        at(dx, dy),
        at(-dx, dy),
        at(0.0, 0.0),
    ]
}
