//! How the tabletop looks: the colours of the table, the objects, the dirt and the arm's links,
//! and which URDF shapes are drawn. The camera and the rerun recording both take them from
//! here, so that an image and the recording's 3D view agree.

use tabletop_physics::rapier_urdf::urdf_rs::{self, Geometry};
use tabletop_physics::{ArmModel, Pose, urdf_pose};

/// A dirty cell's colour (a dark muddy brown, far from the table's wood) and a clean one's
/// (near white).
pub const DIRTY_COLOR: [u8; 3] = [84, 64, 46];
pub const CLEAN_COLOR: [u8; 3] = [236, 236, 230];
pub const CUP_COLOR: [u8; 3] = [220, 235, 245];
pub const SPONGE_COLOR: [u8; 3] = [245, 205, 60];
pub const TABLE_COLOR: [u8; 3] = [186, 150, 108];
/// A link whose URDF names no colour.
pub const LINK_COLOR: [u8; 3] = [150, 150, 160];
/// What a camera sees where nothing is within its range.
pub const BACKGROUND_COLOR: [u8; 3] = [58, 64, 72];
/// A dirt square's half side, as a share of the cell's side: the table shows between cells.
pub const CELL_SQUARE: f32 = 0.47;

/// A cell's colour: the dirty colour blended towards the clean one by the wiped fraction, and
/// exactly the clean colour once the cell counts as clean.
pub fn cell_color(wiped_fraction: f32, clean: bool) -> [u8; 3] {
    if clean {
        return CLEAN_COLOR;
    }
    let t = wiped_fraction.clamp(0.0, 1.0) * 0.8;
    std::array::from_fn(|i| {
        (DIRTY_COLOR[i] as f32 + (CLEAN_COLOR[i] as f32 - DIRTY_COLOR[i] as f32) * t) as u8
    })
}

/// One shape of a link as it is drawn: its pose in the link's frame, its geometry, its colour.
#[derive(Clone, Debug)]
pub struct LinkShape<'a> {
    pub origin: Pose,
    pub geometry: &'a Geometry,
    pub color: [u8; 3],
}

/// The shapes `link` is drawn with: its visual shapes, or its collision shapes where it has
/// none; each coloured by its URDF material (given inline or by name), else [`LINK_COLOR`].
pub fn link_shapes<'a>(model: &'a ArmModel, link: &'a urdf_rs::Link) -> Vec<LinkShape<'a>> {
    if link.visual.is_empty() {
        return link
            .collision
            .iter()
            .map(|c| LinkShape {
                origin: urdf_pose(&c.origin),
                geometry: &c.geometry,
                color: LINK_COLOR,
            })
            .collect();
    }
    link.visual
        .iter()
        .map(|v| {
            let color = v
                .material
                .as_ref()
                .and_then(|m| m.color.as_ref())
                .or_else(|| {
                    let name = v.material.as_ref().map(|m| m.name.as_str())?;
                    let named = model.robot.materials.iter().find(|m| m.name == name)?;
                    named.color.as_ref()
                })
                .map_or(LINK_COLOR, |c| {
                    let [r, g, b, _] = c.rgba.0;
                    [unit_to_u8(r), unit_to_u8(g), unit_to_u8(b)]
                });
            LinkShape {
                origin: urdf_pose(&v.origin),
                geometry: &v.geometry,
                color,
            }
        })
        .collect()
}

/// A colour channel in [0, 1] as a byte (as the recording always had it: truncated).
pub fn unit_to_u8(x: f64) -> u8 {
    (x.clamp(0.0, 1.0) * 255.0) as u8
}

/// A colour to show segmentation id `id` by (black for the background; then hues a golden
/// angle apart, so that neighbouring ids differ).
pub fn segment_color(id: u16) -> [u8; 3] {
    if id == 0 {
        return [0, 0, 0];
    }
    let hue = (id as f32 * 0.618_034).fract() * 6.0;
    let x = 1.0 - (hue % 2.0 - 1.0).abs();
    let (r, g, b) = match hue as u32 {
        0 => (1.0, x, 0.0),
        1 => (x, 1.0, 0.0),
        2 => (0.0, 1.0, x),
        3 => (0.0, x, 1.0),
        4 => (x, 0.0, 1.0),
        _ => (1.0, 0.0, x),
    };
    [r, g, b].map(|c: f32| (55.0 + 200.0 * c) as u8)
}
