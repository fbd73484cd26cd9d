//! What a camera sees: the table, the cup, the sponge and the arm's links as parry shapes, each
//! with its colour and segmentation id, carried by the body it moves with. The shapes are the
//! ones the recording draws (the links' URDF visual shapes, meshes included), built once per
//! arm model and shared by every renderer of it.

use std::f32::consts::FRAC_PI_2;
use std::path::Path;

use rapier3d::geometry::{MeshConverter, SharedShape};
use rapier3d::math::{Pose, Rotation, Vector};
use rapier3d::parry::shape::{Cuboid, Cylinder};
use tabletop_physics::rapier_urdf::urdf_rs::Geometry;
use tabletop_physics::{ArmModel, Object, World};

use crate::CameraError;
use crate::look::{self, CUP_COLOR, SPONGE_COLOR, TABLE_COLOR};

/// What moves a part.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Carrier {
    /// Fixed in the world.
    Fixed,
    /// An arm link, by its place in [`World::link_poses`].
    Link(usize),
    Object(Object),
}

/// A shape whose rays are cast in closed form ([`crate::closed_form`]).
#[derive(Clone, Copy, Debug)]
pub(crate) enum Closed {
    Cylinder(Cylinder),
    Cuboid(Cuboid),
}

/// One shape: where it sits on its carrier, how it looks, what it is.
#[derive(Clone)]
pub(crate) struct Part {
    pub carrier: Carrier,
    pub local: Pose,
    pub shape: SharedShape,
    /// The shape again, when it has a closed-form cast.
    pub closed: Option<Closed>,
    pub color: [u8; 3],
    pub segment: u16,
    /// The table box, whose top face shows the dirt.
    pub table_top: bool,
}

impl Part {
    fn new(
        carrier: Carrier,
        local: Pose,
        shape: SharedShape,
        color: [u8; 3],
        segment: u16,
    ) -> Part {
        let closed = match (shape.as_cylinder(), shape.as_cuboid()) {
            (Some(c), _) => Some(Closed::Cylinder(*c)),
            (_, Some(c)) => Some(Closed::Cuboid(*c)),
            _ => None,
        };
        Part {
            carrier,
            local,
            shape,
            closed,
            color,
            segment,
            table_top: false,
        }
    }
}

/// Segmentation ids of the parts that are not links; the links follow, in the order of
/// [`World::link_poses`].
pub const BACKGROUND: u16 = 0;
pub const TABLE: u16 = 1;
pub const CUP: u16 = 2;
pub const SPONGE: u16 = 3;
const FIRST_LINK: u16 = 4;

/// Every part of a world built from one arm model.
#[derive(Clone)]
pub(crate) struct Shapes {
    pub parts: Vec<Part>,
    /// The links' names, in the order of [`World::link_poses`].
    pub links: Vec<String>,
    /// Segmentation id → name.
    pub segments: Vec<String>,
}

/// A URDF cylinder or a rapier one lies along z; parry's along y.
fn y_to_z() -> Rotation {
    Rotation::from_rotation_x(FRAC_PI_2)
}

impl Shapes {
    pub fn new(world: &World, model: &ArmModel) -> Result<Shapes, CameraError> {
        let config = world.config();
        let layout = world.layout();
        let [hx, hy] = layout.top_half_extents();
        let frame = *layout.frame();
        let table = Pose::from_parts(
            frame.translation - Vector::new(0.0, 0.0, config.table.thickness / 2.0),
            frame.rotation,
        );
        let mut parts = vec![
            Part {
                table_top: true,
                ..Part::new(
                    Carrier::Fixed,
                    table,
                    SharedShape::cuboid(hx, hy, config.table.thickness / 2.0),
                    TABLE_COLOR,
                    TABLE,
                )
            },
            Part::new(
                Carrier::Object(Object::Cup),
                Pose::from_rotation(y_to_z()),
                SharedShape::cylinder(config.cup.height / 2.0, config.cup.radius),
                CUP_COLOR,
                CUP,
            ),
            Part::new(
                Carrier::Object(Object::Sponge),
                Pose::IDENTITY,
                {
                    let [sx, sy, sz] = config.sponge.size;
                    SharedShape::cuboid(sx / 2.0, sy / 2.0, sz / 2.0)
                },
                SPONGE_COLOR,
                SPONGE,
            ),
        ];
        let mut segments: Vec<String> = ["background", "table", "cup", "sponge"]
            .map(String::from)
            .to_vec();
        let mut links = Vec::new();
        for (index, (name, _)) in world.link_poses().enumerate() {
            let segment = FIRST_LINK + index as u16;
            links.push(name.to_string());
            segments.push(name.to_string());
            let Some(link) = model.robot.links.iter().find(|l| l.name == name) else {
                continue;
            };
            for drawn in look::link_shapes(model, link) {
                for (offset, shape, color) in parry_shapes(drawn.geometry, &model.source_name)? {
                    parts.push(Part::new(
                        Carrier::Link(index),
                        drawn.origin * offset,
                        shape,
                        color.unwrap_or(drawn.color),
                        segment,
                    ));
                }
            }
        }
        Ok(Shapes {
            parts,
            links,
            segments,
        })
    }

    /// Each part's pose in the world now.
    pub fn poses_into(&self, world: &World, links: &mut Vec<Pose>, out: &mut Vec<Pose>) {
        links.clear();
        links.extend(world.link_poses().map(|(_, pose)| pose));
        debug_assert_eq!(
            links.len(),
            self.links.len(),
            "a world of another arm model"
        );
        let cup = world.object_pose(Object::Cup);
        let sponge = world.object_pose(Object::Sponge);
        out.clear();
        out.extend(self.parts.iter().map(|part| {
            let carrier = match part.carrier {
                Carrier::Fixed => Pose::IDENTITY,
                Carrier::Link(i) => links[i],
                Carrier::Object(Object::Cup) => cup,
                Carrier::Object(Object::Sponge) => sponge,
            };
            carrier * part.local
        }));
    }
}

/// A shape of a URDF geometry: its pose in the geometry's frame, the shape, and the colour its
/// mesh file's material gives, if any.
type MeshPart = (Pose, SharedShape, Option<[u8; 3]>);

/// A URDF geometry as parry shapes, each with its pose in the geometry's frame and, for a mesh
/// whose file gives one, its material's colour. A mesh file holds one shape per material.
fn parry_shapes(geometry: &Geometry, source_name: &str) -> Result<Vec<MeshPart>, CameraError> {
    let one = |pose: Pose, shape: SharedShape| Ok(vec![(pose, shape, None)]);
    match geometry {
        Geometry::Box { size } => {
            let [x, y, z] = size.0.map(|v| v as f32 / 2.0);
            one(Pose::IDENTITY, SharedShape::cuboid(x, y, z))
        }
        Geometry::Cylinder { radius, length } => one(
            Pose::from_rotation(y_to_z()),
            SharedShape::cylinder(*length as f32 / 2.0, *radius as f32),
        ),
        Geometry::Capsule { radius, length } => one(
            Pose::IDENTITY,
            SharedShape::capsule_z(*length as f32 / 2.0, *radius as f32),
        ),
        Geometry::Sphere { radius } => one(Pose::IDENTITY, SharedShape::ball(*radius as f32)),
        Geometry::Mesh { filename, scale } => {
            let scale = scale.map_or(Vector::ONE, |s| {
                Vector::new(s.0[0] as f32, s.0[1] as f32, s.0[2] as f32)
            });
            let bad = |message: String| CameraError::Mesh {
                source_name: source_name.to_string(),
                file: filename.clone(),
                message,
            };
            let loaded = rapier3d_meshloader::load_from_path(
                Path::new(filename),
                &MeshConverter::TriMesh,
                scale,
            )
            .map_err(|e| bad(e.to_string()))?;
            loaded
                .into_iter()
                .map(|shape| {
                    let shape = shape.map_err(|e| bad(e.to_string()))?;
                    let color = shape
                        .material
                        .color
                        .diffuse
                        .map(|[r, g, b, _]| [r, g, b].map(|c| look::unit_to_u8(c as f64)));
                    Ok((shape.pose, shape.shape, color))
                })
                .collect()
        }
    }
}
