//! Links fixed to their parent, folded into the parent's body before the arm enters the world.
//! In a multibody a fixed joint is rigid anyway, and every link costs each step its share of the
//! mass matrix, the forward kinematics and the solve; folded, its colliders ride on the parent's
//! body at the same place and its mass adds to the parent's, so the arm moves as before.

use std::ops::Range;

use rapier3d::prelude::*;
use rapier3d_urdf::UrdfRobot;
use rapier3d_urdf::urdf_rs::Robot;

/// A URDF link that no longer has a body of its own: the link of `UrdfRobot::links` it was
/// folded into, its frame in that link's body frame, and which of that link's colliders are its.
#[derive(Clone, Debug)]
pub(crate) struct Folded {
    pub name: String,
    pub into: usize,
    pub offset: Pose,
    pub colliders: Range<usize>,
}

/// Folds every link on a fixed joint into the link it is fixed to, children before parents'
/// folds are final; returns what was folded where. A link whose mass is not given as plain
/// mass properties (the loader always gives them) stays as it is.
pub(crate) fn fold_fixed_links(urdf: &mut UrdfRobot, robot: &Robot) -> Vec<Folded> {
    let mut folded: Vec<Folded> = Vec::new();
    while let Some(j) = urdf.joints.iter().position(|joint| {
        joint.joint.locked_axes == JointAxesMask::LOCKED_FIXED_AXES
            && additional_mass(&urdf.links[joint.link1].body).is_some()
            && additional_mass(&urdf.links[joint.link2].body).is_some()
    }) {
        let joint = urdf.joints.remove(j);
        let (parent, child) = (joint.link1, joint.link2);
        let relative =
            urdf.links[parent].body.position().inverse() * *urdf.links[child].body.position();
        let child_link = urdf.links.remove(child);
        // Indices past the removed link move down by one.
        let shift = |i: usize| if i > child { i - 1 } else { i };
        let parent = shift(parent);
        for joint in &mut urdf.joints {
            if joint.link1 == child {
                // The child's children hang from the parent now, at the same place.
                joint.link1 = parent;
                joint.joint.local_frame1 = relative * joint.joint.local_frame1;
            } else {
                joint.link1 = shift(joint.link1);
            }
            joint.link2 = shift(joint.link2);
        }
        let base = urdf.links[parent].colliders.len();
        for folds in &mut folded {
            if folds.into == child {
                folds.into = parent;
                folds.offset = relative * folds.offset;
                folds.colliders = folds.colliders.start + base..folds.colliders.end + base;
            } else {
                folds.into = shift(folds.into);
            }
        }
        let count = child_link.colliders.len();
        let target = &mut urdf.links[parent];
        for mut collider in child_link.colliders {
            // Not yet on a body: its position is the one it will have on its body.
            let local = *collider.collider.position();
            collider.collider.set_position(relative * local);
            target.colliders.push(collider);
        }
        let mass = additional_mass(&target.body).expect("checked")
            + additional_mass(&child_link.body)
                .expect("checked")
                .transform_by(&relative);
        target.body.set_additional_mass_properties(mass, false);
        folded.push(Folded {
            name: robot.links[child_link.urdf_link_index].name.clone(),
            into: parent,
            offset: relative,
            colliders: base..base + count,
        });
    }
    folded
}

/// The mass properties the loader gave `body`, if given as such.
fn additional_mass(body: &RigidBody) -> Option<MassProperties> {
    match body.mass_properties().additional_local_mprops.as_deref() {
        Some(RigidBodyAdditionalMassProps::MassProps(m)) => Some(*m),
        None => Some(MassProperties::default()),
        Some(_) => None,
    }
}
