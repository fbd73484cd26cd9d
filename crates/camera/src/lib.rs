//! Cameras on the tabletop: pinhole cameras, fixed in the world or riding on an arm link, whose
//! RGB, depth and segmentation images are rendered on the CPU by casting one ray per pixel
//! against parry shapes — the table with its dirt, the cup, the sponge and the arm's URDF
//! visual shapes (meshes included), the same geometry the rerun recording draws. It knows no
//! grid rules, and renders nothing unless asked: a world stepped without a renderer costs what
//! it always did.
//!
//! ```
//! use tabletop_camera::{Images, NO_DEPTH, Renderer};
//! use tabletop_physics::{ArmModel, PhysicsConfig, World};
//!
//! let model = ArmModel::builtin();
//! // A 3x1 table, the cup on cell 1 and the sponge on cell 0; no cameras declared, so the
//! // default pair: `front` above the table's far side and `wrist` beside the tool.
//! let world = World::new(&PhysicsConfig::default(), 3, 1, &model, 1, 0)?;
//! let mut renderer = Renderer::new(&world, &model)?;
//! assert_eq!(renderer.camera_names(), ["front", "wrist"]);
//! let front = renderer.camera("front")?;
//! let frame = renderer.render(&world, front, Images::ALL);
//! assert_eq!(frame.rgb.len(), 128 * 128 * 3);
//! // The centre pixel looks at the table's centre, where the cup stands.
//! let centre = 64 * 128 + 64;
//! assert_eq!(renderer.segments()[frame.segmentation[centre] as usize], "cup");
//! assert!(frame.depth[centre] != NO_DEPTH);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

mod closed_form;
mod frame;
pub mod look;
mod pinhole;
mod png_out;
mod render;
mod shapes;

pub use frame::{Frame, Images, NO_DEPTH};
pub use pinhole::{Camera, default_cameras};
pub use png_out::{write_depth_png, write_rgb_png, write_segmentation_png};
pub use render::Renderer;
pub use shapes::{BACKGROUND, CUP, SPONGE, TABLE};

use thiserror::Error;

/// What can go wrong setting cameras up.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum CameraError {
    #[error("{0}")]
    Config(String),
    #[error("URDF {source_name}: visual mesh `{file}` cannot be loaded for the cameras: {message}")]
    Mesh {
        source_name: String,
        file: String,
        message: String,
    },
    #[error("camera `{name}` is unknown: the scene's cameras are {cameras}")]
    NoSuchCamera { name: String, cameras: String },
}
