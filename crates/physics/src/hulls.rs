//! The convex hulls of a URDF's collision meshes, worked out once per model. A world is built at
//! every reset, and rapier3d-urdf reads each mesh file again and hulls it (and meshes a visual
//! triangle mesh nobody here reads): for the Panda that was a third of its primitives' time.
//!
//! The loader is handed the URDF with each cached mesh as an empty box, which it skips, and the
//! cached hulls are put back as colliders at the same places in each link's list, built the way
//! the loader builds them: the same shapes, poses and blueprint, so the world is the same to the
//! bit.

use std::collections::HashMap;
use std::sync::Arc;

use rapier3d::math::{Pose, Real, Vector};
use rapier3d::prelude::*;
use rapier3d_urdf::urdf_rs::{self, Geometry, Robot};
use rapier3d_urdf::{UrdfCollider, UrdfRobot};

use crate::arm::urdf_pose;

/// A mesh file and the scale its vertices are hulled at (the bits of each factor).
type HullKey = (String, [u32; 3]);

/// Each collision mesh's pieces (shape and pose in the mesh's frame), as rapier's mesh loader
/// returns them with [`MeshConverter::ConvexHull`].
#[derive(Clone, Debug, Default)]
pub(crate) struct MeshHulls(Arc<HashMap<HullKey, Vec<(SharedShape, Pose)>>>);

/// The scale rapier3d-urdf hulls a mesh at: its own `scale` times the loader's.
fn mesh_scale(scale: &Option<urdf_rs::Vec3>, loader_scale: Real) -> Vector {
    scale
        .map(|s| Vector::new(s[0] as Real, s[1] as Real, s[2] as Real))
        .unwrap_or_else(|| Vector::splat(1.0))
        * loader_scale
}

fn key(filename: &str, scale: Vector) -> HullKey {
    (
        filename.to_string(),
        [scale.x.to_bits(), scale.y.to_bits(), scale.z.to_bits()],
    )
}

/// The stand-in the loader skips without a collider ("a zero-sized box is the sanitizer's
/// stand-in for an empty `<geometry/>`").
fn skipped() -> Geometry {
    Geometry::Box {
        size: urdf_rs::Vec3([0.0; 3]),
    }
}

fn is_skipped(geometry: &Geometry) -> bool {
    matches!(geometry, Geometry::Box { size } if size.0 == [0.0; 3])
}

impl MeshHulls {
    /// Hulls the collision mesh in `filename` (a path the loader will read as it is) at its
    /// `scale`, unless done already.
    pub(crate) fn add(
        &mut self,
        filename: &str,
        scale: &Option<urdf_rs::Vec3>,
    ) -> Result<(), rapier3d_meshloader::MeshLoaderError> {
        let scale = mesh_scale(scale, 1.0);
        let key = key(filename, scale);
        if self.0.contains_key(&key) {
            return Ok(());
        }
        let pieces =
            rapier3d_meshloader::load_from_path(filename, &MeshConverter::ConvexHull, scale)?;
        // The loader keeps the pieces that convert and drops the others.
        let pieces = pieces
            .into_iter()
            .filter_map(Result::ok)
            .map(|loaded| (loaded.shape, loaded.pose))
            .collect();
        Arc::make_mut(&mut self.0).insert(key, pieces);
        Ok(())
    }

    fn pieces(&self, geometry: &Geometry, loader_scale: Real) -> Option<&[(SharedShape, Pose)]> {
        let Geometry::Mesh { filename, scale } = geometry else {
            return None;
        };
        self.0
            .get(&key(filename, mesh_scale(scale, loader_scale)))
            .map(Vec::as_slice)
    }

    /// `robot` with each collision mesh that has a hull here replaced by what the loader skips.
    pub(crate) fn stand_in(&self, robot: &Robot, loader_scale: Real) -> Robot {
        let mut robot = robot.clone();
        for link in &mut robot.links {
            for collision in &mut link.collision {
                if self.pieces(&collision.geometry, loader_scale).is_some() {
                    collision.geometry = skipped();
                }
            }
        }
        robot
    }

    /// Puts the hulls that [`MeshHulls::stand_in`] took out back into `urdf`, loaded from it, as
    /// colliders in each link's list where the loader would have made them.
    pub(crate) fn restore(
        &self,
        urdf: &mut UrdfRobot,
        robot: &Robot,
        loader_scale: Real,
        blueprint: &ColliderBuilder,
    ) {
        for link in &mut urdf.links {
            let source = &robot.links[link.urdf_link_index];
            let mut made = std::mem::take(&mut link.colliders).into_iter();
            for collision in &source.collision {
                let Some(pieces) = self.pieces(&collision.geometry, loader_scale) else {
                    // The loader made one collider of any other shape but the empty box.
                    if !is_skipped(&collision.geometry) {
                        link.colliders.extend(made.next());
                    }
                    continue;
                };
                let mut local_pose = urdf_pose(&collision.origin);
                local_pose.translation *= loader_scale;
                for (shape, pose) in pieces {
                    let mut builder = blueprint.clone();
                    builder.shape = shape.clone();
                    link.colliders.push(UrdfCollider {
                        collider: builder.position(local_pose * *pose).build(),
                        visual: None,
                    });
                }
            }
            // Any the visual shapes gave, after the collision shapes', as the loader orders them.
            link.colliders.extend(made);
        }
    }
}

#[cfg(test)]
mod tests {
    use std::path::Path;

    use rapier3d_urdf::UrdfLoaderOptions;

    use super::*;
    use crate::arm_model::ArmModel;

    fn points(collider: &Collider) -> Vec<[u32; 3]> {
        let poly = collider
            .shape()
            .as_convex_polyhedron()
            .expect("a mesh collides as its hull");
        poly.points()
            .iter()
            .map(|p| [p.x.to_bits(), p.y.to_bits(), p.z.to_bits()])
            .collect()
    }

    /// The Panda's colliders from the cached hulls are the loader's own: the same shapes at the
    /// same poses, in the same order.
    #[test]
    fn cached_hulls_make_the_colliders_the_loader_makes() {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../urdf/franka_panda/panda.urdf");
        let model = ArmModel::from_file(&path).expect("the Panda loads");
        let options = || UrdfLoaderOptions {
            mesh_converter: Some(MeshConverter::ConvexHull),
            collider_blueprint: ColliderBuilder::default().density(0.0).friction(0.8),
            ..Default::default()
        };
        let loaded = UrdfRobot::from_robot(&model.robot, options(), &model.mesh_dir);
        let robot = model.hulls.stand_in(&model.robot, 1.0);
        let mut cached = UrdfRobot::from_robot(&robot, options(), &model.mesh_dir);
        model.hulls.restore(
            &mut cached,
            &model.robot,
            1.0,
            &options().collider_blueprint,
        );
        assert_eq!(loaded.links.len(), cached.links.len());
        let mut meshes = 0;
        for (a, b) in loaded.links.iter().zip(&cached.links) {
            assert_eq!(a.colliders.len(), b.colliders.len());
            for (a, b) in a.colliders.iter().zip(&b.colliders) {
                let (a, b) = (&a.collider, &b.collider);
                assert_eq!(a.position(), b.position());
                assert_eq!(points(a), points(b));
                assert_eq!(a.friction(), b.friction());
                meshes += 1;
            }
        }
        // Every link but the two fingers' pads and the hand's frames has its mesh.
        assert!(meshes >= 9, "{meshes} mesh colliders");
    }

    /// rapier (as vendored) finds a hull's AABB four vertices at a time; it is parry's, for the
    /// Panda's links in every pose tried, on this workspace's glam.
    #[test]
    fn a_hulls_aabb_is_parrys() {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../urdf/franka_panda/panda.urdf");
        let model = ArmModel::from_file(&path).expect("the Panda loads");
        let mut tried = 0;
        for pieces in model.hulls.0.values() {
            for (shape, _) in pieces {
                for i in 0..500 {
                    let t = i as Real * 0.37;
                    let pose = Pose::from_parts(
                        Vector::new(t.sin(), 0.3 * t.cos(), 0.5),
                        rapier3d::math::Rotation::from_scaled_axis(
                            Vector::new(t.cos(), (0.5 * t).sin(), 0.2 * t) * 1.3,
                        ),
                    );
                    let collider = ColliderBuilder::new(shape.clone()).position(pose).build();
                    assert_eq!(
                        collider.compute_aabb(),
                        shape.compute_aabb(&pose),
                        "{pose:?}"
                    );
                    tried += 1;
                }
            }
        }
        assert!(tried >= 4000, "{tried} poses");
    }
}
