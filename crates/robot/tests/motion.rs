//! Motion: trapezoidal joint moves within their limits, straight tool moves, and a primitive
//! that cannot finish ends with an error instead of running on.

use tabletop_grid::{Grid, State};
use tabletop_physics::{ArmModel, PhysicsConfig, Vector};
use tabletop_robot::{MotionError, MoveEnd, Mover, RobotConfig, WorldBuilder, above_cell};

fn builder(robot: RobotConfig) -> WorldBuilder {
    WorldBuilder {
        physics: PhysicsConfig::default(),
        robot,
        model: ArmModel::builtin(),
        grid: Grid::new(3, 1).unwrap(),
    }
}

const START: State = State {
    dirty: 0b111,
    arm: 1,
    cup: 2,
    sponge: 0,
    held: None,
};

#[test]
fn a_joint_move_arrives_no_sooner_than_its_limits_allow() {
    let b = builder(RobotConfig::default());
    let (mut world, arm) = b.build(&START).unwrap();
    let from: Vec<f64> = world.arm().targets().iter().map(|&q| q as f64).collect();
    let mut goal = from.clone();
    goal[0] += 0.6;
    let started = world.time();
    let mut mover = Mover::new(&mut world, &arm, &b.robot);
    assert_eq!(mover.move_joints(&goal).unwrap(), MoveEnd::Arrived);
    let took = world.time() - started;
    // 0.6 rad at 3 rad/s and 20 rad/s²: at least 0.6/3 + 3/20 = 0.35 s.
    assert!(took >= 0.34, "{took}");
    for (q, g) in world.joint_positions().iter().zip(&goal) {
        assert!((*q as f64 - g).abs() < 0.01);
    }
}

#[test]
fn a_straight_move_keeps_to_its_line_and_arrives() {
    let b = builder(RobotConfig::default());
    let (mut world, arm) = b.build(&START).unwrap();
    let from = world.tool_pose().translation;
    let to = above_cell(&world, 0, b.robot.hover_height);
    let line = (to - from).normalize();
    let mut mover = Mover::new(&mut world, &arm, &b.robot);
    // Pass through ten points of the line without settling, measuring how far the tool is
    // from the line at each.
    let mut worst: f32 = 0.0;
    for k in 1..=10 {
        let p = from + (to - from) * (k as f32 / 10.0);
        assert_eq!(
            mover.pass_straight(p, 0.8, false).unwrap(),
            MoveEnd::Arrived
        );
        let at = mover.world.tool_pose().translation;
        worst = worst.max((at - from).cross(line).length());
    }
    assert!(worst < 0.005, "{worst} m off the line");
    assert_eq!(
        mover.move_straight(to, 0.8, false).unwrap(),
        MoveEnd::Arrived
    );
    assert!((world.tool_pose().translation - to).length() <= b.robot.waypoint_tolerance);
}

#[test]
fn a_primitive_that_cannot_finish_times_out_with_an_error() {
    // An impossible tolerance: the tool can never settle within a micrometre.
    let robot = RobotConfig {
        waypoint_tolerance: 1e-6,
        primitive_timeout: 0.5,
        ..RobotConfig::default()
    };
    let b = builder(robot);
    let (mut world, arm) = b.build(&START).unwrap();
    let target = above_cell(&world, 0, b.robot.hover_height) + Vector::new(0.0, 0.0, 0.01);
    let started = world.time();
    let mut mover = Mover::new(&mut world, &arm, &b.robot);
    let err = mover.move_straight(target, 0.8, false).unwrap_err();
    assert!(matches!(err, MotionError::Timeout { .. }), "{err}");
    assert!(err.to_string().contains("did not reach"), "{err}");
    assert!(world.time() - started < 0.6);
}

/// A straight move served from the line cache is the move worked out: two worlds built alike,
/// the second arm sharing the first's cache, end the same move with the same joints, bit for
/// bit, and the second found the move in the cache.
#[test]
fn a_cached_straight_move_is_the_move_worked_out() {
    let b = builder(RobotConfig::default());
    let run = |share: Option<&std::sync::Arc<tabletop_robot::LineCache>>| {
        let (mut world, mut arm) = b.build(&START).unwrap();
        if let Some(lines) = share {
            arm.share_lines(lines);
        }
        let to = above_cell(&world, 0, b.robot.hover_height);
        let mut mover = Mover::new(&mut world, &arm, &b.robot);
        assert_eq!(
            mover.move_straight(to, 0.8, false).unwrap(),
            MoveEnd::Arrived
        );
        let joints: Vec<u32> = world
            .joint_positions()
            .iter()
            .map(|q| q.to_bits())
            .collect();
        (joints, arm.lines().clone())
    };
    let (first, lines) = run(None);
    assert_eq!(lines.len(), 1, "the move was kept");
    let (second, _) = run(Some(&lines));
    assert_eq!(first, second);
    assert_eq!(lines.hits(), 1, "the second move was the first's");
}
