//! Success rates and solve times of the inverse kinematics on the tabletop grid.
//!
//! `cargo run --release -p tabletop-robot --example ik_timing`

use std::time::Instant;

use tabletop_robot::{IkSolver, Kinematics, ToolTarget};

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
const HEIGHTS: [f64; 4] = [0.15, 0.0, 0.03, 0.08];

/// The default layout: 0.12 m cells centred at (0.45, 0) on the table top (z = 0).
fn cell_centre(width: usize, height: usize, cell: usize) -> [f64; 2] {
    let (x, y) = ((cell % width) as f64, (cell / width) as f64);
    let gx = x - (width as f64 - 1.0) / 2.0;
    let gy = y - (height as f64 - 1.0) / 2.0;
    [0.45 + 0.12 * gy, -0.12 * gx]
}

/// Solve times and failures of one kind of query.
#[derive(Default)]
struct Stats {
    micros: Vec<f64>,
    failures: usize,
}

impl Stats {
    fn time<T, E>(&mut self, f: impl FnOnce() -> Result<T, E>) -> Option<T> {
        let start = Instant::now();
        let r = f();
        self.micros.push(start.elapsed().as_secs_f64() * 1e6);
        match r {
            Ok(v) => Some(v),
            Err(_) => {
                self.failures += 1;
                None
            }
        }
    }

    fn report(&mut self, name: &str) {
        self.micros.sort_by(f64::total_cmp);
        let n = self.micros.len();
        let q = |p: f64| self.micros[((n - 1) as f64 * p).round() as usize];
        println!(
            "{name:<46} {n:>6} solves, {:>5} failed ({:.2}%), median {:>6.1} µs, p90 {:>6.1}, max {:>7.1}",
            self.failures,
            100.0 * self.failures as f64 / n as f64,
            q(0.5),
            q(0.9),
            q(1.0)
        );
    }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../urdf/tabletop_arm.urdf");
    let arm = Kinematics::from_urdf_file(path, "tcp")?.with_solver(tabletop_solver())?;
    let seed_only = arm.solver().clone();
    let seed_only = tabletop_robot::JacobianSolver {
        ready_poses: Vec::new(),
        ..seed_only
    };
    let ready = ready();
    for (label, yaw) in [
        ("yaw free", None),
        ("yaw 0.3", Some(0.3)),
        ("yaw pi", Some(std::f64::consts::PI)),
    ] {
        let mut walk = Stats::default();
        let mut walk_seed_only = Stats::default();
        let mut from_ready = Stats::default();
        let mut hover = Stats::default();
        for (w, h) in SIZES {
            for z in HEIGHTS {
                // A snake walk over the cells, each solve seeded by the previous solution.
                let mut q = ready.to_vec();
                let mut q2 = ready.to_vec();
                for row in 0..h {
                    for col in 0..w {
                        let col = if row % 2 == 0 { col } else { w - 1 - col };
                        let [x, y] = cell_centre(w, h, row * w + col);
                        let target = ToolTarget {
                            position: [x, y, z],
                            yaw,
                        };
                        if let Some(s) = walk.time(|| arm.solve(&target, &q)) {
                            q = s;
                        }
                        if let Some(s) = walk_seed_only.time(|| seed_only.solve(&arm, &target, &q2))
                        {
                            q2 = s;
                        }
                        from_ready.time(|| arm.solve(&target, &ready));
                        if z == 0.15 {
                            hover.time(|| arm.solve(&target, &ready));
                        }
                    }
                }
            }
        }
        walk.report(&format!("{label}: cell walk, neighbour seed"));
        walk_seed_only.report(&format!("{label}: cell walk, seed only (no ready poses)"));
        from_ready.report(&format!("{label}: every cell from the ready pose"));
        hover.report(&format!("{label}: hover targets from the ready pose"));
    }
    // Random targets over the largest table (4x4 and 7x1 fit in this box), any yaw.
    let mut state = 0x9e37_79b9_7f4a_7c15_u64;
    let mut uniform = |lo: f64, hi: f64| {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        lo + (hi - lo) * (state >> 11) as f64 / (1u64 << 53) as f64
    };
    let mut random_ready = Stats::default();
    let mut random_zero = Stats::default();
    for i in 0..2000 {
        let position = [uniform(0.25, 0.65), uniform(-0.4, 0.4), uniform(0.0, 0.15)];
        let yaw = (i % 2 == 1).then(|| uniform(-std::f64::consts::PI, std::f64::consts::PI));
        let target = ToolTarget { position, yaw };
        random_ready.time(|| arm.solve(&target, &ready));
        random_zero.time(|| arm.solve(&target, &[0.0; 6]));
    }
    random_ready.report("random targets, half at random yaws, from ready");
    random_zero.report("random targets, from the zero pose (straight up)");
    let mut unreachable = Stats::default();
    for _ in 0..100 {
        unreachable.time(|| arm.solve(&ToolTarget::down([2.0, 0.0, 0.1]), &ready));
    }
    unreachable.report("unreachable (2, 0, 0.1) (failures expected)");
    Ok(())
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
