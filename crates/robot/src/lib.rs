//! The bridge between the grid and the physics for `tabletop`: the arm's kinematics (this
//! release), then motion primitives, the discretizer and the physics environment.
//!
//! [`Kinematics`] reads a serial arm from a URDF (`urdf/tabletop_arm.urdf`, tool link `tcp`)
//! and solves the tool poses the task needs: the tool point at a position, the tool pointing
//! straight down, its yaw fixed or free.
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

mod kinematics;

pub use kinematics::{
    IkError, IkSolver, JacobianSolver, JointLimits, Kinematics, KinematicsError, ToolPose,
    ToolTarget,
};
