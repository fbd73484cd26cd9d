//! The physical world on its own: rest, tipping, falling, determinism, bad input.

use std::path::Path;

use tabletop_physics::*;

fn world(width: usize, height: usize, cup: usize, sponge: usize) -> World {
    World::new(
        &PhysicsConfig::default(),
        width,
        height,
        &ArmModel::builtin(),
        cup,
        sponge,
    )
    .unwrap()
}

#[test]
fn a_scene_at_rest_stays_put() {
    for (w, h, cup, sponge) in [(3, 1, 1, 0), (2, 2, 2, 0), (3, 2, 3, 0), (7, 1, 3, 6)] {
        let mut world = world(w, h, cup, sponge);
        world.run_for(0.5).unwrap(); // settle
        let before: Vec<_> = Object::ALL
            .iter()
            .map(|&o| world.object_pose(o).translation)
            .collect();
        let tool = world.tool_pose().translation;
        world.run_for(2.0).unwrap();
        for (&o, b) in Object::ALL.iter().zip(&before) {
            let moved = (world.object_pose(o).translation - *b).length();
            assert!(moved < 1e-3, "{w}x{h}: the {} moved {moved} m", o.name());
        }
        assert!((world.tool_pose().translation - tool).length() < 1e-3);
        assert_eq!(world.breakage(), None);
        // Objects stand on their cells.
        let cup_at = world
            .layout()
            .cell_under(world.object_pose(Object::Cup).translation);
        assert_eq!(cup_at, Some(cup));
    }
}

#[test]
fn the_arm_holds_its_pose_and_follows_targets() {
    let mut world = world(3, 1, 1, 0);
    let target = [0.3, 0.5, 1.0, 1.2, -0.4, 0.2];
    world.set_joint_targets(&target);
    world.run_for(2.0).unwrap();
    for (q, t) in world.joint_positions().iter().zip(target) {
        assert!((q - t).abs() < 0.01, "{q} vs {t}");
    }
}

#[test]
fn a_tipped_cup_is_broken_and_stays_broken() {
    let mut world = world(3, 1, 1, 0);
    world.run_for(0.2).unwrap();
    let cup = world.object_body(Object::Cup);
    // A sideways shove at the rim's height tips it over.
    let body = &mut world.physics_mut().bodies[cup];
    body.apply_impulse_at_point(
        Vector::new(0.0, 0.25, 0.0),
        body.translation() + Vector::new(0.0, 0.0, 0.04),
        true,
    );
    world.run_for(1.0).unwrap();
    assert!(
        world.cup_tilt_degrees() > 45.0,
        "{}",
        world.cup_tilt_degrees()
    );
    assert!(
        matches!(world.breakage(), Some(Breakage::Tipped { .. })),
        "{:?}",
        world.breakage()
    );
    world.set_dirty(0, true);
    world.run_for(0.1).unwrap();
    assert!(world.breakage().is_some());
}

#[test]
fn a_cup_that_falls_off_the_table_is_broken() {
    let mut world = world(3, 1, 2, 0);
    let cup = world.object_body(Object::Cup);
    world.physics_mut().bodies[cup].set_linvel(Vector::new(0.0, -1.5, 0.0), true);
    world.run_for(1.5).unwrap();
    assert!(
        world.breakage().is_some(),
        "{:?}",
        world.object_pose(Object::Cup)
    );
}

#[test]
fn a_small_drop_is_gentle() {
    let mut world = world(3, 1, 1, 0);
    let cup = world.object_body(Object::Cup);
    let pose = world.object_pose(Object::Cup);
    world.physics_mut().bodies[cup]
        .set_translation(pose.translation + Vector::new(0.0, 0.0, 0.01), true);
    world.run_for(1.0).unwrap();
    assert_eq!(world.breakage(), None, "peaks {:?}", world.peak_impulses());
}

#[test]
fn stepping_is_deterministic() {
    let run = || {
        let mut world = world(3, 2, 3, 0);
        for i in 0..600 {
            let s = (i as f32 / 100.0).sin();
            world.set_joint_targets(&[0.4 * s, 0.5 + 0.4 * s, 1.4, 0.9, 0.2 * s, 0.0]);
            world.step().unwrap();
        }
        let poses: Vec<_> = Object::ALL.iter().map(|&o| world.object_pose(o)).collect();
        (world.joint_positions(), world.tool_pose(), poses)
    };
    let (a, b) = (run(), run());
    assert_eq!(format!("{a:?}"), format!("{b:?}"));
}

#[test]
fn a_non_finite_state_stops_with_the_bodys_name() {
    let mut world = world(3, 1, 1, 0);
    let sponge = world.object_body(Object::Sponge);
    world.physics_mut().bodies[sponge].set_linvel(Vector::new(f32::NAN, 0.0, 0.0), true);
    let err = world.step().unwrap_err().to_string();
    assert!(
        err.contains("sponge") && err.contains("non-finite"),
        "{err}"
    );
}

#[test]
fn bad_arms_are_refused_with_the_file_and_the_field() {
    let err = ArmModel::from_file(Path::new("urdf/none.urdf"))
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("urdf/none.urdf") && err.contains("cannot read"),
        "{err}"
    );
    let err = ArmModel::from_str("<robot name='x'><link", "bad.urdf", Path::new(".")).unwrap_err();
    assert!(err.to_string().contains("bad.urdf"), "{err}");
    // An empty range of a joint's limits (found by the fuzzer: the motor's clamp panicked).
    let inverted = tabletop_physics::BUILTIN_URDF.replacen(
        r#"lower="-2.8000" upper="2.8000""#,
        r#"lower="52.8" upper="2.8""#,
        1,
    );
    let err = ArmModel::from_str(&inverted, "inverted.urdf", Path::new("."))
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("inverted.urdf") && err.contains("elbow_joint") && err.contains("[52.8, 2.8]"),
        "{err}"
    );
    let mut config = PhysicsConfig::default();
    config.arm.tool_link = "gripper".into();
    let err = World::new(&config, 3, 1, &ArmModel::builtin(), 1, 0)
        .err()
        .unwrap()
        .to_string();
    assert!(
        err.contains("no link `gripper`") && err.contains("tool_link") && err.contains("tcp"),
        "{err}"
    );
    let mut config = PhysicsConfig::default();
    config.table.cell_size = 0.05;
    let err = World::new(&config, 3, 1, &ArmModel::builtin(), 1, 0)
        .err()
        .unwrap()
        .to_string();
    assert!(err.contains("physics.table.cell_size"), "{err}");
}

#[test]
fn physics_config_has_defaults_and_refuses_unknown_fields() {
    let config: PhysicsConfig = toml::from_str("time_step = 0.002\n[cup]\nmass = 0.3\n").unwrap();
    assert_eq!(config.cup.mass, 0.3);
    assert_eq!(config.cup.height, 0.08);
    assert_eq!(config.time_step, 0.002);
    let err = toml::from_str::<PhysicsConfig>("[cup]\ncolour = 1\n")
        .unwrap_err()
        .to_string();
    assert!(err.contains("colour"), "{err}");
}

/// Every number of `[physics]` has bounds: the ends are accepted, beyond them (or NaN) is
/// refused with the field and the range it accepts.
#[test]
fn physics_numbers_out_of_their_range_are_refused_naming_the_range() {
    let check = |toml_text: &str| {
        toml::from_str::<PhysicsConfig>(toml_text)
            .unwrap()
            .validate()
    };
    for accepted in [
        "time_step = 1e-4",
        "time_step = 0.05",
        "gravity = 0",
        "gravity = -100",
        "[cup]\nmass = 1e-3",
        "[sponge]\nmass = 100",
        "[table]\nfriction = 10",
        "[arm]\nmotor_stiffness = 1e8",
        "[arm]\nmotor_damping = 1e6",
        "[arm]\nbase_rpy = [6.28, 0, 0]",
    ] {
        assert_eq!(check(accepted), Ok(()), "{accepted}");
    }
    for (refused, says) in [
        (
            "time_step = 10",
            "physics.time_step = 10: expected seconds in [1e-4, 0.05]",
        ),
        ("time_step = 0", "physics.time_step = 0: expected seconds"),
        (
            "gravity = nan",
            "physics.gravity = NaN: expected m/s² in [-100, 0]",
        ),
        ("gravity = 9.81", "physics.gravity = 9.81"),
        (
            "[cup]\nmass = 1e9",
            "physics.cup.mass = 1000000000: expected kg in [1e-3, 100]",
        ),
        (
            "[sponge]\nfriction = 1e6",
            "physics.sponge.friction = 1000000",
        ),
        (
            "[arm]\nmotor_stiffness = 1e12",
            "physics.arm.motor_stiffness",
        ),
        (
            "[arm]\nmotor_damping = -1",
            "physics.arm.motor_damping = -1",
        ),
        (
            "[arm]\nbase_position = [0, 0, inf]",
            "physics.arm.base_position[2] = inf",
        ),
        (
            "[table]\ntop_height = 20",
            "physics.table.top_height = 20: expected metres in [-10, 10]",
        ),
        (
            "[breakage]\nwindow = 5",
            "physics.breakage.window = 5: expected seconds in (0, 1]",
        ),
    ] {
        let err = check(refused).unwrap_err();
        assert!(err.contains(says), "{refused}: {err}");
    }
}

#[test]
fn an_arm_with_stl_obj_and_dae_meshes_loads_and_collides() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/assets/mesh_arm.urdf");
    let model = ArmModel::from_file(&path).unwrap();
    let mut world = World::new(&PhysicsConfig::default(), 3, 1, &model, 1, 0).unwrap();
    // Every link with a collision element got its collider, meshes included (some on the body
    // of the link they are fixed to), except the shoulder, which can never touch anything.
    let mut with_shapes: Vec<&str> = world
        .arm()
        .collider_links
        .iter()
        .map(|(_, link)| link.as_str())
        .collect();
    with_shapes.dedup();
    assert_eq!(with_shapes.len(), 7, "{with_shapes:?}");
    world.run_for(0.5).unwrap();
    assert_eq!(world.breakage(), None);
    // A missing mesh is an error naming the link and the file, not a silently absent collider.
    let dir = std::env::temp_dir().join(format!("tabletop-mesh-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let text = std::fs::read_to_string(&path)
        .unwrap()
        .replace("meshes/box.stl", "meshes/gone.stl");
    std::fs::write(dir.join("arm.urdf"), text).unwrap();
    let err = ArmModel::from_file(&dir.join("arm.urdf"))
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("upper_arm_link") && err.contains("meshes/gone.stl"),
        "{err}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The shipped arm's suction cup hangs from wrist 3 on a fixed joint: it is folded into wrist
/// 3's body (one multibody link fewer to step), its collider keeps its own name and place, its
/// frame is still reported, and the arm weighs what its URDF says.
#[test]
fn a_link_on_a_fixed_joint_rides_on_its_parents_body() {
    let mut w = world(3, 1, 1, 0);
    // Mass properties are worked out at the first step.
    w.step().unwrap();
    let arm = w.arm();
    let bodies = &w.physics().bodies;
    let names: Vec<&str> = arm.links.iter().map(|(n, _)| n.as_str()).collect();
    assert!(!names.contains(&"suction_cup"), "{names:?}");
    assert_eq!(names.len(), 7, "base, six moving links: {names:?}");
    let (_, wrist_3) = arm.links.iter().find(|(n, _)| n == "wrist_3_link").unwrap();
    assert_eq!(arm.suction_body, *wrist_3);
    let owner = arm
        .collider_links
        .iter()
        .find(|(c, _)| *c == arm.suction_collider)
        .map(|(_, n)| n.as_str());
    assert_eq!(owner, Some("suction_cup"));
    // The pad's collider 3 cm + 2 cm (its centre) along wrist 3's axis, as the URDF places it.
    let local = *w.physics().colliders[arm.suction_collider]
        .position_wrt_parent()
        .unwrap();
    assert!(
        (local.translation - Vector::new(0.0, 0.0, 0.05)).length() < 1e-5,
        "{local:?}"
    );
    let wrist = bodies[*wrist_3].position();
    let frame = w.link_poses().find(|(n, _)| *n == "suction_cup").unwrap().1;
    assert!(((wrist.inverse() * frame).translation - Vector::new(0.0, 0.0, 0.03)).length() < 1e-5);
    // The URDF's moving links weigh 17.1 kg, the suction cup's 0.1 kg now in wrist 3's body.
    let moving: f32 = arm
        .links
        .iter()
        .filter(|(n, _)| n != "base_link")
        .map(|(_, b)| bodies[*b].mass())
        .sum();
    assert!((moving - 17.1).abs() < 1e-3, "{moving}");
    assert!((bodies[*wrist_3].mass() - 0.3).abs() < 1e-5);
}

/// The shoulder turns on the fixed base 21 cm from the table's near edge: at no angle can its
/// collider reach the table, an object or the floor, so it is left out; the upper arm, which the
/// shoulder lift swings down to the table, keeps its collider, as does every other link.
#[test]
fn a_collider_that_can_never_touch_anything_is_left_out() {
    let w = world(3, 1, 1, 0);
    let owners: Vec<&str> = w
        .arm()
        .collider_links
        .iter()
        .map(|(_, link)| link.as_str())
        .collect();
    assert!(!owners.contains(&"shoulder_link"), "{owners:?}");
    for link in [
        "base_link",
        "upper_arm_link",
        "forearm_link",
        "wrist_1_link",
        "wrist_3_link",
    ] {
        assert!(owners.contains(&link), "{link}: {owners:?}");
    }
    // A table pulled up to the base: the shoulder could reach it, and keeps its collider.
    let mut config = PhysicsConfig::default();
    config.table.grid_center = [0.2, 0.0];
    let near = World::new(&config, 3, 1, &ArmModel::builtin(), 1, 0).unwrap();
    assert!(
        near.arm()
            .collider_links
            .iter()
            .any(|(_, link)| link == "shoulder_link")
    );
}

/// A tool mounted with no offset sits out along its axis by what the flange's own shapes reach
/// (the Panda's hand and fingers, about 11 cm), plus a standing cup's 8 cm and 2 cm of
/// clearance, less the pad's 4 cm: the hand stays above a cup on the next cell while the pad
/// touches the table. An offset given is kept as it is.
#[test]
fn a_tool_with_no_offset_is_mounted_clear_of_standing_objects() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../urdf/franka_panda/panda.urdf");
    let pad_offset = |offset: Option<[f32; 3]>| {
        let mut model = ArmModel::from_file(&path).unwrap();
        let tool = ToolConfig {
            flange: "panda_hand".into(),
            offset,
            ..ToolConfig::default()
        };
        model.mount_tool(&tool, 0.08).unwrap();
        let joint = model
            .robot
            .joints
            .iter()
            .find(|j| j.child.link == TOOL_PAD_LINK)
            .unwrap();
        joint.origin.xyz.0
    };
    let [x, y, z] = pad_offset(None);
    assert!(
        x.abs() < 1e-9 && y.abs() < 1e-9,
        "along the pad's axis only: {x} {y}"
    );
    assert!((0.13..0.19).contains(&z), "{z}");
    assert_eq!(pad_offset(Some([0.0, 0.0, 0.1])), [0.0, 0.0, 0.1f32 as f64]);
}
