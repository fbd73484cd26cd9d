//! The physical tabletop: a rapier3d world with a table whose top carries the W×H grid, an arm
//! loaded from URDF and driven by joint motors, a cup and a sponge, a suction grasp, a breakage
//! check standing in for "broken cup", and dirt that the sponge wipes. It knows no grid rules.
//!
//! ```
//! use tabletop_physics::{ArmModel, PhysicsConfig, World};
//!
//! // The shipped arm over a 3x1 table, the cup on cell 1 and the sponge on cell 0, stepped
//! // for a tenth of a second at the default 180 Hz.
//! let model = ArmModel::builtin();
//! let mut world = World::new(&PhysicsConfig::default(), 3, 1, &model, 1, 0)?;
//! for _ in 0..18 {
//!     world.step()?;
//! }
//! assert!((world.time() - 0.1).abs() < 1e-6);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

mod arm;
mod arm_config;
mod arm_model;
mod breakage;
mod camera;
mod clearance;
mod config;
mod dirt;
mod error;
mod fold;
mod hulls;
mod layout;
mod tool;
mod variation;
mod variation_config;
mod world;

pub use arm::{Arm, ArmJoint, urdf_pose};
pub use arm_config::{ArmConfig, TOOL_PAD_LINK, TOOL_POINT_LINK, ToolConfig};
pub use arm_model::{ArmModel, BUILTIN_URDF};
pub use breakage::Breakage;
pub use camera::{CameraConfig, MAX_CAMERA_FAR, MAX_CAMERA_SIDE};
pub use config::{
    BreakageConfig, Coriolis, CupConfig, DirtConfig, PhysicsConfig, SpongeConfig, SuctionConfig,
    TableConfig,
};
pub use dirt::Dirt;
pub use error::PhysicsError;
pub use layout::TableLayout;
pub use variation::Draw;
pub use variation_config::VariationConfig;
pub use world::{Object, StepHook, World};

/// rapier's math types, re-exported so that users need not depend on rapier to read poses.
pub use rapier3d::glamx::EulerRot;
pub use rapier3d::math::{Pose, Real, Rotation, Vector};
/// The URDF loader, and through it the `urdf_rs` the arm was parsed with.
pub use rapier3d_urdf as rapier_urdf;
