//! The inverse-kinematics solvers: the [`IkSolver`] trait and k's Jacobian solver.

use std::fmt;

use k::nalgebra::{Isometry3, Matrix3, Vector3};
use k::{InverseKinematicsSolver, SerialChain};
use thiserror::Error;

use super::{
    JointLimits, Kinematics, Point, ToolPose, ToolTarget, distance, limits_of, pose_of, wrap,
};

/// Errors of the inverse kinematics.
#[derive(Clone, Debug, PartialEq, Error)]
#[non_exhaustive]
pub enum IkError {
    /// No attempt reached the target; `closest` is the tool point of the best attempt.
    Unreachable {
        target: ToolTarget,
        closest: [f64; 3],
        distance: f64,
    },
    /// The seed has the wrong number of joint values.
    SeedLength { expected: usize, got: usize },
    /// The target or the seed holds a NaN or an infinity.
    NotFinite { what: &'static str },
}

impl fmt::Display for IkError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Unreachable {
                target,
                closest,
                distance,
            } => {
                write!(
                    f,
                    "cannot reach {target}: the closest reach found puts the tcp at "
                )?;
                write!(f, "{} m, {distance:.4} m from the target", Point(*closest))?;
                if *distance < 0.01 {
                    write!(
                        f,
                        " (the solutions found miss the yaw or the posture limits)"
                    )?;
                }
                Ok(())
            }
            Self::SeedLength { expected, got } => {
                write!(
                    f,
                    "the seed has {got} joint values; the chain has {expected} joints"
                )
            }
            Self::NotFinite { what } => write!(f, "the {what} holds a NaN or an infinity"),
        }
    }
}

/// An inverse-kinematics solver for a [`Kinematics`].
pub trait IkSolver {
    /// Joint values within the limits that put the tool at `target`, starting from `seed`.
    fn solve(
        &self,
        kin: &Kinematics,
        target: &ToolTarget,
        seed: &[f64],
    ) -> Result<Vec<f64>, IkError>;
}

/// k's [`JacobianIkSolver`](k::JacobianIkSolver), run from the seed and then from each ready
/// pose until one attempt converges to a solution within the posture limits.
///
/// An attempt first solves with the yaw free (k's `rotation_z` constraint off, with the target
/// yaw set to the attempt's current yaw); for a fixed yaw it then turns the joint that rolls the
/// tool about its own axis by the yaw error and, unless that meets the target, solves the full
/// pose. k clamps every step into the URDF's joint limits.
#[derive(Clone, Debug, PartialEq)]
pub struct JacobianSolver {
    /// Position tolerance, metres.
    pub position_tolerance: f64,
    /// Orientation tolerance (tilt and yaw), radians.
    pub angle_tolerance: f64,
    /// The fraction of each Jacobian step taken (k's `jacobian_multiplier`).
    pub step_gain: f64,
    /// Jacobian steps per k solve; an attempt runs one or two solves.
    pub max_iterations: usize,
    /// Joint values tried, in order, after the seed.
    pub ready_poses: Vec<Vec<f64>>,
    /// Ranges a solution's joints must also lie in, in chain order (empty: none); a solution
    /// outside them counts as a miss and the next start is tried.
    pub posture: Vec<JointLimits>,
}

impl Default for JacobianSolver {
    /// 1 mm, 0.005 rad, gain 0.5, 40 steps, no ready poses, no posture limits.
    fn default() -> Self {
        Self {
            position_tolerance: 0.001,
            angle_tolerance: 0.005,
            step_gain: 0.5,
            max_iterations: 40,
            ready_poses: Vec::new(),
            posture: Vec::new(),
        }
    }
}

impl JacobianSolver {
    /// The defaults with an arm's ready pose (tried after the seed) and posture ranges, as a
    /// scene's `[physics.arm]` gives them (either empty: none).
    pub fn for_arm(ready_pose: &[f64], posture: &[[f64; 2]]) -> Self {
        Self {
            ready_poses: [ready_pose.to_vec()]
                .into_iter()
                .filter(|p| !p.is_empty())
                .collect(),
            posture: posture
                .iter()
                .map(|&[lo, hi]| JointLimits::new(lo, hi))
                .collect(),
            ..Self::default()
        }
    }
}

/// The end of one failed attempt.
struct Miss {
    reached: [f64; 3],
    distance: f64,
}

impl JacobianSolver {
    fn k_solver(&self) -> k::JacobianIkSolver<f64> {
        k::JacobianIkSolver::new(
            self.position_tolerance,
            self.angle_tolerance,
            self.step_gain,
            self.max_iterations,
        )
    }

    /// One attempt from the chain's current joint values.
    fn attempt(
        &self,
        solver: &k::JacobianIkSolver<f64>,
        chain: &SerialChain<f64>,
        target: &ToolTarget,
    ) -> Result<Vec<f64>, Miss> {
        let start_yaw = pose_of(&chain.end_transform()).yaw();
        let yaw_free = k::Constraints {
            rotation_z: false,
            ..Default::default()
        };
        run(solver, chain, &target.pose(start_yaw), &yaw_free, target)?;
        if let Some(yaw) = target.yaw {
            roll_towards(chain, yaw);
            // With the wrist vertical the roll alone meets the target; a full-pose solve from
            // there could only hurt, since the arm is near its wrist singularity at some yaws.
            if !self.meets(&pose_of(&chain.end_transform()), target) {
                run(
                    solver,
                    chain,
                    &target.pose(yaw),
                    &k::Constraints::default(),
                    target,
                )?;
            }
        }
        let q = chain.joint_positions();
        let in_posture = self.posture.iter().zip(&q).all(|(l, &v)| l.contains(v));
        if in_posture && self.meets(&pose_of(&chain.end_transform()), target) {
            Ok(q)
        } else {
            Err(miss(chain, target))
        }
    }

    /// Whether `pose` meets `target` within the tolerances.
    fn meets(&self, pose: &ToolPose, target: &ToolTarget) -> bool {
        let yaw_ok = target
            .yaw
            .is_none_or(|yaw| wrap(pose.yaw() - yaw).abs() <= self.angle_tolerance);
        distance(pose.position, target.position) <= self.position_tolerance
            && pose.tilt_from_down() <= self.angle_tolerance
            && yaw_ok
    }
}

impl IkSolver for JacobianSolver {
    fn solve(
        &self,
        kin: &Kinematics,
        target: &ToolTarget,
        seed: &[f64],
    ) -> Result<Vec<f64>, IkError> {
        if seed.len() != kin.dof() {
            return Err(IkError::SeedLength {
                expected: kin.dof(),
                got: seed.len(),
            });
        }
        if !seed.iter().all(|q| q.is_finite()) {
            return Err(IkError::NotFinite { what: "seed" });
        }
        if !target
            .position
            .iter()
            .chain(&target.yaw)
            .all(|v| v.is_finite())
        {
            return Err(IkError::NotFinite { what: "target" });
        }
        let solver = self.k_solver();
        let chain = kin.chain();
        let ready = self.ready_poses.iter().map(Vec::as_slice);
        let starts = std::iter::once(seed).chain(ready.filter(|q| q.len() == kin.dof()));
        let mut best: Option<Miss> = None;
        let mut keep = |m: Miss| {
            if best.as_ref().is_none_or(|b| m.distance < b.distance) {
                best = Some(m);
            }
        };
        for start in starts {
            chain.set_joint_positions_clamped(start);
            // A start is itself a reach: an attempt that wanders off never reports worse.
            keep(miss(&chain, target));
            match self.attempt(&solver, &chain, target) {
                Ok(q) => return Ok(q),
                Err(m) => keep(m),
            }
        }
        // How near the tool point can get at all, its orientation free, from the seed.
        chain.set_joint_positions_clamped(seed);
        keep(reach_towards(&chain, target));
        let best = best.expect("the seed is always tried");
        Err(IkError::Unreachable {
            target: *target,
            closest: best.reached,
            distance: best.distance,
        })
    }
}

/// Runs k's solver; on failure, where the last step reached (k restores the joints).
fn run(
    solver: &k::JacobianIkSolver<f64>,
    chain: &SerialChain<f64>,
    pose: &Isometry3<f64>,
    constraints: &k::Constraints,
    target: &ToolTarget,
) -> Result<(), Miss> {
    match solver.solve_with_constraints(chain, pose, constraints) {
        Ok(()) => Ok(()),
        Err(k::Error::NotConvergedError { position_diff, .. }) => {
            let p = &target.position;
            let reached = [
                p[0] - position_diff[0],
                p[1] - position_diff[1],
                p[2] - position_diff[2],
            ];
            Err(Miss {
                reached,
                distance: distance(reached, target.position),
            })
        }
        Err(_) => Err(miss(chain, target)),
    }
}

/// Moves the tool point as near `target` as the joints allow, orientation free: damped least
/// squares on the position rows of the Jacobian, keeping the nearest point met. k cannot report
/// this (it restores the joints when it fails), and it is what an unreachable target's error
/// names as the closest reach.
fn reach_towards(chain: &SerialChain<f64>, target: &ToolTarget) -> Miss {
    const STEPS: usize = 60;
    const DAMPING: f64 = 0.05;
    const MAX_STEP: f64 = 0.1;
    let goal = Vector3::from(target.position);
    let mut best = miss(chain, target);
    for _ in 0..STEPS {
        let here = Vector3::from(pose_of(&chain.end_transform()).position);
        let mut error = goal - here;
        if error.norm() > MAX_STEP {
            error *= MAX_STEP / error.norm();
        }
        let jacobian = k::jacobian(chain);
        let j = jacobian.rows(0, 3);
        let jjt = j * j.transpose() + Matrix3::identity() * DAMPING * DAMPING;
        let Some(inverse) = jjt.try_inverse() else {
            break;
        };
        let dq = j.transpose() * (inverse * error);
        let q: Vec<f64> = chain
            .joint_positions()
            .iter()
            .zip(dq.iter())
            .map(|(q, d)| q + d)
            .collect();
        chain.set_joint_positions_clamped(&q);
        let m = miss(chain, target);
        if m.distance < best.distance {
            best = m;
        }
    }
    best
}

/// A miss at the chain's current tool point.
fn miss(chain: &SerialChain<f64>, target: &ToolTarget) -> Miss {
    let reached = pose_of(&chain.end_transform()).position;
    Miss {
        reached,
        distance: distance(reached, target.position),
    }
}

/// Turns the joint that rolls the tool about its own (vertical) axis, if there is one, so that
/// the tool's yaw becomes `yaw`: the joint whose Jacobian column moves the tool point least and
/// turns it most about Z. The turn is the one within the limits closest to the yaw error.
fn roll_towards(chain: &SerialChain<f64>, yaw: f64) {
    let error = wrap(yaw - pose_of(&chain.end_transform()).yaw());
    let jacobian = k::jacobian(chain);
    let roll = (0..chain.dof())
        .map(|j| {
            let linear = (0..3).map(|i| jacobian[(i, j)].powi(2)).sum::<f64>().sqrt();
            (j, linear, jacobian[(5, j)])
        })
        .filter(|&(_, linear, turn)| turn.abs() > 0.9 && linear < 0.05)
        .min_by(|a, b| a.1.total_cmp(&b.1));
    let Some((j, _, turn)) = roll else { return };
    let mut q = chain.joint_positions();
    let Some(limits) = chain.iter_joints().nth(j).map(|joint| limits_of(&joint)) else {
        return;
    };
    let step = error / turn.signum();
    let tau = std::f64::consts::TAU;
    let candidates = [step, step + tau, step - tau];
    if let Some(best) = candidates
        .into_iter()
        .map(|s| q[j] + s)
        .filter(|v| limits.contains(*v))
        .min_by(|a, b| (a - q[j]).abs().total_cmp(&(b - q[j]).abs()))
    {
        q[j] = best;
        chain.set_joint_positions_clamped(&q);
    }
}
