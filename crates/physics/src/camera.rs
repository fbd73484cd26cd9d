//! `[[physics.camera]]`: the pinhole cameras a scene declares. This is their description only;
//! `tabletop-camera` renders them. A scene that declares none gets a default pair (a camera
//! above the table and one on the tool's flange), worked out from the table and the arm when
//! the renderer is built.

use serde::{Deserialize, Serialize};

/// One pinhole camera: its image, its optics, and where it stands — in the world, or on an arm
/// link whose frame `eye`, `target` and `up` are then given in, so that it moves with the arm.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CameraConfig {
    /// Its name, as observations, recordings and `tabletop render --camera` call it.
    pub name: String,
    /// Image width, pixels (default 128).
    #[serde(default = "default_size")]
    pub width: u32,
    /// Image height, pixels (default 128).
    #[serde(default = "default_size")]
    pub height: u32,
    /// Vertical field of view, degrees (default 60).
    #[serde(default = "default_fov")]
    pub fov_degrees: f32,
    /// Nearest distance seen along the optical axis, m (default 0.01).
    #[serde(default = "default_near")]
    pub near: f32,
    /// Farthest distance seen along the optical axis, m (default 10).
    #[serde(default = "default_far")]
    pub far: f32,
    /// The arm link it is mounted on; the world when absent.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub link: Option<String>,
    /// Where the optical centre is, m (in the link's frame when mounted).
    pub eye: [f32; 3],
    /// A point it looks at, m (in the same frame).
    pub target: [f32; 3],
    /// The direction that is up in its image (default world z, or the link's z).
    #[serde(default = "default_up")]
    pub up: [f32; 3],
}

fn default_size() -> u32 {
    128
}
fn default_fov() -> f32 {
    60.0
}
fn default_near() -> f32 {
    0.01
}
fn default_far() -> f32 {
    10.0
}
fn default_up() -> [f32; 3] {
    [0.0, 0.0, 1.0]
}

/// The largest image side, pixels: four times the 256² that manipulation benchmarks train on.
pub const MAX_CAMERA_SIDE: u32 = 2048;
/// The farthest a camera sees, m: a tabletop is a metre or two across.
pub const MAX_CAMERA_FAR: f32 = 1000.0;

impl CameraConfig {
    /// A camera in the world at `eye`, looking at `target`, world z up, with the default image
    /// and optics.
    pub fn looking(name: &str, eye: [f32; 3], target: [f32; 3]) -> CameraConfig {
        CameraConfig {
            name: name.to_string(),
            width: default_size(),
            height: default_size(),
            fov_degrees: default_fov(),
            near: default_near(),
            far: default_far(),
            link: None,
            eye,
            target,
            up: default_up(),
        }
    }

    /// Checks its numbers; `field` names it in messages (`physics.camera[0]`).
    pub fn validate(&self, field: &str) -> Result<(), String> {
        let field = format!("{field} (`{}`)", self.name);
        if self.name.is_empty()
            || !self
                .name
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
        {
            return Err(format!(
                "{field}.name = {:?}: expected letters, digits, `_` or `-` (it names files and observation keys)",
                self.name
            ));
        }
        for (what, side) in [("width", self.width), ("height", self.height)] {
            if !(1..=MAX_CAMERA_SIDE).contains(&side) {
                return Err(format!(
                    "{field}.{what} = {side}: expected pixels in [1, {MAX_CAMERA_SIDE}]"
                ));
            }
        }
        if !(self.fov_degrees > 0.0 && self.fov_degrees < 180.0) {
            return Err(format!(
                "{field}.fov_degrees = {}: expected degrees in (0, 180)",
                self.fov_degrees
            ));
        }
        if !(self.near > 0.0 && self.near.is_finite()) {
            return Err(format!(
                "{field}.near = {}: expected a positive distance in metres",
                self.near
            ));
        }
        if !(self.far > self.near && self.far <= MAX_CAMERA_FAR) {
            return Err(format!(
                "{field}.far = {}: expected metres above near ({}) and at most {MAX_CAMERA_FAR}",
                self.far, self.near
            ));
        }
        for (what, v) in [("eye", self.eye), ("target", self.target), ("up", self.up)] {
            if let Some((i, x)) = v
                .iter()
                .enumerate()
                .find(|(_, x)| !(x.is_finite() && x.abs() <= 10.0))
            {
                return Err(format!(
                    "{field}.{what}[{i}] = {x}: expected metres in [-10, 10]"
                ));
            }
        }
        let view: [f32; 3] = std::array::from_fn(|i| self.target[i] - self.eye[i]);
        let length = norm(view);
        if length < 1e-4 {
            return Err(format!(
                "{field}.target = {:?}: expected a point away from the eye {:?}",
                self.target, self.eye
            ));
        }
        let up_length = norm(self.up);
        let cross = norm([
            view[1] * self.up[2] - view[2] * self.up[1],
            view[2] * self.up[0] - view[0] * self.up[2],
            view[0] * self.up[1] - view[1] * self.up[0],
        ]);
        if up_length < 1e-6 || cross < 1e-3 * length * up_length {
            return Err(format!(
                "{field}.up = {:?}: expected a direction not along the line of sight",
                self.up
            ));
        }
        Ok(())
    }
}

fn norm(v: [f32; 3]) -> f32 {
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
}

/// Checks every camera and that their names differ.
pub(crate) fn validate_cameras(cameras: &[CameraConfig]) -> Result<(), String> {
    for (i, camera) in cameras.iter().enumerate() {
        camera.validate(&format!("physics.camera[{i}]"))?;
        if let Some(j) = cameras[..i].iter().position(|c| c.name == camera.name) {
            return Err(format!(
                "physics.camera[{i}].name = {:?}: physics.camera[{j}] has that name already; expected names that differ",
                camera.name
            ));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn camera() -> CameraConfig {
        CameraConfig::looking("top", [0.45, 0.0, 1.0], [0.45, 0.0, 0.0])
    }

    #[test]
    fn a_camera_straight_down_with_z_up_is_refused_for_its_up() {
        let e = camera().validate("physics.camera[0]").unwrap_err();
        assert!(e.contains("up"), "{e}");
        let mut ok = camera();
        ok.up = [1.0, 0.0, 0.0];
        ok.validate("physics.camera[0]").unwrap();
    }

    #[test]
    fn bad_numbers_are_named() {
        let mut base = camera();
        base.up = [1.0, 0.0, 0.0];
        type Change = fn(&mut CameraConfig);
        let cases: [(Change, &str); 7] = [
            (|c| c.width = 0, "width = 0: expected pixels in [1, 2048]"),
            (|c| c.height = 5000, "height = 5000"),
            (
                |c| c.fov_degrees = 180.0,
                "fov_degrees = 180: expected degrees in (0, 180)",
            ),
            (|c| c.fov_degrees = 0.0, "fov_degrees = 0"),
            (
                |c| c.far = 0.005,
                "far = 0.005: expected metres above near (0.01)",
            ),
            (|c| c.target = c.eye, "target"),
            (|c| c.name = "a b".into(), "name = \"a b\""),
        ];
        for (change, expected) in cases {
            let mut c = base.clone();
            change(&mut c);
            let e = c.validate("physics.camera[0]").unwrap_err();
            assert!(e.contains(expected), "{e} (expected {expected})");
            assert!(e.starts_with("physics.camera[0]"), "{e}");
        }
    }

    #[test]
    fn names_must_differ() {
        let mut a = camera();
        a.up = [1.0, 0.0, 0.0];
        let e = validate_cameras(&[a.clone(), a]).unwrap_err();
        assert!(e.contains("physics.camera[1].name"), "{e}");
    }
}
