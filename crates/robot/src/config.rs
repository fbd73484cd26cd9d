//! The `[robot]` table of a scene file: how the motion primitives move and how the discretizer
//! reads the world. Every field has a default.

use serde::{Deserialize, Serialize};

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RobotConfig {
    /// Height of the tool point above the table top when moving between cells, m (default
    /// 0.16: a held cup clears the sponge, a held sponge clears the cup).
    pub hover_height: f32,
    /// Heading of the tool's x axis, rad, counter-clockwise from world +x (default −π/2: along
    /// the grid's x, so a held sponge lies along the cell).
    pub tool_yaw: f64,
    /// Gap left between the suction pad and an object's top when grasping, m (default 0.001).
    pub grasp_gap: f32,
    /// Height of a held object's bottom above the table when it is released, m (default 0.002).
    pub release_gap: f32,
    /// How far a held sponge's underside is pressed below the table top while wiping, m
    /// (default 0.001: into contact).
    pub wipe_press: f32,
    /// With nothing held, the wiping loop runs this much higher, m (default 0.015): a bare tool
    /// has nothing to press, so it clears a sponge standing in the cell, yet still sweeps
    /// through a standing cup.
    pub bare_wipe_clearance: f32,
    /// Joint speed limit, rad/s (default 3).
    pub max_joint_speed: f64,
    /// Joint acceleration limit, rad/s² (default 20).
    pub max_joint_acceleration: f64,
    /// Tool speed of straight moves far from contact, m/s (default 0.8).
    pub travel_speed: f32,
    /// Tool acceleration and braking of straight moves, m/s² (default 6).
    pub tool_acceleration: f32,
    /// Tool speed of the last centimetres of a descent, m/s (default 0.15).
    pub contact_speed: f32,
    /// Tool speed of the wiping loop, m/s (default 0.4).
    pub wipe_speed: f32,
    /// Distance above a contact height where a descent slows to the contact speed, m (default 0.02).
    pub approach_distance: f32,
    /// Motor targets are updated at this rate, Hz (default 90: every second physics step).
    pub control_rate: f64,
    /// A waypoint is reached when the tool point is this close to it, m (default 0.003).
    pub waypoint_tolerance: f32,
    /// … and, after a joint-space move (a pick's turn of the tool), the tool moves slower than
    /// this, m/s (default 0.02); straight moves end on the position alone.
    pub settle_speed: f32,
    /// Longest a primitive may take, simulated seconds (default 8).
    pub primitive_timeout: f64,
    /// A guarded descent stops when the tool lags its command by more than this, m (default 0.006).
    pub blocked_lag: f32,
    /// … or when the held object is pressed against something harder than this, N (default 10:
    /// four times the cup's weight).
    pub blocked_force: f32,
    /// An object whose centre is farther than this from every cell centre is between cells, m
    /// (default 0.03).
    pub cell_tolerance: f32,
}

impl Default for RobotConfig {
    fn default() -> Self {
        RobotConfig {
            hover_height: 0.16,
            tool_yaw: -std::f64::consts::FRAC_PI_2,
            grasp_gap: 0.001,
            release_gap: 0.002,
            wipe_press: 0.001,
            bare_wipe_clearance: 0.015,
            max_joint_speed: 5.0,
            max_joint_acceleration: 20.0,
            travel_speed: 1.5,
            tool_acceleration: 25.0,
            contact_speed: 0.2,
            wipe_speed: 0.8,
            approach_distance: 0.01,
            control_rate: 90.0,
            waypoint_tolerance: 0.003,
            settle_speed: 0.02,
            primitive_timeout: 8.0,
            blocked_lag: 0.006,
            blocked_force: 10.0,
            cell_tolerance: 0.03,
        }
    }
}

impl RobotConfig {
    /// Checks every number's range; the message names the field (as `robot.hover_height`).
    pub fn validate(&self) -> Result<(), String> {
        let positive = [
            ("robot.hover_height", self.hover_height as f64),
            ("robot.max_joint_speed", self.max_joint_speed),
            ("robot.max_joint_acceleration", self.max_joint_acceleration),
            ("robot.travel_speed", self.travel_speed as f64),
            ("robot.tool_acceleration", self.tool_acceleration as f64),
            ("robot.contact_speed", self.contact_speed as f64),
            ("robot.wipe_speed", self.wipe_speed as f64),
            ("robot.control_rate", self.control_rate),
            ("robot.waypoint_tolerance", self.waypoint_tolerance as f64),
            ("robot.settle_speed", self.settle_speed as f64),
            ("robot.primitive_timeout", self.primitive_timeout),
            ("robot.blocked_lag", self.blocked_lag as f64),
            ("robot.blocked_force", self.blocked_force as f64),
            ("robot.cell_tolerance", self.cell_tolerance as f64),
        ];
        for (field, value) in positive {
            if !(value.is_finite() && value > 0.0) {
                return Err(format!("{field} = {value}: expected a positive number"));
            }
        }
        let non_negative = [
            ("robot.grasp_gap", self.grasp_gap),
            ("robot.release_gap", self.release_gap),
            ("robot.wipe_press", self.wipe_press),
            ("robot.bare_wipe_clearance", self.bare_wipe_clearance),
            ("robot.approach_distance", self.approach_distance),
        ];
        for (field, value) in non_negative {
            if !(value.is_finite() && value >= 0.0) {
                return Err(format!("{field} = {value}: expected a number ≥ 0"));
            }
        }
        if !self.tool_yaw.is_finite() {
            return Err(format!(
                "robot.tool_yaw = {}: expected a finite angle",
                self.tool_yaw
            ));
        }
        Ok(())
    }
}
