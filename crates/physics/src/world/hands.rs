//! The world's hands: building a state (objects placed, the arm posed, dirt set), the arm's
//! motors and the suction grasp.

use rapier3d::math::{Pose, Real, Rotation, Vector};
use rapier3d::prelude::*;

use super::{Grasp, World, object_groups};
use crate::world::Object;

impl World {
    // --- Building a state -----------------------------------------------------------------

    /// Stands `object` upright and at rest on the centre of `cell` (releasing it if held).
    pub fn place_on_cell(&mut self, object: Object, cell: usize) {
        self.place_at(object, cell, [0.0; 2], 0.0);
    }

    /// Stands `object` upright and at rest on `cell`, its centre `offset` from the cell's
    /// along the grid's x and y (m), turned `yaw` (rad) about the vertical.
    pub fn place_at(&mut self, object: Object, cell: usize, offset: [Real; 2], yaw: Real) {
        if self.held() == Some(object) {
            self.suction_off();
        }
        let half_height = self.body(object).half_height;
        let frame = self.layout.frame().rotation;
        let pose = Pose::from_parts(
            self.layout.cell_center(cell) + frame * Vector::new(offset[0], offset[1], half_height),
            frame * Rotation::from_rotation_z(yaw),
        );
        self.set_at_rest(object, pose);
    }

    fn set_at_rest(&mut self, object: Object, pose: Pose) {
        let handle = self.body(object).body;
        let body = &mut self.physics.bodies[handle];
        body.set_position(pose, true);
        body.set_linvel(Vector::ZERO, true);
        body.set_angvel(Vector::ZERO, true);
    }

    /// Puts the arm at `positions` (rad), at rest, its motors holding there.
    pub fn set_arm_positions(&mut self, positions: &[Real]) {
        self.arm.set_positions(
            &mut self.physics.bodies,
            &mut self.physics.multibody_joints,
            positions,
        );
        if let Some(grasp) = self.grasp {
            // A held object comes along, touching the pad.
            let pose = self.held_pose(grasp.object);
            self.set_at_rest(grasp.object, pose);
        }
    }

    /// Where `object` sits when the suction holds it: its top centred on the tool point.
    fn held_pose(&self, object: Object) -> Pose {
        let tool = self.tool_pose();
        let down = tool.rotation * Vector::Z;
        Pose::from_parts(
            tool.translation + down * self.body(object).half_height,
            tool.rotation * Rotation::from_rotation_x(std::f32::consts::PI),
        )
    }

    /// Puts `object` under the tool, touching the pad, and holds it there by suction.
    pub fn attach(&mut self, object: Object) {
        if let Some(grasp) = self.grasp {
            if grasp.object == object {
                return;
            }
            self.suction_off();
        }
        let pose = self.held_pose(object);
        self.set_at_rest(object, pose);
        self.grip(object);
    }

    /// Marks `cell` all dirty or all clean.
    pub fn set_dirty(&mut self, cell: usize, dirty: bool) {
        self.dirt.set_dirty(cell, dirty);
    }

    // --- The arm ----------------------------------------------------------------------------

    /// Drives the joints towards `targets`, rad (clamped to their limits).
    pub fn set_joint_targets(&mut self, targets: &[Real]) {
        self.arm
            .set_targets(&mut self.physics.multibody_joints, targets);
    }

    /// Joint angles, rad.
    pub fn joint_positions(&self) -> Vec<Real> {
        self.arm.positions(&self.physics.multibody_joints)
    }

    /// The tool frame: at the tool point, z out of the suction cup's face.
    pub fn tool_pose(&self) -> Pose {
        self.arm.tool_pose(&self.physics.bodies)
    }

    pub fn tool_velocity(&self) -> Vector {
        self.arm.tool_velocity(&self.physics.bodies)
    }

    // --- Suction ----------------------------------------------------------------------------

    /// What the suction holds.
    pub fn held(&self) -> Option<Object> {
        self.grasp.map(|g| g.object)
    }

    /// Switches suction on: attaches the object whose top the tool point touches (within the
    /// tolerance), by a fixed joint at their current relative pose. Nothing is moved.
    pub fn suction_on(&mut self) -> Option<Object> {
        if let Some(grasp) = self.grasp {
            return Some(grasp.object);
        }
        let tool = self.tool_pose().translation;
        let touched = Object::ALL
            .into_iter()
            .find(|&object| self.touches_top(object, tool))?;
        self.grip(touched);
        Some(touched)
    }

    /// Whether `point` is within the suction tolerance of `object`'s top face.
    fn touches_top(&self, object: Object, point: Vector) -> bool {
        let body = self.body(object);
        let collider = &self.physics.colliders[body.collider];
        let projection = collider
            .shape()
            .project_point(collider.position(), point, false);
        let distance = (projection.point - point).length();
        let object_pose = self.physics.bodies[body.body].position();
        let local = object_pose.inverse_transform_point(projection.point);
        distance <= self.config.suction.tolerance && local.z > body.half_height - 1e-3
    }

    fn grip(&mut self, object: Object) {
        let body = *self.body(object);
        let pad = self.arm.suction_body;
        let relative = self.physics.bodies[pad].position().inverse()
            * *self.physics.bodies[body.body].position();
        let joint = FixedJointBuilder::new()
            .local_frame1(relative)
            .local_frame2(Pose::IDENTITY)
            .contacts_enabled(false);
        let joint = self
            .physics
            .impulse_joints
            .insert(pad, body.body, joint, true);
        self.physics.colliders[body.collider].set_collision_groups(object_groups(true));
        self.grasp = Some(Grasp { object, joint });
    }

    /// The contact force on the held object over the last step, N, from everything it touches:
    /// what a wrist force sensor would feel when the held object is pushed against something.
    pub fn held_contact_force(&self) -> Option<Real> {
        let grasp = self.grasp?;
        let collider = self.body(grasp.object).collider;
        let impulse: Real = self
            .physics
            .narrow_phase
            .contact_pairs_with(collider)
            .map(|pair| pair.total_impulse_magnitude())
            .sum();
        Some(impulse / self.config.time_step)
    }

    /// Switches suction off: the held object, if any, is released where it is.
    pub fn suction_off(&mut self) {
        if let Some(grasp) = self.grasp.take() {
            self.physics.impulse_joints.remove(grasp.joint, true);
            let body = *self.body(grasp.object);
            self.physics.colliders[body.collider].set_collision_groups(object_groups(false));
            self.physics.bodies[body.body].wake_up(true);
        }
    }
}
