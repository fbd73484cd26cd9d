//! Pinhole cameras resolved against a world: the optics of a `[[physics.camera]]`, its frame on
//! the world or on an arm link, and the default pair a scene gets when it declares none.

use rapier3d::glamx::{Mat3, Quat};
use rapier3d::math::{Pose, Vector};
use tabletop_physics::{ArmModel, CameraConfig, World};

use crate::CameraError;

/// A camera ready to render: its configuration, its mount and its frame there. The frame
/// follows the computer-vision convention: x to the image's right, y down, z along the optical
/// axis (rerun's `RDF`).
#[derive(Clone, Debug)]
pub struct Camera {
    config: CameraConfig,
    /// The link it rides on, by its place in [`World::link_poses`].
    mount: Option<usize>,
    /// Its frame in its mount's frame (the world's when fixed).
    local: Pose,
    /// Focal length, pixels.
    focal: f32,
}

impl Camera {
    /// `config` on `world`, whose links are named `links` (in [`World::link_poses`] order).
    pub(crate) fn new(
        config: &CameraConfig,
        field: &str,
        links: &[String],
    ) -> Result<Camera, CameraError> {
        config.validate(field).map_err(CameraError::Config)?;
        let mount = match &config.link {
            None => None,
            Some(link) => Some(links.iter().position(|l| l == link).ok_or_else(|| {
                CameraError::Config(format!(
                    "{field}.link = {link:?}: the arm has no link of that name with a frame; expected one of {}",
                    links.join(", ")
                ))
            })?),
        };
        let half = (config.fov_degrees.to_radians() / 2.0).tan();
        Ok(Camera {
            config: config.clone(),
            mount,
            local: look_at(config.eye.into(), config.target.into(), config.up.into()),
            focal: config.height as f32 / 2.0 / half,
        })
    }

    pub fn name(&self) -> &str {
        &self.config.name
    }

    pub fn config(&self) -> &CameraConfig {
        &self.config
    }

    pub fn width(&self) -> usize {
        self.config.width as usize
    }

    pub fn height(&self) -> usize {
        self.config.height as usize
    }

    /// Focal length in pixels (square pixels; the principal point at the image's centre).
    pub fn focal_length(&self) -> f32 {
        self.focal
    }

    /// The link it is mounted on, if any.
    pub fn link(&self) -> Option<&str> {
        self.config.link.as_deref()
    }

    /// Its frame in the world, given the links' poses (in [`World::link_poses`] order).
    pub(crate) fn pose_from(&self, links: &[Pose]) -> Pose {
        match self.mount {
            None => self.local,
            Some(i) => links[i] * self.local,
        }
    }

    /// Its frame in `world` now.
    pub fn pose(&self, world: &World) -> Pose {
        match self.mount {
            None => self.local,
            Some(i) => {
                let link = world.link_poses().nth(i).expect("a link of this arm").1;
                link * self.local
            }
        }
    }
}

/// The frame at `eye` whose z looks at `target` and whose −y is as near `up` as it can be.
fn look_at(eye: Vector, target: Vector, up: Vector) -> Pose {
    let forward = (target - eye).normalize();
    let right = forward.cross(up).normalize();
    let down = forward.cross(right);
    Pose::from_parts(
        eye,
        Quat::from_mat3(&Mat3::from_cols(right, down, forward)).normalize(),
    )
}

/// The cameras a scene gets when it declares none: `front`, above the table's far side looking
/// down at it and the arm (robosuite's `frontview`), framed so the whole table top is in view;
/// and `wrist`, on the link the tool hangs from, beside the tool and looking along it.
pub fn default_cameras(world: &World, model: &ArmModel) -> Vec<CameraConfig> {
    let layout = world.layout();
    let [hx, hy] = layout.top_half_extents();
    let centre = layout.frame().translation;
    let fov = 60.0f32;
    // The table top's bounding circle, with a tenth to spare, fills the view.
    let radius = hx.hypot(hy);
    let distance = 1.1 * radius / (fov.to_radians() / 2.0).tan();
    let elevation = 55.0f32.to_radians();
    let eye = centre + Vector::new(distance * elevation.cos(), 0.0, distance * elevation.sin());
    let mut front = CameraConfig::looking("front", eye.into(), centre.into());
    front.fov_degrees = fov;
    front.far = 5.0;
    let mut cameras = vec![front];
    if let Some(wrist) = wrist_camera(world, model) {
        cameras.push(wrist);
    }
    cameras
}

/// The wrist camera: 9 cm beside the tool's axis and 10 cm back from its point, looking at the
/// axis 30 cm beyond the point, on the link the suction link hangs from.
fn wrist_camera(world: &World, model: &ArmModel) -> Option<CameraConfig> {
    let suction = &world.config().with_tool_links().arm.suction_link;
    let flange = &model
        .robot
        .joints
        .iter()
        .find(|j| j.child.link == *suction)?
        .parent
        .link;
    let flange_pose = world.link_poses().find(|(name, _)| name == flange)?.1;
    // The tool's frame in the flange's: where the camera is placed from.
    let tool = flange_pose.inverse() * world.tool_pose();
    let in_flange = |p: Vector| tool.transform_point(p);
    let mut wrist = CameraConfig::looking(
        "wrist",
        in_flange(Vector::new(0.09, 0.0, -0.10)).into(),
        in_flange(Vector::new(0.0, 0.0, 0.30)).into(),
    );
    wrist.link = Some(flange.clone());
    wrist.up = (tool.rotation * Vector::X).into();
    wrist.fov_degrees = 75.0;
    wrist.far = 3.0;
    Some(wrist)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn look_at_points_z_at_the_target_and_y_down() {
        let pose = look_at(
            Vector::new(0.0, 0.0, 1.0),
            Vector::new(1.0, 0.0, 1.0),
            Vector::Z,
        );
        let z = pose.rotation * Vector::Z;
        let y = pose.rotation * Vector::Y;
        let x = pose.rotation * Vector::X;
        assert!((z - Vector::X).length() < 1e-6, "{z:?}");
        assert!((y - Vector::NEG_Z).length() < 1e-6, "{y:?}");
        // Looking along +x with z up, the image's right is world −y.
        assert!((x - Vector::NEG_Y).length() < 1e-6, "{x:?}");
    }
}
