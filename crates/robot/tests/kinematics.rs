//! Kinematics of `urdf/tabletop_arm.urdf` over the tabletop grid.

use std::f64::consts::{FRAC_PI_2, PI};
use std::time::{Duration, Instant};

use proptest::prelude::*;
use tabletop_robot::{IkError, JacobianSolver, Kinematics, KinematicsError, ToolPose, ToolTarget};

const URDF: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../urdf/tabletop_arm.urdf");
const SIZES: [(usize, usize); 9] = [
    (3, 1),
    (4, 1),
    (5, 1),
    (6, 1),
    (7, 1),
    (2, 2),
    (3, 2),
    (3, 3),
    (4, 4),
];
/// Tool-point heights above the table top: hover, then table, sponge top and cup top contact.
const HOVER: f64 = 0.15;
const HEIGHTS: [f64; 4] = [HOVER, 0.0, 0.03, 0.08];

fn arm() -> Kinematics {
    Kinematics::from_urdf_file(URDF, "tcp")
        .and_then(|k| k.with_solver(tabletop_solver()))
        .expect("the tabletop arm loads")
}

/// The default layout: cells of 0.12 m centred at (0.45, 0) on the table top (z = 0), grid x
/// along world −Y, grid y along world +X.
fn cell_centre(width: usize, height: usize, cell: usize) -> [f64; 2] {
    let (x, y) = ((cell % width) as f64, (cell / width) as f64);
    let gx = x - (width as f64 - 1.0) / 2.0;
    let gy = y - (height as f64 - 1.0) / 2.0;
    [0.45 + 0.12 * gy, -0.12 * gx]
}

fn target(width: usize, height: usize, cell: usize, z: f64, yaw: Option<f64>) -> ToolTarget {
    let [x, y] = cell_centre(width, height, cell);
    ToolTarget {
        position: [x, y, z],
        yaw,
    }
}

/// The cells next to `cell` (left, right, up, down).
fn neighbours(width: usize, height: usize, cell: usize) -> Vec<usize> {
    let (x, y) = (cell % width, cell / width);
    let mut n = Vec::new();
    if x > 0 {
        n.push(cell - 1);
    }
    if x + 1 < width {
        n.push(cell + 1);
    }
    if y > 0 {
        n.push(cell - width);
    }
    if y + 1 < height {
        n.push(cell + width);
    }
    n
}

fn distance(a: [f64; 3], b: [f64; 3]) -> f64 {
    a.iter()
        .zip(&b)
        .map(|(x, y)| (x - y).powi(2))
        .sum::<f64>()
        .sqrt()
}

fn wrap(a: f64) -> f64 {
    (a + PI).rem_euclid(2.0 * PI) - PI
}

/// The heading of the tool's x axis, from the quaternion directly.
fn heading_of_x(pose: &ToolPose) -> f64 {
    let [x, y, z, w] = pose.rotation;
    // First column of the rotation matrix of (x, y, z, w).
    let (cx, cy) = (1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y + w * z));
    cy.atan2(cx)
}

/// Checks a solution against its target: position within 1 mm, tool axis within 0.01 rad of
/// straight down, the yaw within 0.01 rad when fixed, the joints within the URDF's limits and
/// the tabletop posture.
fn check(arm: &Kinematics, q: &[f64], target: &ToolTarget, context: &str) {
    let pose = arm.forward(q);
    let error = distance(pose.position, target.position);
    assert!(error <= 1e-3, "{context}: {target}: tcp {error} m off");
    let z = pose.z_axis();
    let tilt = (-z[2]).clamp(-1.0, 1.0).acos();
    assert!(
        tilt <= 0.01,
        "{context}: {target}: tool axis {z:?} tilted {tilt} rad"
    );
    if let Some(yaw) = target.yaw {
        let yaw_error = wrap(heading_of_x(&pose) - yaw).abs();
        assert!(
            yaw_error <= 0.01,
            "{context}: {target}: yaw {yaw_error} rad off"
        );
    }
    for (j, (&v, limits)) in q.iter().zip(arm.joint_limits()).enumerate() {
        let name = &arm.joint_names()[j];
        assert!(
            limits.contains(v),
            "{context}: {target}: {name} = {v} outside {limits:?}"
        );
        let posture = posture()[j];
        assert!(
            posture.contains(v),
            "{context}: {target}: {name} = {v} outside {posture:?}"
        );
    }
}

#[test]
#[allow(clippy::approx_constant)] // the URDF writes its limits as ±3.1416
fn chain_matches_the_urdf() {
    let arm = arm();
    assert_eq!(arm.dof(), 6);
    assert_eq!(arm.tool_link(), "tcp");
    let names = [
        "shoulder_pan_joint",
        "shoulder_lift_joint",
        "elbow_joint",
        "wrist_1_joint",
        "wrist_2_joint",
        "wrist_3_joint",
    ];
    assert_eq!(arm.joint_names(), names);
    let limits = arm.joint_limits();
    assert_eq!((limits[2].lower, limits[2].upper), (-2.8, 2.8));
    for j in [0, 1, 3, 4, 5] {
        assert_eq!((limits[j].lower, limits[j].upper), (-3.1416, 3.1416));
    }
}

#[test]
fn zero_pose_points_straight_up_above_the_base() {
    let arm = arm();
    let pose = arm.forward(&[0.0; 6]);
    // 0.1 + 0.1 + 0.425 + 0.39 + 0.09 + 0.09 + 0.03 + 0.04 m.
    let expected = [0.0, 0.0, 1.265];
    assert!(
        distance(pose.position, expected) < 1e-9,
        "{:?}",
        pose.position
    );
    let z = pose.z_axis();
    assert!(distance(z, [0.0, 0.0, 1.0]) < 1e-9, "tool z {z:?}");
    assert!((pose.tilt_from_down() - PI).abs() < 1e-9);
}

#[test]
fn forward_follows_the_joints() {
    let arm = arm();
    // Shoulder lift by 90°: the arm lies along +X at shoulder height (0.2 m), tool along +X.
    let pose = arm.forward(&[0.0, FRAC_PI_2, 0.0, 0.0, 0.0, 0.0]);
    assert!(
        distance(pose.position, [1.065, 0.0, 0.2]) < 1e-9,
        "{:?}",
        pose.position
    );
    assert!(distance(pose.z_axis(), [1.0, 0.0, 0.0]) < 1e-9);
    // Then pan by 90°: along +Y.
    let pose = arm.forward(&[FRAC_PI_2, FRAC_PI_2, 0.0, 0.0, 0.0, 0.0]);
    assert!(
        distance(pose.position, [0.0, 1.065, 0.2]) < 1e-9,
        "{:?}",
        pose.position
    );
    // The ready pose: the tool down 0.15 m above (0.45, 0), the tcp 0.25 m below wrist 1.
    let pose = arm.forward(&ready());
    assert!(
        distance(pose.position, [0.45, 0.0, 0.15]) < 1e-5,
        "{:?}",
        pose.position
    );
    assert!(pose.tilt_from_down() < 1e-5);
    // Turning the pan turns the yaw with it; rolling wrist 3 (the tool's own axis, pointing
    // down) turns it back.
    let yaw = pose.yaw();
    let mut q = ready();
    q[0] += 0.2;
    assert!((wrap(arm.forward(&q).yaw() - yaw) - 0.2).abs() < 1e-9);
    q[5] += 0.2;
    assert!(wrap(arm.forward(&q).yaw() - yaw).abs() < 1e-9);
    assert!((wrap(heading_of_x(&arm.forward(&q)) - yaw)).abs() < 1e-9);
}

#[test]
fn every_cell_of_every_grid_is_reachable_at_hover_and_contact_heights() {
    let arm = arm();
    for (w, h) in SIZES {
        for z in HEIGHTS {
            // From the ready pose.
            let solutions: Vec<Vec<f64>> = (0..w * h)
                .map(|cell| {
                    let t = target(w, h, cell, z, None);
                    let q = arm
                        .solve(&t, &ready())
                        .unwrap_or_else(|e| panic!("{w}x{h}: {e}"));
                    check(&arm, &q, &t, &format!("{w}x{h} cell {cell} from ready"));
                    q
                })
                .collect();
            // From each neighbour's solution, as a move to the next cell would.
            for cell in 0..w * h {
                let t = target(w, h, cell, z, None);
                for n in neighbours(w, h, cell) {
                    let q = arm
                        .solve(&t, &solutions[n])
                        .unwrap_or_else(|e| panic!("{e}"));
                    check(&arm, &q, &t, &format!("{w}x{h} cell {cell} from cell {n}"));
                }
            }
        }
        // Down from hover to each contact height, and up again, in the same cell.
        for cell in 0..w * h {
            let hover = target(w, h, cell, HOVER, None);
            let above = arm.solve(&hover, &ready()).unwrap();
            for z in &HEIGHTS[1..] {
                let t = target(w, h, cell, *z, None);
                let q = arm.solve(&t, &above).unwrap_or_else(|e| panic!("{e}"));
                check(
                    &arm,
                    &q,
                    &t,
                    &format!("{w}x{h} cell {cell} down from hover"),
                );
                let back = arm.solve(&hover, &q).unwrap_or_else(|e| panic!("{e}"));
                check(
                    &arm,
                    &back,
                    &hover,
                    &format!("{w}x{h} cell {cell} up to hover"),
                );
            }
        }
    }
}

#[test]
fn a_walk_over_the_largest_grids_keeps_the_solutions_close() {
    let arm = arm();
    for (w, h) in [(7, 1), (4, 4)] {
        let mut q = ready().to_vec();
        for row in 0..h {
            for col in 0..w {
                let col = if row % 2 == 0 { col } else { w - 1 - col };
                for z in [HOVER, 0.0, HOVER] {
                    let t = target(w, h, row * w + col, z, None);
                    let next = arm.solve(&t, &q).unwrap_or_else(|e| panic!("{e}"));
                    check(&arm, &next, &t, &format!("{w}x{h} walk"));
                    // A neighbouring target needs no big swing of any joint.
                    let swing = q
                        .iter()
                        .zip(&next)
                        .map(|(a, b)| (a - b).abs())
                        .fold(0.0, f64::max);
                    assert!(
                        swing < 1.0,
                        "{w}x{h} walk to {t}: a joint swung {swing} rad"
                    );
                    q = next;
                }
            }
        }
    }
}

#[test]
fn a_fixed_yaw_is_honoured() {
    let arm = arm();
    // Yaw 0.3 rad: the tool x axis heads 0.3 rad counter-clockwise from world +X.
    // π, and π plus each cell's pan, put wrist 2 at its singular 0 or ±π.
    for yaw in [0.3, -1.2, 2.5, PI, -PI + 0.01] {
        for (w, h) in [(7, 1), (4, 4)] {
            for z in HEIGHTS {
                let mut previous = ready().to_vec();
                for cell in 0..w * h {
                    let t = target(w, h, cell, z, Some(yaw));
                    let q = arm.solve(&t, &ready()).unwrap_or_else(|e| panic!("{e}"));
                    check(&arm, &q, &t, &format!("{w}x{h} cell {cell} from ready"));
                    assert!((wrap(arm.forward(&q).yaw() - yaw)).abs() <= 0.01);
                    let q = arm.solve(&t, &previous).unwrap_or_else(|e| panic!("{e}"));
                    check(
                        &arm,
                        &q,
                        &t,
                        &format!("{w}x{h} cell {cell} from the last cell"),
                    );
                    previous = q;
                }
            }
        }
    }
}

#[test]
fn a_free_yaw_is_left_where_the_seed_has_it() {
    let arm = arm();
    let seed = ready();
    let yaw = arm.forward(&seed).yaw();
    let t = ToolTarget::down([0.45, 0.12, 0.03]);
    let q = arm.solve(&t, &seed).unwrap();
    check(&arm, &q, &t, "yaw free");
    // Only the pan turns the yaw here (about 0.26 rad towards the cell).
    let turned = wrap(arm.forward(&q).yaw() - yaw).abs();
    assert!(turned < 0.35, "the yaw turned by {turned} rad");
}

#[test]
fn an_unreachable_target_fails_quickly_with_the_closest_reach() {
    let arm = arm();
    let t = ToolTarget::down([2.0, 0.0, 0.1]);
    let start = Instant::now();
    let result = arm.solve(&t, &ready());
    let elapsed = start.elapsed();
    assert!(elapsed < Duration::from_millis(100), "took {elapsed:?}");
    let error = result.expect_err("2 m is out of reach");
    let IkError::Unreachable {
        target,
        closest,
        distance: d,
    } = error.clone()
    else {
        panic!("{error:?}")
    };
    assert_eq!(target, t);
    assert!((distance(closest, t.position) - d).abs() < 1e-9);
    // Nearer the target than the start, and within the arm's reach of its base.
    let start_distance = distance(arm.forward(&ready()).position, t.position);
    assert!(d < start_distance, "{d} m, from {start_distance} m");
    assert!(distance(closest, [0.0, 0.0, 0.2]) < 1.07, "{closest:?}");
    assert!(d > 2.0 - 1.07, "{d}");
    let message = error.to_string();
    assert!(message.contains("(2.000, 0.000, 0.100)"), "{message}");
    let c = format!("({:.3}, {:.3}, {:.3})", closest[0], closest[1], closest[2]);
    assert!(message.contains(&c), "{message}");
}

#[test]
fn bad_seeds_and_targets_are_refused() {
    let arm = arm();
    let t = ToolTarget::down([0.45, 0.0, 0.1]);
    assert_eq!(
        arm.solve(&t, &[0.0; 5]),
        Err(IkError::SeedLength {
            expected: 6,
            got: 5
        })
    );
    assert!(matches!(
        arm.solve(&ToolTarget::down([f64::NAN, 0.0, 0.1]), &ready()),
        Err(IkError::NotFinite { .. })
    ));
    // A seed outside the limits is clamped into them, and the solution is inside.
    let q = arm.solve(&t, &[0.0, 0.3, 5.0, 1.0, 1.5, 0.0]).unwrap();
    check(&arm, &q, &t, "clamped seed");
}

#[test]
fn an_unknown_tool_link_is_named() {
    let error = Kinematics::from_urdf_file(URDF, "gripper").unwrap_err();
    let message = error.to_string();
    assert!(message.contains("tabletop_arm.urdf"), "{message}");
    assert!(message.contains("no link `gripper`"), "{message}");
    assert!(message.contains("base_link, shoulder_link"), "{message}");
    assert!(message.contains("tcp"), "{message}");
    let robot = urdf_rs::read_file(URDF).unwrap();
    assert!(matches!(
        Kinematics::from_urdf(&robot, "gripper"),
        Err(KinematicsError::UnknownLink { link, .. }) if link == "gripper"
    ));
}

#[test]
fn other_urdf_errors_are_named() {
    let missing = Kinematics::from_urdf_file("no/such/arm.urdf", "tcp").unwrap_err();
    assert!(
        missing.to_string().contains("no/such/arm.urdf"),
        "{missing}"
    );
    let robot = urdf_rs::read_file(URDF).unwrap();
    let base = Kinematics::from_urdf(&robot, "base_link").unwrap_err();
    assert!(matches!(base, KinematicsError::NoJoints { .. }), "{base}");
    assert!(base.to_string().contains("`base_link`"), "{base}");
    let arm = Kinematics::from_urdf(&robot, "tcp").unwrap();
    let bad = JacobianSolver {
        ready_poses: vec![vec![0.0, 0.0, 3.0, 0.0, 0.0, 0.0]],
        ..JacobianSolver::default()
    };
    let refused = arm.with_solver(bad).unwrap_err().to_string();
    assert!(refused.contains("elbow_joint"), "{refused}");
}

#[test]
fn a_shorter_chain_ends_at_its_link() {
    let robot = urdf_rs::read_file(URDF).unwrap();
    let wrist = Kinematics::from_urdf(&robot, "wrist_1_link").unwrap();
    assert_eq!(wrist.dof(), 4);
    let pose = wrist.forward(&[0.0; 4]);
    assert!(distance(pose.position, [0.0, 0.0, 1.015]) < 1e-9);
}

#[test]
fn clones_solve_independently_across_threads() {
    let arm = arm();
    let t = ToolTarget::down([0.45, 0.12, 0.0]);
    let expected = arm.solve(&t, &ready()).unwrap();
    std::thread::scope(|s| {
        for _ in 0..2 {
            let (arm, copy, expected) = (&arm, arm.clone(), &expected);
            s.spawn(move || {
                for _ in 0..50 {
                    assert_eq!(&arm.solve(&t, &ready()).unwrap(), expected);
                    assert_eq!(&copy.solve(&t, &ready()).unwrap(), expected);
                }
            });
        }
    });
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    /// Any tool-down target over the largest table, at any yaw, from the ready pose.
    #[test]
    fn targets_over_the_table_solve(
        x in 0.25..0.65f64,
        y in -0.40..0.40f64,
        z in 0.0..0.15f64,
        yaw in proptest::option::of(-PI..PI),
    ) {
        let arm = arm();
        let t = ToolTarget { position: [x, y, z], yaw };
        let q = arm.solve(&t, &ready());
        prop_assert!(q.is_ok(), "{}", q.unwrap_err());
        check(&arm, &q.unwrap(), &t, "proptest");
    }
}

#[test]
fn a_yaw_half_a_turn_from_the_seed_is_reached_from_the_seed_alone() {
    let arm = arm();
    let seed_only = JacobianSolver {
        ready_poses: Vec::new(),
        ..tabletop_solver()
    };
    let arm = arm.with_solver(seed_only).unwrap();
    let seed_yaw = arm.forward(&ready()).yaw();
    for (w, h) in [(7, 1), (4, 4)] {
        for cell in 0..w * h {
            for turn in [PI, -PI + 0.05, 0.75 * PI, -0.6 * PI] {
                let t = target(w, h, cell, 0.03, Some(wrap(seed_yaw + turn)));
                let q = arm.solve(&t, &ready()).unwrap_or_else(|e| panic!("{e}"));
                check(
                    &arm,
                    &q,
                    &t,
                    &format!("{w}x{h} cell {cell}, yaw turned {turn}"),
                );
            }
        }
    }
}

#[test]
fn from_the_zero_pose_solutions_keep_the_tabletop_posture() {
    // Straight up is singular, and the Jacobian from it often lands with the wrist folded or
    // the elbow down; the posture limits send those attempts on to the ready poses.
    let arm = arm();
    for (w, h) in [(7, 1), (4, 4)] {
        for cell in 0..w * h {
            for z in HEIGHTS {
                for yaw in [None, Some(0.3)] {
                    let t = target(w, h, cell, z, yaw);
                    let q = arm.solve(&t, &[0.0; 6]).unwrap_or_else(|e| panic!("{e}"));
                    check(&arm, &q, &t, &format!("{w}x{h} cell {cell} from zero"));
                }
            }
        }
    }
}

/// The shipped arm's solver, from the defaults of a scene's `[physics.arm]`.
fn tabletop_solver() -> tabletop_robot::JacobianSolver {
    let config = tabletop_physics::ArmConfig::default();
    tabletop_robot::JacobianSolver::for_arm(&config.ready_pose, &config.posture)
}

/// The shipped arm's ready pose.
fn ready() -> [f64; 6] {
    tabletop_physics::ArmConfig::default()
        .ready_pose
        .try_into()
        .unwrap()
}

#[allow(dead_code)]
fn posture() -> Vec<tabletop_robot::JointLimits> {
    tabletop_physics::ArmConfig::default()
        .posture
        .iter()
        .map(|&[lo, hi]| tabletop_robot::JointLimits::new(lo, hi))
        .collect()
}
