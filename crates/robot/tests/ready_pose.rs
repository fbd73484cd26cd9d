//! The ready pose and posture the project works out for an arm whose scene gives none.

use std::path::Path;

use tabletop_grid::Grid;
use tabletop_physics::{PhysicsConfig, ToolConfig};
use tabletop_robot::{RobotConfig, WorldBuilder};

fn panda(grid: Grid) -> WorldBuilder {
    let mut physics = PhysicsConfig::default();
    physics.arm.urdf = Some("urdf/franka_panda/panda.urdf".into());
    physics.arm.ready_pose.clear();
    physics.arm.posture.clear();
    physics.arm.tool = Some(ToolConfig {
        flange: "panda_hand".into(),
        offset: Some([0.0, 0.0, 0.16]),
        ..ToolConfig::default()
    });
    WorldBuilder::new(Path::new("../.."), &physics, &RobotConfig::default(), grid).unwrap()
}

#[test]
fn a_seven_joint_arm_resolves_its_redundancy_the_same_way_every_time() {
    let grid = Grid::new(3, 1).unwrap();
    let first = panda(grid);
    let arm = &first.physics.arm;
    assert_eq!(arm.ready_pose.len(), 7);
    assert_eq!(arm.posture.len(), 7);
    for (q, [lo, hi]) in arm.ready_pose.iter().zip(&arm.posture) {
        assert!(lo <= q && q <= hi);
    }
    for _ in 0..3 {
        let again = panda(grid);
        assert_eq!(again.physics.arm.ready_pose, arm.ready_pose);
        assert_eq!(again.physics.arm.posture, arm.posture);
    }
    // The tool and suction links are the mounted tool's.
    assert_eq!(arm.tool_link, tabletop_physics::TOOL_POINT_LINK);
    assert_eq!(arm.suction_link, tabletop_physics::TOOL_PAD_LINK);
}

#[test]
fn the_shipped_arm_keeps_its_own_ready_pose() {
    let mut physics = PhysicsConfig::default();
    physics.arm.ready_pose.clear();
    physics.arm.posture.clear();
    let builder = WorldBuilder::new(
        Path::new("."),
        &physics,
        &RobotConfig::default(),
        Grid::new(2, 2).unwrap(),
    )
    .unwrap();
    assert_eq!(builder.physics.arm, PhysicsConfig::default().arm);
}
