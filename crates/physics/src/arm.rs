//! The arm: a URDF loaded with rapier3d-urdf as a multibody with a fixed base, each joint driven
//! by a position motor with a force limit.

use std::collections::HashSet;

use rapier3d::math::{Pose, Real, Rotation, Vector};
use rapier3d::prelude::*;
use rapier3d_urdf::urdf_rs::{self, JointType};
use rapier3d_urdf::{UrdfLoaderOptions, UrdfMultibodyOptions, UrdfRobot};

use crate::arm_config::ArmConfig;
use crate::arm_model::ArmModel;
use crate::config::Coriolis;
use crate::error::PhysicsError;

/// One driven joint.
#[derive(Clone, Debug)]
pub struct ArmJoint {
    pub name: String,
    /// Lower and upper limit, rad.
    pub limits: [Real; 2],
    pub max_force: Real,
    handle: MultibodyJointHandle,
}

/// The arm in a world.
#[derive(Clone, Debug)]
pub struct Arm {
    pub joints: Vec<ArmJoint>,
    /// Every link with a body: (URDF link name, body).
    pub links: Vec<(String, RigidBodyHandle)>,
    /// Every link folded into another's body: (URDF link name, body, its frame in the body's).
    pub folded_links: Vec<(String, RigidBodyHandle, Pose)>,
    /// Every collider of the arm and the URDF link it came from.
    pub collider_links: Vec<(ColliderHandle, String)>,
    /// The body the tool point is fixed to, and the tool frame in that body's frame.
    tool_body: RigidBodyHandle,
    tool_offset: Pose,
    /// The collider that touches a grasped object.
    pub suction_collider: ColliderHandle,
    pub suction_body: RigidBodyHandle,
    stiffness: Real,
    damping: Real,
    targets: Vec<Real>,
}

/// Where `config` stands the arm's root link in the world.
pub(crate) fn base_pose(config: &ArmConfig) -> Pose {
    let [x, y, z] = config.base_position;
    let [roll, pitch, yaw] = config.base_rpy;
    Pose::from_parts(
        Vector::new(x, y, z),
        Rotation::from_euler(glam_euler(), yaw, pitch, roll),
    )
}

/// A URDF pose (xyz, fixed-axis roll-pitch-yaw) as a rapier pose.
pub fn urdf_pose(pose: &urdf_rs::Pose) -> Pose {
    let [x, y, z] = pose.xyz.0;
    let [roll, pitch, yaw] = pose.rpy.0;
    Pose::from_parts(
        Vector::new(x as Real, y as Real, z as Real),
        Rotation::from_euler(glam_euler(), yaw as Real, pitch as Real, roll as Real),
    )
}

fn glam_euler() -> rapier3d::glamx::EulerRot {
    // URDF's rpy: R = Rz(yaw) · Ry(pitch) · Rx(roll).
    rapier3d::glamx::EulerRot::ZYX
}

impl Arm {
    /// Loads `model` into the sets with its base at `config.base_position`/`base_rpy`.
    pub(crate) fn insert(
        model: &ArmModel,
        config: &ArmConfig,
        bodies: &mut RigidBodySet,
        colliders: &mut ColliderSet,
        multibody_joints: &mut MultibodyJointSet,
        collider_blueprint: ColliderBuilder,
    ) -> Result<Arm, PhysicsError> {
        model.check_link("physics.arm.tool_link", &config.tool_link)?;
        model.check_link("physics.arm.suction_link", &config.suction_link)?;
        let base = base_pose(config);
        let options = UrdfLoaderOptions {
            make_roots_fixed: true,
            // Meshes collide as their convex hulls: robust and cheap.
            mesh_converter: Some(MeshConverter::ConvexHull),
            // A sleeping multibody ignores new motor targets: links never sleep.
            rigid_body_blueprint: RigidBodyBuilder::dynamic().can_sleep(false),
            collider_blueprint,
            shift: base,
            ..Default::default()
        };
        let (scale, blueprint) = (options.scale, options.collider_blueprint.clone());
        let robot = model.hulls.stand_in(&model.robot, scale);
        let mut urdf = UrdfRobot::from_robot(&robot, options, &model.mesh_dir);
        model
            .hulls
            .restore(&mut urdf, &model.robot, scale, &blueprint);
        let folded = crate::fold::fold_fixed_links(&mut urdf, &model.robot);
        let link_names: Vec<String> = urdf
            .links
            .iter()
            .map(|l| model.robot.links[l.urdf_link_index].name.clone())
            .collect();
        let joint_sources: Vec<usize> = urdf.joints.iter().map(|j| j.urdf_joint_index).collect();
        let handles = urdf.insert_using_multibody_joints(
            bodies,
            colliders,
            multibody_joints,
            UrdfMultibodyOptions::DISABLE_SELF_CONTACTS,
        );
        let links: Vec<(String, RigidBodyHandle)> = link_names
            .iter()
            .cloned()
            .zip(handles.links.iter().map(|l| l.body))
            .collect();
        // Each collider by the URDF link it came from: a folded link's ride on another's body.
        let mut collider_links: Vec<(ColliderHandle, String)> = Vec::new();
        for (name, link) in link_names.iter().zip(&handles.links) {
            for (i, collider) in link.colliders.iter().enumerate() {
                let owner = folded
                    .iter()
                    .find(|f| handles.links[f.into].body == link.body && f.colliders.contains(&i))
                    .map_or(name, |f| &f.name);
                collider_links.push((collider.handle, owner.clone()));
            }
        }
        let folded_links: Vec<(String, RigidBodyHandle, Pose)> = folded
            .iter()
            .map(|f| (f.name.clone(), handles.links[f.into].body, f.offset))
            .collect();

        let mut joints = Vec::new();
        for (source, handle) in joint_sources.iter().zip(&handles.joints) {
            let urdf_joint = &model.robot.joints[*source];
            if !matches!(
                urdf_joint.joint_type,
                JointType::Revolute | JointType::Continuous
            ) {
                continue;
            }
            let Some(handle) = handle.joint else { continue };
            let limits = match urdf_joint.joint_type {
                JointType::Revolute => [
                    urdf_joint.limit.lower as Real,
                    urdf_joint.limit.upper as Real,
                ],
                _ => [-Real::MAX, Real::MAX],
            };
            let effort = urdf_joint.limit.effort as Real;
            joints.push(ArmJoint {
                name: urdf_joint.name.clone(),
                limits,
                max_force: if effort > 0.0 {
                    effort
                } else {
                    config.default_max_force
                },
                handle,
            });
        }
        if joints.is_empty() {
            return Err(PhysicsError::Urdf {
                source_name: model.source_name.clone(),
                message: "it has no revolute joints to drive".into(),
            });
        }

        let (tool_body, tool_offset) =
            Self::frame_on_body(model, &config.tool_link, &link_names, &links)?;
        let (suction_body, _) =
            Self::frame_on_body(model, &config.suction_link, &link_names, &links)?;
        let suction_collider = collider_links
            .iter()
            .find(|(_, owner)| *owner == config.suction_link)
            .map(|(handle, _)| *handle)
            // An empty frame link: its body's first collider, as the loader squeezed it out.
            .or_else(|| bodies[suction_body].colliders().first().copied())
            .ok_or_else(|| PhysicsError::Urdf {
                source_name: model.source_name.clone(),
                message: format!(
                    "the suction link `{}` (physics.arm.suction_link) has no collision shape",
                    config.suction_link
                ),
            })?;
        for (field, len) in [
            ("ready_pose", config.ready_pose.len()),
            ("posture", config.posture.len()),
        ] {
            // Empty: not given, to be worked out (the arm starts at zero until then).
            if len != 0 && len != joints.len() {
                return Err(PhysicsError::Urdf {
                    source_name: model.source_name.clone(),
                    message: format!(
                        "physics.arm.{field} has {len} values, but the arm has {} driven joints ({}): give one per joint",
                        joints.len(),
                        joints
                            .iter()
                            .map(|j| j.name.as_str())
                            .collect::<Vec<_>>()
                            .join(", ")
                    ),
                });
            }
        }
        let mut arm = Arm {
            targets: vec![0.0; joints.len()],
            joints,
            links,
            folded_links,
            collider_links,
            tool_body,
            tool_offset,
            suction_collider,
            suction_body,
            stiffness: config.motor_stiffness,
            damping: config.motor_damping,
        };
        arm.set_targets(multibody_joints, &vec![0.0; arm.joints.len()]);
        Ok(arm)
    }

    /// The body a URDF link is on and the link's frame in that body's frame: a link that the
    /// loader squeezed out (an empty frame on a fixed joint, like `tcp`) sits on its parent.
    fn frame_on_body(
        model: &ArmModel,
        link: &str,
        link_names: &[String],
        links: &[(String, RigidBodyHandle)],
    ) -> Result<(RigidBodyHandle, Pose), PhysicsError> {
        let kept: HashSet<&str> = link_names.iter().map(String::as_str).collect();
        let mut offset = Pose::IDENTITY;
        let mut current = link.to_string();
        while !kept.contains(current.as_str()) {
            let joint = model
                .robot
                .joints
                .iter()
                .find(|j| j.child.link == current && j.joint_type == JointType::Fixed)
                .ok_or_else(|| PhysicsError::Urdf {
                    source_name: model.source_name.clone(),
                    message: format!(
                        "link `{link}` has no body and no fixed joint to one (give it an <inertial>)"
                    ),
                })?;
            offset = urdf_pose(&joint.origin) * offset;
            current = joint.parent.link.clone();
        }
        let body = links
            .iter()
            .find(|(n, _)| *n == current)
            .expect("kept link")
            .1;
        Ok((body, offset))
    }

    pub fn dof(&self) -> usize {
        self.joints.len()
    }

    /// The motor targets, rad.
    pub fn targets(&self) -> &[Real] {
        &self.targets
    }

    /// How the arm's multibody integrates its velocity-dependent forces.
    pub(crate) fn set_coriolis(
        &self,
        multibody_joints: &mut MultibodyJointSet,
        coriolis: Coriolis,
    ) {
        let (multibody, _) = multibody_joints
            .get_mut(self.joints[0].handle)
            .expect("the arm's joint");
        multibody.set_implicit_coriolis(coriolis == Coriolis::SemiImplicit);
    }

    /// Drives each joint towards `targets` (clamped to its limits).
    pub(crate) fn set_targets(
        &mut self,
        multibody_joints: &mut MultibodyJointSet,
        targets: &[Real],
    ) {
        for (joint, (&target, slot)) in self
            .joints
            .iter()
            .zip(targets.iter().zip(&mut self.targets))
        {
            let target = target.clamp(joint.limits[0], joint.limits[1]);
            *slot = target;
            let (multibody, link) = multibody_joints
                .get_mut(joint.handle)
                .expect("the arm's joint");
            let data = &mut multibody.link_mut(link).expect("the arm's link").joint.data;
            data.set_motor_position(JointAxis::AngX, target, self.stiffness, self.damping);
            data.set_motor_max_force(JointAxis::AngX, joint.max_force);
        }
    }

    /// Joint angles, rad.
    pub fn positions(&self, multibody_joints: &MultibodyJointSet) -> Vec<Real> {
        self.joints
            .iter()
            .map(|joint| {
                let (multibody, link) =
                    multibody_joints.get(joint.handle).expect("the arm's joint");
                multibody.link(link).expect("the arm's link").joint.coords()[3]
            })
            .collect()
    }

    /// Puts the arm at `positions` at rest, with its motors holding there: for building a world
    /// in a given state, not for moving it.
    pub(crate) fn set_positions(
        &mut self,
        bodies: &mut RigidBodySet,
        multibody_joints: &mut MultibodyJointSet,
        positions: &[Real],
    ) {
        let current = self.positions(multibody_joints);
        for (joint, (&q, &now)) in self.joints.iter().zip(positions.iter().zip(&current)) {
            let q = q.clamp(joint.limits[0], joint.limits[1]);
            let (multibody, link) = multibody_joints
                .get_mut(joint.handle)
                .expect("the arm's joint");
            multibody
                .link_mut(link)
                .expect("the arm's link")
                .joint
                .apply_displacement(&[q - now]);
        }
        let (multibody, _) = multibody_joints
            .get_mut(self.joints[0].handle)
            .expect("the arm");
        multibody.generalized_velocity_mut().fill(0.0);
        multibody.forward_kinematics(bodies, true);
        multibody.update_rigid_bodies(bodies, true);
        self.set_targets(multibody_joints, positions);
    }

    /// The tool frame in the world: at the tool point, z out of the suction cup's face.
    pub fn tool_pose(&self, bodies: &RigidBodySet) -> Pose {
        *bodies[self.tool_body].position() * self.tool_offset
    }

    /// The tool's linear velocity, m/s.
    pub fn tool_velocity(&self, bodies: &RigidBodySet) -> Vector {
        let body = &bodies[self.tool_body];
        body.velocity_at_point(self.tool_pose(bodies).translation)
    }
}
