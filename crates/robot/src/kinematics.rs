//! Forward and inverse kinematics of a serial arm read from a URDF, built on
//! [k](https://docs.rs/k) 0.32.
//!
//! Poses cross this module's boundary as plain arrays (positions in metres, quaternions as
//! `[x, y, z, w]`), never as nalgebra types: k's nalgebra 0.30 stays inside.

use std::fmt;
use std::path::{Path, PathBuf};
use std::sync::{Mutex, MutexGuard, PoisonError};

use k::SerialChain;
use k::nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use thiserror::Error;

mod solver;

pub use solver::{IkError, IkSolver, JacobianSolver};

/// Errors building a [`Kinematics`] from a URDF.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum KinematicsError {
    /// The URDF file could not be read or parsed.
    #[error("cannot read the URDF {}: {message}", path.display())]
    Read { path: PathBuf, message: String },
    /// An error in a URDF read from a file.
    #[error("{}: {source}", path.display())]
    InFile {
        path: PathBuf,
        source: Box<KinematicsError>,
    },
    /// The tool link is not in the URDF.
    #[error("the URDF has no link `{link}`: its links are {}", links.join(", "))]
    UnknownLink { link: String, links: Vec<String> },
    /// The chain from the root to the tool link has no joint to move.
    #[error(
        "the chain from the root to link `{tool_link}` has no revolute, continuous or \
         prismatic joint"
    )]
    NoJoints { tool_link: String },
    /// A movable joint has a zero axis.
    #[error("joint `{joint}` has a zero axis")]
    ZeroAxis { joint: String },
    /// A joint's lower limit is above its upper limit.
    #[error("joint `{joint}` has a lower limit {lower} above its upper limit {upper}")]
    BadLimits {
        joint: String,
        lower: f64,
        upper: f64,
    },
    /// A joint mimics a joint the URDF does not have.
    #[error("joint `{joint}` mimics `{mimicked}`, which the URDF does not have")]
    UnknownMimic { joint: String, mimicked: String },
    /// A solver's ready poses or posture limits do not fit the chain.
    #[error("the solver does not fit the chain: {0}")]
    Solver(String),
}

/// The limits of one joint (radians or metres); infinite for a continuous joint.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointLimits {
    pub lower: f64,
    pub upper: f64,
}

impl JointLimits {
    /// The range `[lower, upper]`.
    pub const fn new(lower: f64, upper: f64) -> Self {
        Self { lower, upper }
    }

    /// Whether `q` lies within the limits (inclusive).
    pub fn contains(&self, q: f64) -> bool {
        (self.lower..=self.upper).contains(&q)
    }

    /// `q` clamped into the limits.
    pub fn clamp(&self, q: f64) -> f64 {
        q.clamp(self.lower, self.upper)
    }
}

/// The pose of the tool link in the base frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ToolPose {
    /// Position of the tool point, metres.
    pub position: [f64; 3],
    /// Orientation as a unit quaternion `[x, y, z, w]`.
    pub rotation: [f64; 4],
}

impl ToolPose {
    /// The tool's x axis in the base frame.
    pub fn x_axis(&self) -> [f64; 3] {
        to_array(quat(self.rotation) * Vector3::x())
    }

    /// The tool's z axis (out of the cup's face) in the base frame.
    pub fn z_axis(&self) -> [f64; 3] {
        to_array(quat(self.rotation) * Vector3::z())
    }

    /// The angle (radians) between the tool's z axis and straight down (−Z).
    pub fn tilt_from_down(&self) -> f64 {
        let z = self.z_axis();
        (-z[2]).clamp(-1.0, 1.0).acos()
    }

    /// The tool's yaw: the heading of its x axis in the XY plane, counter-clockwise from +X
    /// about +Z, in [−π, π]. This is the yaw of [`ToolTarget::yaw`] when the tool points down.
    pub fn yaw(&self) -> f64 {
        let x = self.x_axis();
        x[1].atan2(x[0])
    }
}

/// What the inverse kinematics solves for: the tool point at `position` with the tool's z axis
/// pointing straight down (−Z), and the tool's [yaw](ToolPose::yaw) either fixed or free.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ToolTarget {
    /// Position of the tool point in the base frame, metres.
    pub position: [f64; 3],
    /// Heading of the tool's x axis (radians, counter-clockwise from +X), or `None` for any.
    pub yaw: Option<f64>,
}

impl ToolTarget {
    /// The tool pointing down at `position`, any yaw.
    pub fn down(position: [f64; 3]) -> Self {
        Self {
            position,
            yaw: None,
        }
    }

    /// The tool pointing down at `position` with its x axis heading `yaw`.
    pub fn with_yaw(position: [f64; 3], yaw: f64) -> Self {
        Self {
            position,
            yaw: Some(yaw),
        }
    }

    /// The pose with the tool pointing down and the given yaw: `Rz(yaw) · Rx(π)`.
    pub(crate) fn pose(&self, yaw: f64) -> Isometry3<f64> {
        let [x, y, z] = self.position;
        let rotation = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw)
            * UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI);
        Isometry3::from_parts(Translation3::new(x, y, z), rotation)
    }
}

impl fmt::Display for ToolTarget {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "tcp at {} m, tool down, ", Point(self.position))?;
        match self.yaw {
            Some(yaw) => write!(f, "yaw {yaw:.3} rad"),
            None => write!(f, "yaw free"),
        }
    }
}

/// A serial arm from its URDF: the chain from the root link to a tool link.
///
/// It holds k's chain behind a mutex, so it can be shared between threads (calls are
/// serialised); clone it for parallel work.
pub struct Kinematics {
    chain: Mutex<SerialChain<f64>>,
    tool_link: String,
    joint_names: Vec<String>,
    limits: Vec<JointLimits>,
    solver: JacobianSolver,
}

impl Clone for Kinematics {
    fn clone(&self) -> Self {
        Self {
            chain: Mutex::new(self.chain().clone()),
            tool_link: self.tool_link.clone(),
            joint_names: self.joint_names.clone(),
            limits: self.limits.clone(),
            solver: self.solver.clone(),
        }
    }
}

impl fmt::Debug for Kinematics {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Kinematics")
            .field("tool_link", &self.tool_link)
            .field("joint_names", &self.joint_names)
            .field("limits", &self.limits)
            .field("solver", &self.solver)
            .finish()
    }
}

impl Kinematics {
    /// The serial chain from the root of `robot` to `tool_link`, with a default
    /// [`JacobianSolver`] (no ready poses).
    pub fn from_urdf(robot: &urdf_rs::Robot, tool_link: &str) -> Result<Self, KinematicsError> {
        validate(robot, tool_link)?;
        let tree = k::Chain::<f64>::from(robot);
        let end = tree
            .find_link(tool_link)
            .ok_or_else(|| unknown_link(robot, tool_link))?;
        let chain = SerialChain::from_end(end);
        if chain.dof() == 0 {
            return Err(KinematicsError::NoJoints {
                tool_link: tool_link.to_owned(),
            });
        }
        let joint_names = chain.iter_joints().map(|j| j.name.clone()).collect();
        let limits = chain.iter_joints().map(|j| limits_of(&j)).collect();
        Ok(Self {
            chain: Mutex::new(chain),
            tool_link: tool_link.to_owned(),
            joint_names,
            limits,
            solver: JacobianSolver::default(),
        })
    }

    /// [`from_urdf`](Self::from_urdf) on the URDF file at `path`; errors name the file.
    pub fn from_urdf_file(
        path: impl AsRef<Path>,
        tool_link: &str,
    ) -> Result<Self, KinematicsError> {
        let path = path.as_ref();
        let robot = urdf_rs::read_file(path).map_err(|e| KinematicsError::Read {
            path: path.to_owned(),
            message: e.to_string(),
        })?;
        Self::from_urdf(&robot, tool_link).map_err(|e| KinematicsError::InFile {
            path: path.to_owned(),
            source: Box::new(e),
        })
    }

    /// This chain with `solver` as the solver of [`solve`](Self::solve); its ready poses must
    /// lie within the joint limits, and they and its posture must have one value per joint.
    pub fn with_solver(mut self, solver: JacobianSolver) -> Result<Self, KinematicsError> {
        let dof = self.dof();
        if !solver.posture.is_empty() && solver.posture.len() != dof {
            return Err(KinematicsError::Solver(format!(
                "the posture limits have {} joints, the chain has {dof}",
                solver.posture.len()
            )));
        }
        for (index, pose) in solver.ready_poses.iter().enumerate() {
            if pose.len() != dof {
                return Err(KinematicsError::Solver(format!(
                    "ready pose {index} has {} joint values, the chain has {dof} joints",
                    pose.len()
                )));
            }
            if let Some(j) = (0..dof).find(|&j| !self.limits[j].contains(pose[j])) {
                let l = self.limits[j];
                return Err(KinematicsError::Solver(format!(
                    "ready pose {index} puts joint `{}` at {}, outside its limits [{}, {}]",
                    self.joint_names[j], pose[j], l.lower, l.upper
                )));
            }
        }
        self.solver = solver;
        Ok(self)
    }

    /// The solver [`solve`](Self::solve) uses.
    pub fn solver(&self) -> &JacobianSolver {
        &self.solver
    }

    /// The tool link's name.
    pub fn tool_link(&self) -> &str {
        &self.tool_link
    }

    /// The movable joints from the root to the tool, in chain order.
    pub fn joint_names(&self) -> &[String] {
        &self.joint_names
    }

    /// The joints' limits from the URDF, in chain order.
    pub fn joint_limits(&self) -> &[JointLimits] {
        &self.limits
    }

    /// The number of movable joints.
    pub fn dof(&self) -> usize {
        self.joint_names.len()
    }

    /// The tool pose at joint values `q` (not clamped into the limits).
    ///
    /// # Panics
    ///
    /// If `q` does not have [`dof`](Self::dof) values.
    pub fn forward(&self, q: &[f64]) -> ToolPose {
        assert_eq!(
            q.len(),
            self.dof(),
            "forward: {} joint values for {} joints",
            q.len(),
            self.dof()
        );
        let chain = self.chain();
        chain.set_joint_positions_unchecked(q);
        pose_of(&chain.end_transform())
    }

    /// The height (base frame z) of each joint's origin at joints `q`, root first.
    pub fn joint_heights(&self, q: &[f64]) -> Vec<f64> {
        let chain = self.chain();
        chain.set_joint_positions_unchecked(q);
        chain
            .update_transforms()
            .iter()
            .map(|t| t.translation.vector.z)
            .collect()
    }

    /// Joint values within the limits that put the tool at `target`, starting from `seed`
    /// (usually the current joints), with this chain's [`JacobianSolver`].
    pub fn solve(&self, target: &ToolTarget, seed: &[f64]) -> Result<Vec<f64>, IkError> {
        self.solver.solve(self, target, seed)
    }

    /// The locked chain; a poisoned lock is taken over, since every call sets the joints first.
    pub(crate) fn chain(&self) -> MutexGuard<'_, SerialChain<f64>> {
        self.chain.lock().unwrap_or_else(PoisonError::into_inner)
    }
}

/// Checks what k would panic on or silently accept.
fn validate(robot: &urdf_rs::Robot, tool_link: &str) -> Result<(), KinematicsError> {
    if !robot.links.iter().any(|l| l.name == tool_link) {
        return Err(unknown_link(robot, tool_link));
    }
    for joint in &robot.joints {
        let movable = matches!(
            joint.joint_type,
            urdf_rs::JointType::Revolute
                | urdf_rs::JointType::Continuous
                | urdf_rs::JointType::Prismatic
        );
        if movable && joint.axis.xyz.iter().all(|&a| a == 0.0) {
            return Err(KinematicsError::ZeroAxis {
                joint: joint.name.clone(),
            });
        }
        if joint.limit.lower > joint.limit.upper {
            return Err(KinematicsError::BadLimits {
                joint: joint.name.clone(),
                lower: joint.limit.lower,
                upper: joint.limit.upper,
            });
        }
        if let Some(mimic) = &joint.mimic
            && !robot.joints.iter().any(|j| j.name == mimic.joint)
        {
            return Err(KinematicsError::UnknownMimic {
                joint: joint.name.clone(),
                mimicked: mimic.joint.clone(),
            });
        }
    }
    Ok(())
}

fn unknown_link(robot: &urdf_rs::Robot, link: &str) -> KinematicsError {
    KinematicsError::UnknownLink {
        link: link.to_owned(),
        links: robot.links.iter().map(|l| l.name.clone()).collect(),
    }
}

/// The limits k enforces: none (infinite) where the URDF's lower equals its upper.
pub(crate) fn limits_of(joint: &k::Joint<f64>) -> JointLimits {
    joint.limits.as_ref().map_or(
        JointLimits {
            lower: f64::NEG_INFINITY,
            upper: f64::INFINITY,
        },
        |r| JointLimits {
            lower: r.min,
            upper: r.max,
        },
    )
}

pub(crate) fn pose_of(iso: &Isometry3<f64>) -> ToolPose {
    let t = iso.translation.vector;
    let q = iso.rotation.coords;
    ToolPose {
        position: [t.x, t.y, t.z],
        rotation: [q.x, q.y, q.z, q.w],
    }
}

fn quat(r: [f64; 4]) -> UnitQuaternion<f64> {
    UnitQuaternion::from_quaternion(k::nalgebra::Quaternion::new(r[3], r[0], r[1], r[2]))
}

fn to_array(v: Vector3<f64>) -> [f64; 3] {
    [v.x, v.y, v.z]
}

pub(crate) fn distance(a: [f64; 3], b: [f64; 3]) -> f64 {
    a.iter()
        .zip(&b)
        .map(|(x, y)| (x - y).powi(2))
        .sum::<f64>()
        .sqrt()
}

/// `a` wrapped into (−π, π].
pub(crate) fn wrap(a: f64) -> f64 {
    use std::f64::consts::{PI, TAU};
    let w = a.rem_euclid(TAU);
    if w > PI { w - TAU } else { w }
}

/// A point printed to the millimetre.
pub(crate) struct Point([f64; 3]);

impl fmt::Display for Point {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let [x, y, z] = self.0;
        write!(f, "({x:.3}, {y:.3}, {z:.3})")
    }
}
