//! `[physics.arm]`: the arm a scene loads (a URDF as a multibody, each joint driven by a
//! position motor), its ready pose and posture, and a tool mounted on a stock arm's flange.

use std::f64::consts::{FRAC_PI_2, FRAC_PI_3, PI};
use std::path::PathBuf;

use serde::{Deserialize, Serialize};

/// The arm: a URDF loaded as a multibody with a fixed base, each joint driven by a position
/// motor.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ArmConfig {
    /// The URDF file, relative to the scene file's folder; the shipped `urdf/tabletop_arm.urdf`
    /// (built in) when absent.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub urdf: Option<PathBuf>,
    /// The link whose origin is the tool point (default `tcp`, the suction cup's face).
    pub tool_link: String,
    /// The link the suction acts through: its collider touches the grasped object (default
    /// `suction_cup`).
    pub suction_link: String,
    /// World position of the arm's base (default the origin).
    pub base_position: [f32; 3],
    /// World orientation of the base as roll, pitch, yaw in radians (default 0, 0, 0).
    pub base_rpy: [f32; 3],
    /// Position-motor stiffness, as an acceleration per radian of error (default 1e5).
    pub motor_stiffness: f32,
    /// Position-motor damping, per rad/s (default 632: critical for the stiffness).
    pub motor_damping: f32,
    /// Force limit where the URDF gives no `effort`, N·m (default 150).
    pub default_max_force: f32,
    /// Joint angles, rad, of the pose the arm starts from and that inverse kinematics tries
    /// after the current joints (default: the shipped arm elbow up, the tool pointing down
    /// 0.15 m above (0.45, 0, 0); for another arm, worked out from inverse kinematics to the
    /// grid's centre at hover height). One value per driven joint.
    #[serde(default)]
    pub ready_pose: Vec<f64>,
    /// Per driven joint, the range `[lower, upper]` (rad) that inverse-kinematics solutions
    /// keep to, inside the URDF's limits: it keeps the arm in one posture over the table
    /// (default for the shipped arm: facing the table, elbow up, the hand not tilted sideways
    /// by more than 60°; for another arm, worked out with the ready pose so that every cell
    /// stays reachable).
    #[serde(default)]
    pub posture: Vec<[f64; 2]>,
    /// A suction tool mounted on a link of the URDF, for a stock description that has none:
    /// it then replaces `tool_link` and `suction_link`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub tool: Option<ToolConfig>,
}

/// The shipped arm's ready pose: elbow up, the tool pointing down 0.15 m above (0.45, 0, 0).
pub const SHIPPED_READY_POSE: [f64; 6] = [0.0, 0.286_065, 1.846_446, 1.009_082, 0.0, 0.0];
/// The shipped arm's posture: facing the table, elbow up, the hand not tilted sideways by more
/// than 60°.
pub const SHIPPED_POSTURE: [[f64; 2]; 6] = [
    [-FRAC_PI_2, FRAC_PI_2],
    [-FRAC_PI_2, FRAC_PI_2],
    [0.0, 2.8],
    [-PI, PI],
    [-FRAC_PI_3, FRAC_PI_3],
    [-PI, PI],
];

impl ArmConfig {
    /// The shipped arm (no other URDF, no mounted tool).
    pub fn is_shipped(&self) -> bool {
        self.urdf.is_none() && self.tool.is_none()
    }

    /// Fills a ready pose and posture the scene left out, for the shipped arm, with its own;
    /// another arm's stay empty, to be worked out from its kinematics.
    pub fn fill_shipped(&mut self) {
        if self.is_shipped() {
            if self.ready_pose.is_empty() {
                self.ready_pose = SHIPPED_READY_POSE.to_vec();
            }
            if self.posture.is_empty() {
                self.posture = SHIPPED_POSTURE.to_vec();
            }
        }
    }
}

/// `[physics.arm.tool]`: a suction pad (a cylinder along its own z) fixed to a flange link, its
/// far face the tool point.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ToolConfig {
    /// The link the tool is mounted on (its flange), such as `panda_link8` or `tool0`.
    pub flange: String,
    /// Where the pad's back face sits in the flange's frame, m (default: worked out along the
    /// pad's axis so that, with the tool point on the table, the flange's shapes stay clear
    /// above a standing object).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub offset: Option<[f32; 3]>,
    /// The pad's orientation in the flange's frame, roll, pitch, yaw in radians (default 0:
    /// the pad points along the flange's z, as ROS's `tool0` convention has it).
    pub rpy: [f32; 3],
    /// Pad radius, m (default 0.02).
    pub pad_radius: f32,
    /// Pad length, m (default 0.04).
    pub pad_length: f32,
    /// Pad mass, kg (default 0.1).
    pub pad_mass: f32,
}

impl Default for ToolConfig {
    fn default() -> Self {
        ToolConfig {
            flange: String::new(),
            offset: None,
            rpy: [0.0; 3],
            pad_radius: 0.02,
            pad_length: 0.04,
            pad_mass: 0.1,
        }
    }
}

/// The links a mounted tool adds: the pad, and its face (the tool point).
pub const TOOL_PAD_LINK: &str = "tabletop_suction_pad";
pub const TOOL_POINT_LINK: &str = "tabletop_tool_point";

impl Default for ArmConfig {
    fn default() -> Self {
        ArmConfig {
            urdf: None,
            tool_link: "tcp".into(),
            suction_link: "suction_cup".into(),
            base_position: [0.0; 3],
            base_rpy: [0.0; 3],
            motor_stiffness: 1.0e5,
            motor_damping: 632.0,
            default_max_force: 150.0,
            ready_pose: SHIPPED_READY_POSE.to_vec(),
            posture: SHIPPED_POSTURE.to_vec(),
            tool: None,
        }
    }
}
