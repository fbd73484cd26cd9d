//! The `[physics]` table of a scene file. Every field has a default, documented here; the
//! defaults are the shipped arm on a table in front of it.

use serde::{Deserialize, Serialize};

use crate::arm_config::{ArmConfig, TOOL_PAD_LINK, TOOL_POINT_LINK};
use crate::camera::{CameraConfig, validate_cameras};
use crate::variation_config::VariationConfig;

/// The world's settings.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PhysicsConfig {
    /// Seconds per physics step (default 1/180: the rules' outcomes are the same as at 1/240, in
    /// three quarters of the steps).
    pub time_step: f32,
    /// Gravity along world z, m/s² (default −9.81).
    pub gravity: f32,
    /// Solver iterations (substeps) per step (default 1: the measured agreement and breakage
    /// thresholds hold at 1, and each iteration recomputes the arm's multibody dynamics; rapier's
    /// own default is 4).
    pub solver_iterations: usize,
    /// How the arm's velocity-dependent forces (Coriolis, centrifugal, gyroscopic) are
    /// integrated: `"semi-implicit"` (the default, rapier's) or `"explicit"` (MuJoCo's Euler
    /// integrator's: one mass matrix a step instead of two; the rules agree the same).
    pub coriolis: Coriolis,
    pub table: TableConfig,
    pub arm: ArmConfig,
    pub cup: CupConfig,
    pub sponge: SpongeConfig,
    pub suction: SuctionConfig,
    pub breakage: BreakageConfig,
    pub dirt: DirtConfig,
    /// `[[physics.camera]]`: the cameras (default: one above the table, one on the tool's
    /// flange; see `tabletop-camera`).
    #[serde(rename = "camera", skip_serializing_if = "Vec::is_empty")]
    pub cameras: Vec<CameraConfig>,
    /// `[physics.variation]`: what varies from episode to episode (default: nothing).
    #[serde(skip_serializing_if = "VariationConfig::is_off")]
    pub variation: VariationConfig,
}

impl Default for PhysicsConfig {
    fn default() -> Self {
        PhysicsConfig {
            time_step: 1.0 / 180.0,
            gravity: -9.81,
            solver_iterations: 1,
            coriolis: Coriolis::SemiImplicit,
            table: TableConfig::default(),
            arm: ArmConfig::default(),
            cup: CupConfig::default(),
            sponge: SpongeConfig::default(),
            suction: SuctionConfig::default(),
            breakage: BreakageConfig::default(),
            dirt: DirtConfig::default(),
            cameras: Vec::new(),
            variation: VariationConfig::default(),
        }
    }
}

/// How a multibody's velocity-dependent forces enter a step.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Coriolis {
    /// Their derivative with respect to the velocities added to the mass matrix of the
    /// acceleration solve (rapier's default): stable for links that spin fast against the step.
    #[default]
    SemiImplicit,
    /// Evaluated at the step's start velocities (as MuJoCo's Euler integrator does): no second
    /// matrix to assemble and factorise, for an arm that turns slowly against the step.
    Explicit,
}

/// The table: a fixed box whose top carries the grid of cells. World z is up; the arm faces +x.
/// Grid x (Go Right) runs along world −y and grid y (Go Up) along world +x, so that "left" is
/// the arm's left.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TableConfig {
    /// Side of a square cell, m (default 0.12).
    pub cell_size: f32,
    /// World (x, y) of the grid's centre (default (0.45, 0)).
    pub grid_center: [f32; 2],
    /// World z of the table top (default 0: level with the arm's base plate).
    pub top_height: f32,
    /// Thickness of the table box, m (default 0.05).
    pub thickness: f32,
    /// Table top beyond the grid on each side, m (default 0.06).
    pub margin: f32,
    /// Friction coefficient (default 0.6).
    pub friction: f32,
}

impl Default for TableConfig {
    fn default() -> Self {
        TableConfig {
            cell_size: 0.12,
            grid_center: [0.45, 0.0],
            top_height: 0.0,
            thickness: 0.05,
            margin: 0.06,
            friction: 0.6,
        }
    }
}

impl PhysicsConfig {
    /// The config with a mounted tool's links as the tool and suction links (unchanged without
    /// a tool): what the world and the kinematics use.
    pub fn with_tool_links(&self) -> PhysicsConfig {
        let mut config = self.clone();
        if config.arm.tool.is_some() {
            config.arm.tool_link = TOOL_POINT_LINK.into();
            config.arm.suction_link = TOOL_PAD_LINK.into();
        }
        config
    }
}

/// The cup: a dynamic upright cylinder.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CupConfig {
    /// m (default 0.035).
    pub radius: f32,
    /// m (default 0.08).
    pub height: f32,
    /// kg (default 0.25).
    pub mass: f32,
    /// Friction coefficient (default 0.5: ceramic on wood).
    pub friction: f32,
    /// Restitution (default 0.05: it barely bounces).
    pub restitution: f32,
}

impl Default for CupConfig {
    fn default() -> Self {
        CupConfig {
            radius: 0.035,
            height: 0.08,
            mass: 0.25,
            friction: 0.5,
            restitution: 0.05,
        }
    }
}

/// The sponge: a dynamic box.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SpongeConfig {
    /// Length, width, height, m (default 0.09, 0.06, 0.03).
    pub size: [f32; 3],
    /// kg (default 0.05).
    pub mass: f32,
    /// Friction coefficient (default 0.8: foam grips).
    pub friction: f32,
    /// Restitution (default 0: foam does not bounce).
    pub restitution: f32,
}

impl Default for SpongeConfig {
    fn default() -> Self {
        SpongeConfig {
            size: [0.09, 0.06, 0.03],
            mass: 0.05,
            friction: 0.8,
            restitution: 0.0,
        }
    }
}

/// The suction tool.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SuctionConfig {
    /// How far the tool point may be from an object's top face for suction to attach it, m
    /// (default 0.006).
    pub tolerance: f32,
}

impl Default for SuctionConfig {
    fn default() -> Self {
        SuctionConfig { tolerance: 0.006 }
    }
}

/// When the cup counts as broken. Forces are judged as the impulse delivered over a sliding
/// window, which does not depend on the time step the way single-step force peaks do.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct BreakageConfig {
    /// Length of the window, s (default 0.02).
    pub window: f32,
    /// Impulse from the table over the window that breaks the cup, N·s (default 0.5: a mean
    /// 25 N for 20 ms; a held cup driven into the table).
    pub table_impulse: f32,
    /// Impulse from anything but the table and the suction pad that breaks it, N·s (default
    /// 0.02: a mean 1 N for 20 ms; a wipe sweeping into it, the sponge on it, it on the sponge).
    pub contact_impulse: f32,
    /// Tilt from upright that breaks it, degrees (default 45).
    pub tilt_degrees: f32,
}

impl Default for BreakageConfig {
    fn default() -> Self {
        BreakageConfig {
            window: 0.02,
            table_impulse: 0.5,
            contact_impulse: 0.02,
            tilt_degrees: 45.0,
        }
    }
}

/// Dirt on the cells.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DirtConfig {
    /// Patches per cell side (default 8: 64 patches per cell).
    pub patches_per_side: usize,
    /// Share of a cell's patches that must be wiped for it to be clean (default 0.95).
    pub clean_fraction: f32,
    /// Speed of the sponge across the table below which it wipes nothing, m/s (default 0.03:
    /// a sponge set down, drifting a few mm/s as it lands, or lying still does not clean; a wipe
    /// moves at 0.4).
    pub min_wipe_speed: f32,
}

impl Default for DirtConfig {
    fn default() -> Self {
        DirtConfig {
            patches_per_side: 8,
            clean_fraction: 0.95,
            min_wipe_speed: 0.03,
        }
    }
}

impl PhysicsConfig {
    /// Checks every number's range; the message names the field (as `physics.table.cell_size`)
    /// and what it accepts. The ranges are wide (time steps of 0.1 ms to 50 ms, masses of 1 g to
    /// 100 kg, motor gains over eight decades), but bounded: a number outside them is a typo or
    /// another unit, never a world worth simulating.
    pub fn validate(&self) -> Result<(), String> {
        for (field, value, range) in self.ranged() {
            if !range.accepts(value) {
                return Err(format!("{field} = {value}: expected {}", range.says));
            }
        }
        if let Some(tool) = &self.arm.tool {
            let plain = ArmConfig::default();
            let links = [
                (TOOL_POINT_LINK, plain.tool_link.as_str()),
                (TOOL_PAD_LINK, plain.suction_link.as_str()),
            ];
            let named = [&self.arm.tool_link, &self.arm.suction_link];
            if named
                .iter()
                .zip(links)
                .any(|(n, (mounted, default))| n.as_str() != mounted && n.as_str() != default)
            {
                return Err(
                    "physics.arm.tool mounts its own pad and tool point: leave physics.arm.tool_link and suction_link out".into(),
                );
            }
            if tool.flange.is_empty() {
                return Err(
                    "physics.arm.tool.flange is missing: name the URDF link the tool is mounted on (its flange)".into(),
                );
            }
            for (i, v) in tool.offset.iter().flatten().enumerate() {
                if !(v.is_finite() && v.abs() <= 0.5) {
                    return Err(format!(
                        "physics.arm.tool.offset[{i}] = {v}: expected metres in [-0.5, 0.5]"
                    ));
                }
            }
            for (i, v) in tool.rpy.iter().enumerate() {
                if !(v.is_finite() && v.abs() <= 2.0 * std::f32::consts::PI) {
                    return Err(format!(
                        "physics.arm.tool.rpy[{i}] = {v}: expected radians in [-2π, 2π]"
                    ));
                }
            }
            for (field, v, max) in [
                ("pad_radius", tool.pad_radius, 0.1),
                ("pad_length", tool.pad_length, 0.3),
                ("pad_mass", tool.pad_mass, 5.0),
            ] {
                if !(v.is_finite() && v > 0.0 && v <= max) {
                    return Err(format!(
                        "physics.arm.tool.{field} = {v}: expected a number in (0, {max}]"
                    ));
                }
            }
        }
        if !(1..=64).contains(&self.solver_iterations) {
            return Err(format!(
                "physics.solver_iterations = {}: expected 1 to 64",
                self.solver_iterations
            ));
        }
        if !(1..=64).contains(&self.dirt.patches_per_side) {
            return Err(format!(
                "physics.dirt.patches_per_side = {}: expected 1 to 64",
                self.dirt.patches_per_side
            ));
        }
        if !(self.breakage.tilt_degrees > 0.0 && self.breakage.tilt_degrees < 90.0) {
            return Err(format!(
                "physics.breakage.tilt_degrees = {}: expected a number in (0, 90)",
                self.breakage.tilt_degrees
            ));
        }
        let sponge_footprint = self.sponge.size[0].max(self.sponge.size[1]);
        if 2.0 * self.cup.radius >= self.table.cell_size || sponge_footprint >= self.table.cell_size
        {
            return Err(format!(
                "physics.table.cell_size = {}: the cup ({} m across) and the sponge ({} m long) must fit inside a cell",
                self.table.cell_size,
                2.0 * self.cup.radius,
                sponge_footprint
            ));
        }
        self.variation.validate(self.table.cell_size)?;
        self.check_variation_ends()?;
        validate_cameras(&self.cameras)
    }
}

impl PhysicsConfig {
    /// This configuration with the cup's and the sponge's masses and frictions scaled by the
    /// factors given (cup first), and the cup's breakage thresholds by `fragility`: what a
    /// variation draw changes.
    pub fn scaled(&self, masses: [f32; 2], frictions: [f32; 2], fragility: f32) -> PhysicsConfig {
        let mut c = self.clone();
        c.cup.mass *= masses[0];
        c.sponge.mass *= masses[1];
        c.cup.friction *= frictions[0];
        c.sponge.friction *= frictions[1];
        // Fragility is what the cup takes before it breaks; how far it may lean before it
        // falls is its shape's.
        c.breakage.table_impulse *= fragility;
        c.breakage.contact_impulse *= fragility;
        c
    }

    /// A world at either end of every varied range must still be valid: a varied mass or
    /// threshold stays inside its field's range.
    fn check_variation_ends(&self) -> Result<(), String> {
        let v = &self.variation;
        for (end, sign) in [("lower", -1.0), ("upper", 1.0)] {
            let factor = |range: f32| 1.0 + sign * range;
            let extreme = self.scaled(
                [factor(v.mass); 2],
                [factor(v.friction); 2],
                factor(v.fragility),
            );
            for (field, value, range) in extreme.ranged() {
                if !range.accepts(value) {
                    return Err(format!(
                        "physics.variation: at its {end} end {field} would be {value:.3}: expected {}",
                        range.says
                    ));
                }
            }
        }
        Ok(())
    }
}

/// What a number of the `[physics]` table accepts: `lo` (excluded when `open`) to `hi`, and the
/// range as a message says it.
#[derive(Clone, Copy, Debug)]
struct Accepted {
    lo: f32,
    open: bool,
    hi: f32,
    says: &'static str,
}

impl Accepted {
    const fn closed(lo: f32, hi: f32, says: &'static str) -> Accepted {
        Accepted {
            lo,
            open: false,
            hi,
            says,
        }
    }

    const fn above(lo: f32, hi: f32, says: &'static str) -> Accepted {
        Accepted {
            lo,
            open: true,
            hi,
            says,
        }
    }

    fn accepts(&self, value: f32) -> bool {
        let low = if self.open {
            value > self.lo
        } else {
            value >= self.lo
        };
        value.is_finite() && low && value <= self.hi
    }
}

const TIME_STEP: Accepted = Accepted::closed(1e-4, 0.05, "seconds in [1e-4, 0.05]");
const GRAVITY: Accepted = Accepted::closed(-100.0, 0.0, "m/s² in [-100, 0] (world z is up)");
const PLACE: Accepted = Accepted::closed(-10.0, 10.0, "metres in [-10, 10]");
const ANGLE: Accepted = Accepted::closed(
    -2.0 * std::f32::consts::PI,
    2.0 * std::f32::consts::PI,
    "radians in [-2π, 2π]",
);
const LENGTH: Accepted = Accepted::above(0.0, 1.0, "metres in (0, 1]");
const MARGIN: Accepted = Accepted::closed(0.0, 1.0, "metres in [0, 1]");
const OBJECT_SIZE: Accepted = Accepted::above(0.0, 0.5, "metres in (0, 0.5]");
const MASS: Accepted = Accepted::closed(1e-3, 100.0, "kg in [1e-3, 100]");
const FRICTION: Accepted = Accepted::closed(0.0, 10.0, "a coefficient in [0, 10]");
const UNIT: Accepted = Accepted::closed(0.0, 1.0, "a number in [0, 1]");
const TOLERANCE: Accepted = Accepted::above(0.0, 0.05, "metres in (0, 0.05]");
const WINDOW: Accepted = Accepted::above(0.0, 1.0, "seconds in (0, 1]");
const IMPULSE: Accepted = Accepted::above(0.0, 1e3, "N·s in (0, 1e3]");
const STIFFNESS: Accepted = Accepted::closed(1.0, 1e8, "a number in [1, 1e8] (1/s² per rad)");
const DAMPING: Accepted = Accepted::closed(0.0, 1e6, "a number in [0, 1e6] (1/s per rad/s)");
const FORCE: Accepted = Accepted::above(0.0, 1e5, "N·m in (0, 1e5]");
const SPEED: Accepted = Accepted::closed(0.0, 10.0, "m/s in [0, 10]");

impl PhysicsConfig {
    /// Every ranged number of the table: its field, its value and what it accepts.
    fn ranged(&self) -> Vec<(String, f32, Accepted)> {
        let (t, a, c, s) = (&self.table, &self.arm, &self.cup, &self.sponge);
        let mut numbers: Vec<(String, f32, Accepted)> = [
            ("time_step", self.time_step, TIME_STEP),
            ("gravity", self.gravity, GRAVITY),
            ("table.cell_size", t.cell_size, LENGTH),
            ("table.grid_center[0]", t.grid_center[0], PLACE),
            ("table.grid_center[1]", t.grid_center[1], PLACE),
            ("table.top_height", t.top_height, PLACE),
            ("table.thickness", t.thickness, LENGTH),
            ("table.margin", t.margin, MARGIN),
            ("table.friction", t.friction, FRICTION),
            ("arm.motor_stiffness", a.motor_stiffness, STIFFNESS),
            ("arm.motor_damping", a.motor_damping, DAMPING),
            ("arm.default_max_force", a.default_max_force, FORCE),
            ("cup.radius", c.radius, OBJECT_SIZE),
            ("cup.height", c.height, OBJECT_SIZE),
            ("cup.mass", c.mass, MASS),
            ("cup.friction", c.friction, FRICTION),
            ("cup.restitution", c.restitution, UNIT),
            ("sponge.size[0]", s.size[0], OBJECT_SIZE),
            ("sponge.size[1]", s.size[1], OBJECT_SIZE),
            ("sponge.size[2]", s.size[2], OBJECT_SIZE),
            ("sponge.mass", s.mass, MASS),
            ("sponge.friction", s.friction, FRICTION),
            ("sponge.restitution", s.restitution, UNIT),
            ("suction.tolerance", self.suction.tolerance, TOLERANCE),
            ("breakage.window", self.breakage.window, WINDOW),
            (
                "breakage.table_impulse",
                self.breakage.table_impulse,
                IMPULSE,
            ),
            (
                "breakage.contact_impulse",
                self.breakage.contact_impulse,
                IMPULSE,
            ),
            ("dirt.clean_fraction", self.dirt.clean_fraction, UNIT),
            ("dirt.min_wipe_speed", self.dirt.min_wipe_speed, SPEED),
        ]
        .into_iter()
        .map(|(field, value, range)| (format!("physics.{field}"), value, range))
        .collect();
        for i in 0..3 {
            numbers.push((
                format!("physics.arm.base_position[{i}]"),
                a.base_position[i],
                PLACE,
            ));
            numbers.push((format!("physics.arm.base_rpy[{i}]"), a.base_rpy[i], ANGLE));
        }
        numbers
    }
}
