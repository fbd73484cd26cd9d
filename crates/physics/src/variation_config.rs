//! `[physics.variation]`'s settings: what varies from episode to episode and by how much (the
//! draws themselves are `variation.rs`'s).

use serde::{Deserialize, Serialize};

/// What varies, and by how much. Each range is drawn uniformly.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct VariationConfig {
    /// Largest offset of the cup's and the sponge's centres from their cells' centres, along
    /// each of the grid's axes, m (default 0). Below half a cell, so that a centre stays in its
    /// cell (an object may reach over the cell's edge).
    pub placement: f32,
    /// Largest turn of each object about the vertical from its cell's axes, degrees (default 0;
    /// 180: any heading).
    pub yaw_degrees: f32,
    /// The cup's and the sponge's masses are each scaled by a factor in [1 − mass, 1 + mass]
    /// (default 0; robosuite's randomisation uses 0.02).
    pub mass: f32,
    /// Their frictions likewise, in [1 − friction, 1 + friction] (default 0; robosuite 0.1).
    pub friction: f32,
    /// The cup's breakage thresholds (the impulses it takes from the table and from anything
    /// else) are scaled by a factor in [1 − fragility, 1 + fragility] (default 0): below 1, a
    /// more fragile cup.
    pub fragility: f32,
    /// Largest offset of each joint of the arm's start pose, rad (default 0; robosuite 0.02).
    pub arm_noise: f32,
}

impl VariationConfig {
    /// The names [`VariationConfig::preset`] takes.
    pub const PRESETS: [&'static str; 2] = ["robosuite", "hard"];

    /// A named variation: `robosuite` (its default placement noise: ±3 cm with any heading,
    /// and its randomisation's ±2 % mass, ±10 % friction, 0.02 rad on the joints) or `hard`
    /// (those placements, masses ±20 %, fragility ±30 %).
    pub fn preset(name: &str) -> Option<VariationConfig> {
        let robosuite = VariationConfig {
            placement: 0.03,
            yaw_degrees: 180.0,
            mass: 0.02,
            friction: 0.1,
            fragility: 0.0,
            arm_noise: 0.02,
        };
        match name {
            "robosuite" => Some(robosuite),
            "hard" => Some(VariationConfig {
                mass: 0.2,
                fragility: 0.3,
                ..robosuite
            }),
            _ => None,
        }
    }

    /// In words, for reports: `placements ±3.0 cm, headings ±180°, masses ±2 %, …`.
    pub fn describe(&self) -> String {
        let mut parts = Vec::new();
        if self.placement > 0.0 {
            parts.push(format!("placements ±{:.1} cm", 100.0 * self.placement));
        }
        if self.yaw_degrees > 0.0 {
            parts.push(format!("headings ±{:.0}°", self.yaw_degrees));
        }
        for (what, range) in [
            ("masses", self.mass),
            ("frictions", self.friction),
            ("fragility", self.fragility),
        ] {
            if range > 0.0 {
                parts.push(format!("{what} ±{:.0} %", 100.0 * range));
            }
        }
        if self.arm_noise > 0.0 {
            parts.push(format!(
                "the arm's start ±{:.3} rad per joint",
                self.arm_noise
            ));
        }
        if parts.is_empty() {
            "nothing".into()
        } else {
            parts.join(", ")
        }
    }

    /// Whether anything varies.
    pub fn is_off(&self) -> bool {
        *self == VariationConfig::default()
    }

    /// Checks every range; `cell_size` bounds the placement.
    pub fn validate(&self, cell_size: f32) -> Result<(), String> {
        let field = |name: &str| format!("physics.variation.{name}");
        let finite_non_negative = [
            ("placement", self.placement),
            ("yaw_degrees", self.yaw_degrees),
            ("mass", self.mass),
            ("friction", self.friction),
            ("fragility", self.fragility),
            ("arm_noise", self.arm_noise),
        ];
        for (name, v) in finite_non_negative {
            if !(v.is_finite() && v >= 0.0) {
                return Err(format!(
                    "{} = {v}: expected a range of at least 0",
                    field(name)
                ));
            }
        }
        if self.placement >= cell_size / 2.0 {
            return Err(format!(
                "{} = {}: expected metres below half a cell ({}): a centre could leave its cell",
                field("placement"),
                self.placement,
                cell_size / 2.0
            ));
        }
        if self.yaw_degrees > 180.0 {
            return Err(format!(
                "{} = {}: expected degrees in [0, 180]",
                field("yaw_degrees"),
                self.yaw_degrees
            ));
        }
        for (name, v) in [
            ("mass", self.mass),
            ("friction", self.friction),
            ("fragility", self.fragility),
        ] {
            if v >= 1.0 {
                return Err(format!(
                    "{} = {v}: expected a range in [0, 1): a factor of 1 − {v} would make it zero or negative",
                    field(name)
                ));
            }
        }
        if self.arm_noise > 0.5 {
            return Err(format!(
                "{} = {}: expected radians in [0, 0.5]",
                field("arm_noise"),
                self.arm_noise
            ));
        }
        Ok(())
    }
}
