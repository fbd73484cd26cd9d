//! Arm colliders that can never touch anything. Everything an arm collider can meet — the
//! table, the objects standing on it or falling from it, the floor under it — lies in one box:
//! the table's footprint grown by an object's size, from the floor up to the tallest object
//! above the top. A link that only the first joint moves (the shoulder turning on the fixed
//! base) sweeps a circle of poses; when its colliders' bounding spheres stay clear of that box
//! at every pose, they are left out of the world: each moving collider costs its bounding box
//! every step (a cylinder's by six support-point queries), and these could only ever cost that.

use rapier3d::math::{Pose, Real, Rotation, Vector};
use rapier3d_urdf::urdf_rs::{self, Geometry, JointType, Robot};

use crate::arm::urdf_pose;

use crate::config::PhysicsConfig;
use crate::layout::TableLayout;

/// Poses sampled around the first joint's range; the clearance asked for covers what lies
/// between two samples.
const SAMPLES: usize = 720;
/// How far clear of the box a collider must stay: rapier's contact prediction distance and
/// then some.
const MARGIN: Real = 0.05;

/// The URDF links whose colliders can never touch anything (see the module's comment), for an
/// arm whose root stands at `base` in a world with `layout` and `config`'s objects.
pub(crate) fn untouchable_links(
    robot: &Robot,
    base: Pose,
    layout: &TableLayout,
    config: &PhysicsConfig,
    floor_top: Real,
) -> Vec<String> {
    let children: std::collections::HashSet<&str> =
        robot.joints.iter().map(|j| j.child.link.as_str()).collect();
    let Some(root) = robot
        .links
        .iter()
        .find(|l| !children.contains(l.name.as_str()))
    else {
        return Vec::new();
    };
    let reach = config.cup.height.max(config.sponge.size[2]);
    let grow = config
        .cup
        .radius
        .max(config.sponge.size[0].max(config.sponge.size[1]))
        * 2.0;
    let [hx, hy] = layout.top_half_extents();
    // The box in the table's frame: x and y about the grid's centre, z from the top.
    let (half_x, half_y) = (hx + grow, hy + grow);
    let (low, high) = (floor_top - layout.top_height(), reach);
    let frame = *layout.frame();
    let clear = |point: Vector, radius: Real| {
        let p = frame.inverse_transform_point(point);
        let dx = (p.x.abs() - half_x).max(0.0);
        let dy = (p.y.abs() - half_y).max(0.0);
        let dz = (low - p.z).max(p.z - high).max(0.0);
        (dx * dx + dy * dy + dz * dz).sqrt() > radius + MARGIN
    };
    let mut untouchable = Vec::new();
    for joint in robot.joints.iter().filter(|j| j.parent.link == root.name) {
        let (lower, upper) = match joint.joint_type {
            JointType::Revolute => (joint.limit.lower as Real, joint.limit.upper as Real),
            JointType::Continuous => (-std::f32::consts::PI, std::f32::consts::PI),
            _ => continue,
        };
        let Some(link) = robot.links.iter().find(|l| l.name == joint.child.link) else {
            continue;
        };
        let Some(spheres) = bounding_spheres(link) else {
            continue;
        };
        if spheres.is_empty() {
            continue;
        }
        let [ax, ay, az] = joint.axis.xyz.0.map(|v| v as Real);
        let Some(axis) = Vector::new(ax, ay, az).try_normalize() else {
            continue;
        };
        // A full turn at most: beyond it the poses repeat.
        let span = (upper - lower).min(std::f32::consts::TAU);
        // Between two samples a point moves along its circle by at most its distance from the
        // axis times the step: the spheres are grown by that.
        let step = span / SAMPLES as Real;
        let origin = base * urdf_pose(&joint.origin);
        let all_clear = (0..=SAMPLES).all(|k| {
            let q = lower + step * k as Real;
            let pose = origin * Pose::from_parts(Vector::ZERO, Rotation::from_axis_angle(axis, q));
            spheres.iter().all(|&(centre, radius)| {
                let lever = (centre - axis * centre.dot(axis)).length();
                clear(pose * centre, radius + lever * step)
            })
        });
        if all_clear {
            untouchable.push(link.name.clone());
        }
    }
    untouchable
}

/// Each collision element's bounding sphere (centre in the link's frame, radius); `None` when
/// one has no simple bound (a mesh).
fn bounding_spheres(link: &urdf_rs::Link) -> Option<Vec<(Vector, Real)>> {
    link.collision
        .iter()
        .map(|c| {
            let [x, y, z] = c.origin.xyz.0.map(|v| v as Real);
            let radius = match &c.geometry {
                Geometry::Box { size } => {
                    let [a, b, d] = size.0.map(|v| v as Real);
                    (a * a + b * b + d * d).sqrt() / 2.0
                }
                Geometry::Cylinder { radius, length } => {
                    ((radius * radius) + (length * length) / 4.0).sqrt() as Real
                }
                Geometry::Capsule { radius, length } => (radius + length / 2.0) as Real,
                Geometry::Sphere { radius } => *radius as Real,
                Geometry::Mesh { .. } => return None,
            };
            Some((Vector::new(x, y, z), radius))
        })
        .collect()
}
