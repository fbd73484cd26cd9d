//! The bridge between the grid and the physics: the arm's kinematics (k, from the same parsed
//! URDF the physics loaded), motion tracked by the joint motors, the discretizer from physics
//! snapshots to the paper's grid state, and the inverse: building the world in a grid state.
//!
//! ```
//! use tabletop_physics::ArmConfig;
//! use tabletop_robot::{JacobianSolver, Kinematics, ToolTarget};
//!
//! # let urdf = concat!(env!("CARGO_MANIFEST_DIR"), "/../../urdf/tabletop_arm.urdf");
//! // From the workspace root: "urdf/tabletop_arm.urdf"; its ready pose and posture are the
//! // defaults of a scene's `[physics.arm]`.
//! let config = ArmConfig::default();
//! let arm = Kinematics::from_urdf_file(urdf, "tcp")?
//!     .with_solver(JacobianSolver::for_arm(&config.ready_pose, &config.posture))?;
//! let seed = config.ready_pose.clone();
//! // The tool point 0.15 m above (0.45, 0.12) on the table, pointing down, any yaw.
//! let q = arm.solve(&ToolTarget::down([0.45, 0.12, 0.15]), &seed)?;
//! let pose = arm.forward(&q);
//! assert!(pose.tilt_from_down() < 0.01);
//! // The same with the tool's x axis heading along world +Y.
//! let yaw = std::f64::consts::FRAC_PI_2;
//! let q = arm.solve(&ToolTarget::with_yaw([0.45, 0.12, 0.15], yaw), &q)?;
//! assert!((arm.forward(&q).yaw() - yaw).abs() < 0.01);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

mod agreement;
mod arm;
mod build;
mod config;
mod discretize;
mod env;
mod kinematics;
mod line_cache;
mod motion;
mod primitives;
mod reach;
mod ready;

pub use agreement::{Agreement, Knob, Observed, Tally, Trial, sweep, trial, trial_with, trials};
pub use arm::ArmKinematics;
pub use build::WorldBuilder;
pub use config::RobotConfig;
pub use discretize::{DiscretizeError, Snapshot, Verdict, discretize, grid_object, physics_object};
pub use env::{HookFactory, PhysicsEnv, observed_effect};
pub use kinematics::{
    IkError, IkSolver, JacobianSolver, JointLimits, Kinematics, KinematicsError, ToolPose,
    ToolTarget,
};
pub use line_cache::LineCache;
pub use motion::{MotionError, MoveEnd, Mover};
pub use primitives::{PrimitiveReport, execute};
pub use reach::{BuildError, above_cell, check_reach};
