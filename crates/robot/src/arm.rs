//! The arm's kinematics in the world: k's chain from the same parsed URDF the physics loaded,
//! placed at the arm's base and with its joints in the physics' order.

use std::sync::Arc;

use tabletop_physics::{ArmModel, PhysicsConfig, Pose, Real, Rotation, Vector, World};

use crate::kinematics::{IkError, JacobianSolver, Kinematics, KinematicsError, ToolTarget};
use crate::line_cache::LineCache;

/// Kinematics in world coordinates, joints ordered as the physics drives them.
#[derive(Clone, Debug)]
pub struct ArmKinematics {
    kinematics: Kinematics,
    /// The base in the world; only upright bases (roll and pitch 0) are supported.
    base: Pose,
    base_yaw: f64,
    /// `to_chain[i]`: the chain index of the physics' joint `i`.
    to_chain: Vec<usize>,
    /// The straight moves worked out so far, shared with arms of the same scene.
    lines: Arc<LineCache>,
}

impl ArmKinematics {
    /// The kinematics of `model` as `config.arm` places and drives it in `world`.
    pub fn new(
        model: &ArmModel,
        config: &PhysicsConfig,
        world: &World,
    ) -> Result<ArmKinematics, KinematicsError> {
        let arm = &config.arm;
        let [roll, pitch, yaw] = arm.base_rpy;
        if roll != 0.0 || pitch != 0.0 {
            return Err(KinematicsError::Solver(format!(
                "physics.arm.base_rpy = {:?}: the base must stand upright (roll and pitch 0) for tool-down targets",
                arm.base_rpy
            )));
        }
        let kinematics = Kinematics::from_urdf(&model.robot, &arm.tool_link)
            .map_err(|e| KinematicsError::Solver(format!("{}: {e}", model.source_name)))?
            .with_solver(JacobianSolver::for_arm(&arm.ready_pose, &arm.posture))
            .map_err(|e| {
                KinematicsError::Solver(format!("physics.arm of {}: {e}", model.source_name))
            })?;
        let physics_joints: Vec<&str> =
            world.arm().joints.iter().map(|j| j.name.as_str()).collect();
        let to_chain = physics_joints
            .iter()
            .map(|name| {
                kinematics
                    .joint_names()
                    .iter()
                    .position(|n| n == name)
                    .ok_or_else(|| {
                        KinematicsError::Solver(format!(
                            "{}: joint `{name}` drives the arm but is not on the chain to `{}`",
                            model.source_name, arm.tool_link
                        ))
                    })
            })
            .collect::<Result<Vec<_>, _>>()?;
        if to_chain.len() != kinematics.dof() {
            return Err(KinematicsError::Solver(format!(
                "{}: the chain to `{}` has {} joints, the arm drives {}",
                model.source_name,
                arm.tool_link,
                kinematics.dof(),
                to_chain.len()
            )));
        }
        let [x, y, z] = arm.base_position;
        Ok(ArmKinematics {
            kinematics,
            base: Pose::from_parts(Vector::new(x, y, z), Rotation::from_rotation_z(yaw)),
            base_yaw: yaw as f64,
            to_chain,
            lines: Arc::default(),
        })
    }

    /// The straight moves this arm has worked out (see [`LineCache`]).
    pub fn lines(&self) -> &Arc<LineCache> {
        &self.lines
    }

    /// Shares `lines` with another arm of the same scene (same description, placement and
    /// robot configuration), so that moves worked out in one world serve the next.
    pub fn share_lines(&mut self, lines: &Arc<LineCache>) {
        self.lines = lines.clone();
    }

    pub fn kinematics(&self) -> &Kinematics {
        &self.kinematics
    }

    fn to_chain_order(&self, q: &[f64]) -> Vec<f64> {
        let mut chain = vec![0.0; q.len()];
        for (i, &c) in self.to_chain.iter().enumerate() {
            chain[c] = q[i];
        }
        chain
    }

    fn to_physics_order(&self, chain: &[f64]) -> Vec<f64> {
        self.to_chain.iter().map(|&c| chain[c]).collect()
    }

    /// Joints (physics order) that put the tool point at `position` (world), pointing down,
    /// its x axis heading `yaw` in the world, starting from `seed` (physics order).
    pub fn solve(&self, position: Vector, yaw: f64, seed: &[f64]) -> Result<Vec<f64>, IkError> {
        let local = self.base.inverse_transform_point(position);
        let target = ToolTarget::with_yaw(
            [local.x as f64, local.y as f64, local.z as f64],
            yaw - self.base_yaw,
        );
        let q = self.kinematics.solve(&target, &self.to_chain_order(seed))?;
        Ok(self.to_physics_order(&q))
    }

    /// The arm's first ready pose (physics order), if its solver has one.
    pub fn ready_pose(&self) -> Option<Vec<f64>> {
        let ready = self.kinematics.solver().ready_poses.first()?;
        Some(self.to_physics_order(ready))
    }

    /// The lowest joint origin above the base at joints `q` (physics order), leaving out the
    /// wrist's last `wrist` joints, which sit near the tool by design.
    pub fn lowest_joint(&self, q: &[f64], wrist: usize) -> f64 {
        let heights = self.kinematics.joint_heights(&self.to_chain_order(q));
        let upper = heights.len().saturating_sub(wrist);
        heights[1.min(upper)..upper]
            .iter()
            .fold(f64::INFINITY, |low, &z| low.min(z))
    }

    /// The tool point in the world at joints `q` (physics order).
    pub fn tool_position(&self, q: &[f64]) -> Vector {
        let p = self.kinematics.forward(&self.to_chain_order(q)).position;
        self.base
            .transform_point(Vector::new(p[0] as Real, p[1] as Real, p[2] as Real))
    }
}
