//! A suction tool mounted on any link of any URDF (`[physics.arm.tool]`), and where it sits when
//! the scene does not say: far enough out along its axis that, with the tool point on the table,
//! the flange's own shapes (a hand, its fingers) stay clear above an object standing on a
//! neighbouring cell.

use rapier3d::math::{Real, Vector};
use rapier3d::prelude::MeshConverter;
use rapier3d_urdf::urdf_rs::{self, Geometry, JointType};

use crate::arm::urdf_pose;
use crate::arm_config::{TOOL_PAD_LINK, TOOL_POINT_LINK, ToolConfig};
use crate::arm_model::ArmModel;
use crate::error::PhysicsError;

/// Clearance kept between the flange's shapes and the top of a standing object, m.
const CLEARANCE: Real = 0.02;

impl ArmModel {
    /// Adds a suction tool to the description: a pad link (a solid cylinder) on a fixed joint
    /// from `tool.flange`, and the tool point at its far face — so a stock URDF, which has
    /// neither, serves the primitives unmodified on disk.
    pub fn mount_tool(&mut self, tool: &ToolConfig, standing: Real) -> Result<(), PhysicsError> {
        self.check_link("physics.arm.tool.flange", &tool.flange)?;
        let offset = match tool.offset {
            Some(offset) => offset,
            None => self.worked_out_offset(tool, standing)?,
        };
        if let Some(taken) = [TOOL_PAD_LINK, TOOL_POINT_LINK]
            .into_iter()
            .find(|name| self.robot.links.iter().any(|l| l.name == *name))
        {
            return Err(PhysicsError::Urdf {
                source_name: self.source_name.clone(),
                message: format!(
                    "it already has a link `{taken}`: physics.arm.tool mounts one of that name"
                ),
            });
        }
        let (r, len, m) = (
            tool.pad_radius as f64,
            tool.pad_length as f64,
            tool.pad_mass as f64,
        );
        let along = |z: f64| urdf_rs::Pose {
            xyz: urdf_rs::Vec3([0.0, 0.0, z]),
            rpy: urdf_rs::Vec3([0.0; 3]),
        };
        let cylinder = urdf_rs::Geometry::Cylinder {
            radius: r,
            length: len,
        };
        let side = m * (3.0 * r * r + len * len) / 12.0;
        self.robot.links.push(urdf_rs::Link {
            name: TOOL_PAD_LINK.into(),
            inertial: urdf_rs::Inertial {
                origin: along(len / 2.0),
                mass: urdf_rs::Mass { value: m },
                inertia: urdf_rs::Inertia {
                    ixx: side,
                    iyy: side,
                    izz: m * r * r / 2.0,
                    ..Default::default()
                },
            },
            visual: vec![urdf_rs::Visual {
                origin: along(len / 2.0),
                geometry: cylinder.clone(),
                ..Default::default()
            }],
            collision: vec![urdf_rs::Collision {
                origin: along(len / 2.0),
                geometry: cylinder,
                ..Default::default()
            }],
        });
        self.robot.links.push(urdf_rs::Link {
            name: TOOL_POINT_LINK.into(),
            inertial: Default::default(),
            visual: Vec::new(),
            collision: Vec::new(),
        });
        let fixed = |name: &str, parent: &str, child: &str, origin: urdf_rs::Pose| urdf_rs::Joint {
            name: name.into(),
            joint_type: JointType::Fixed,
            origin,
            parent: urdf_rs::LinkName {
                link: parent.into(),
            },
            child: urdf_rs::LinkName { link: child.into() },
            axis: urdf_rs::Axis {
                xyz: urdf_rs::Vec3([0.0, 0.0, 1.0]),
            },
            limit: Default::default(),
            calibration: None,
            dynamics: None,
            mimic: None,
            safety_controller: None,
        };
        let [x, y, z] = offset.map(f64::from);
        let rpy = tool.rpy.map(f64::from);
        self.robot.joints.push(fixed(
            "tabletop_suction_pad_joint",
            &tool.flange,
            TOOL_PAD_LINK,
            urdf_rs::Pose {
                xyz: urdf_rs::Vec3([x, y, z]),
                rpy: urdf_rs::Vec3(rpy),
            },
        ));
        self.robot.joints.push(fixed(
            "tabletop_tool_point_joint",
            TOOL_PAD_LINK,
            TOOL_POINT_LINK,
            along(len),
        ));
        Ok(())
    }

    /// The pad's offset from `tool.flange` along the pad's axis, for objects standing up to
    /// `standing` metres: the furthest any collision shape of the flange or of the links below it
    /// (at their zero joints) reaches along the axis, plus `standing` and [`CLEARANCE`], less
    /// the pad's length, and never behind the flange.
    pub(crate) fn worked_out_offset(
        &self,
        tool: &ToolConfig,
        standing: Real,
    ) -> Result<[Real; 3], PhysicsError> {
        let [roll, pitch, yaw] = tool.rpy;
        let pad = urdf_pose(&urdf_rs::Pose {
            xyz: urdf_rs::Vec3([0.0; 3]),
            rpy: urdf_rs::Vec3([roll as f64, pitch as f64, yaw as f64]),
        });
        let axis = pad.rotation * Vector::Z;
        // The flange and everything hanging from it, each with its pose in the flange's frame.
        let mut subtree = vec![(tool.flange.clone(), rapier3d::math::Pose::IDENTITY)];
        let mut i = 0;
        while i < subtree.len() {
            let (parent, at) = subtree[i].clone();
            for joint in self.robot.joints.iter().filter(|j| j.parent.link == parent) {
                subtree.push((joint.child.link.clone(), at * urdf_pose(&joint.origin)));
            }
            i += 1;
        }
        let mut reach: Real = 0.0;
        for (name, at) in &subtree {
            let Some(link) = self.robot.links.iter().find(|l| l.name == *name) else {
                continue;
            };
            for collision in &link.collision {
                let frame = *at * urdf_pose(&collision.origin);
                for corner in self.corners(&collision.geometry, &link.name)? {
                    reach = reach.max((frame * corner).dot(axis));
                }
            }
        }
        let along = (reach + standing + CLEARANCE - tool.pad_length).max(0.0);
        Ok((axis * along).into())
    }

    /// The corners of a box bounding `geometry` in its own frame.
    fn corners(&self, geometry: &Geometry, link: &str) -> Result<Vec<Vector>, PhysicsError> {
        let (low, high) = match geometry {
            Geometry::Box { size } => {
                let h = Vector::new(size[0] as Real, size[1] as Real, size[2] as Real) / 2.0;
                (-h, h)
            }
            Geometry::Cylinder { radius, length } | Geometry::Capsule { radius, length } => {
                let cap = if matches!(geometry, Geometry::Capsule { .. }) {
                    *radius
                } else {
                    0.0
                };
                let h = Vector::new(
                    *radius as Real,
                    *radius as Real,
                    (length / 2.0 + cap) as Real,
                );
                (-h, h)
            }
            Geometry::Sphere { radius } => {
                let h = Vector::splat(*radius as Real);
                (-h, h)
            }
            Geometry::Mesh { filename, scale } => {
                let scale = scale.map_or(Vector::ONE, |s| {
                    Vector::new(s[0] as Real, s[1] as Real, s[2] as Real)
                });
                let bad = |message: String| PhysicsError::Urdf {
                    source_name: self.source_name.clone(),
                    message: format!("link `{link}`: mesh `{filename}` {message}"),
                };
                let shapes = rapier3d_meshloader::load_from_path(
                    filename,
                    &MeshConverter::ConvexHull,
                    scale,
                )
                .map_err(|e| bad(format!("cannot be loaded ({e})")))?;
                let (mut low, mut high) = (Vector::splat(Real::MAX), Vector::splat(Real::MIN));
                for shape in shapes {
                    let shape = shape.map_err(|e| bad(format!("cannot be converted ({e})")))?;
                    let aabb = shape.shape.compute_aabb(&shape.pose);
                    low = low.min(aabb.mins);
                    high = high.max(aabb.maxs);
                }
                if low.x > high.x {
                    return Ok(Vec::new());
                }
                (low, high)
            }
        };
        Ok((0..8)
            .map(|k| {
                Vector::new(
                    if k & 1 == 0 { low.x } else { high.x },
                    if k & 2 == 0 { low.y } else { high.y },
                    if k & 4 == 0 { low.z } else { high.z },
                )
            })
            .collect())
    }
}
