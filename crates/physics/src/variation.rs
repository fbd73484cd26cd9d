//! `[physics.variation]`: a physical world that varies from episode to episode, as a robot's
//! does — where the cup and the sponge stand on their cells and which way they face, their
//! masses and frictions, how fragile the cup is, and where the arm starts. All of it is off by
//! default. Each episode's draw comes from its seed alone, so that a run stays reproducible and
//! resumable.

use rand::{Rng, RngExt};
use rapier3d::math::{Pose, Real, Rotation, Vector};
use rapier3d::parry::query;
use rapier3d::parry::shape::{Cuboid, Cylinder};
use serde::{Deserialize, Serialize};

use crate::config::PhysicsConfig;
use crate::layout::TableLayout;
use crate::variation_config::VariationConfig;

/// The draw of one episode: what the world is built with.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Draw {
    /// The cup's centre from its cell's centre along the grid's x and y, m, and its heading,
    /// rad.
    pub cup_offset: [f32; 2],
    pub cup_yaw: f32,
    pub sponge_offset: [f32; 2],
    pub sponge_yaw: f32,
    /// Factors on the cup's and the sponge's masses and frictions.
    pub cup_mass: f32,
    pub sponge_mass: f32,
    pub cup_friction: f32,
    pub sponge_friction: f32,
    /// Factor on the cup's breakage thresholds.
    pub fragility: f32,
    /// Offsets of the arm's joints from its start pose, rad.
    pub arm_noise: Vec<f32>,
    /// Placements drawn again because the objects overlapped.
    pub redraws: u32,
}

/// Draws of placements tried before giving up on separating the objects (each draw that
/// overlaps is drawn again from the same stream, so the outcome is still fixed by the seed).
const MAX_REDRAWS: u32 = 1000;

impl VariationConfig {
    /// One episode's draw for a world of `config` on `layout` with the cup on `cup` and the
    /// sponge on `sponge` (None for one that is held: it has no placement), an arm of `joints`
    /// driven joints.
    pub fn draw(
        &self,
        rng: &mut impl Rng,
        config: &PhysicsConfig,
        layout: &TableLayout,
        cells: [Option<usize>; 2],
        joints: usize,
    ) -> Draw {
        let mut factor = |range: f32| {
            if range > 0.0 {
                rng.random_range(1.0 - range..=1.0 + range)
            } else {
                1.0
            }
        };
        let (cup_mass, sponge_mass) = (factor(self.mass), factor(self.mass));
        let (cup_friction, sponge_friction) = (factor(self.friction), factor(self.friction));
        let fragility = factor(self.fragility);
        let arm_noise = (0..joints)
            .map(|_| symmetric(rng, self.arm_noise))
            .collect();
        let mut draw = Draw {
            cup_mass,
            sponge_mass,
            cup_friction,
            sponge_friction,
            fragility,
            arm_noise,
            ..Draw::none()
        };
        for redraws in 0..=MAX_REDRAWS {
            let yaw = self.yaw_degrees.to_radians();
            draw.cup_offset = [
                symmetric(rng, self.placement),
                symmetric(rng, self.placement),
            ];
            draw.cup_yaw = symmetric(rng, yaw);
            draw.sponge_offset = [
                symmetric(rng, self.placement),
                symmetric(rng, self.placement),
            ];
            draw.sponge_yaw = symmetric(rng, yaw);
            draw.redraws = redraws;
            if !draw.overlaps(config, layout, cells) {
                return draw;
            }
        }
        // Never reached with placements below half a cell on cells of objects that fit them,
        // but a draw must end: the objects at their cells' centres.
        draw.cup_offset = [0.0; 2];
        draw.sponge_offset = [0.0; 2];
        draw
    }
}

/// Uniform in [−range, range] (exactly 0 when the range is 0, with no draw taken).
fn symmetric(rng: &mut impl Rng, range: f32) -> f32 {
    if range > 0.0 {
        rng.random_range(-range..=range)
    } else {
        0.0
    }
}

impl Draw {
    /// Nothing varied: every object at its cell's centre, every factor 1.
    pub fn none() -> Draw {
        Draw {
            cup_offset: [0.0; 2],
            cup_yaw: 0.0,
            sponge_offset: [0.0; 2],
            sponge_yaw: 0.0,
            cup_mass: 1.0,
            sponge_mass: 1.0,
            cup_friction: 1.0,
            sponge_friction: 1.0,
            fragility: 1.0,
            arm_noise: Vec::new(),
            redraws: 0,
        }
    }

    /// `config` with this draw's masses, frictions and breakage thresholds.
    pub fn applied_to(&self, config: &PhysicsConfig) -> PhysicsConfig {
        config.scaled(
            [self.cup_mass, self.sponge_mass],
            [self.cup_friction, self.sponge_friction],
            self.fragility,
        )
    }

    /// Where an object drawn this way stands on `cell`: its centre's offset in the grid's
    /// frame, and its heading.
    pub fn placement(&self, cup: bool) -> ([f32; 2], f32) {
        if cup {
            (self.cup_offset, self.cup_yaw)
        } else {
            (self.sponge_offset, self.sponge_yaw)
        }
    }

    /// Whether the cup and the sponge, both standing, would overlap.
    fn overlaps(
        &self,
        config: &PhysicsConfig,
        layout: &TableLayout,
        [cup, sponge]: [Option<usize>; 2],
    ) -> bool {
        let (Some(cup), Some(sponge)) = (cup, sponge) else {
            return false;
        };
        let stand = |cell: usize, offset: [f32; 2], yaw: f32, half_height: Real| {
            let frame = layout.frame().rotation;
            Pose::from_parts(
                layout.cell_center(cell) + frame * Vector::new(offset[0], offset[1], half_height),
                frame * Rotation::from_rotation_z(yaw),
            )
        };
        let cup_pose = stand(cup, self.cup_offset, self.cup_yaw, config.cup.height / 2.0)
            * Pose::from_rotation(Rotation::from_rotation_x(std::f32::consts::FRAC_PI_2));
        let [sx, sy, sz] = config.sponge.size;
        let sponge_pose = stand(sponge, self.sponge_offset, self.sponge_yaw, sz / 2.0);
        let cylinder = Cylinder::new(config.cup.height / 2.0, config.cup.radius);
        let cuboid = Cuboid::new(Vector::new(sx / 2.0, sy / 2.0, sz / 2.0));
        query::intersection_test(&cup_pose, &cylinder, &sponge_pose, &cuboid)
            .map_or(true, |hit| hit.intersecting)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::TableConfig;
    use rand::SeedableRng;
    use rand_pcg::Pcg64Mcg;

    fn robosuite() -> VariationConfig {
        VariationConfig::preset("robosuite").expect("a preset")
    }

    #[test]
    fn draws_are_fixed_by_the_seed_and_keep_to_their_ranges() {
        let config = PhysicsConfig::default();
        let layout = TableLayout::new(3, 1, &TableConfig::default());
        let v = robosuite();
        let draw = |seed| {
            v.draw(
                &mut Pcg64Mcg::seed_from_u64(seed),
                &config,
                &layout,
                [Some(1), Some(0)],
                6,
            )
        };
        assert_eq!(draw(4), draw(4));
        assert_ne!(draw(4), draw(5));
        for seed in 0..200 {
            let d = draw(seed);
            for x in d.cup_offset.into_iter().chain(d.sponge_offset) {
                assert!(x.abs() <= 0.03);
            }
            assert!(d.cup_yaw.abs() <= std::f32::consts::PI);
            assert!((0.98..=1.02).contains(&d.cup_mass));
            assert!((0.9..=1.1).contains(&d.sponge_friction));
            assert_eq!(d.fragility, 1.0);
            assert_eq!(d.arm_noise.len(), 6);
            assert!(d.arm_noise.iter().all(|q| q.abs() <= 0.02));
            assert!(!d.overlaps(&config, &layout, [Some(1), Some(0)]));
        }
    }

    #[test]
    fn overlapping_placements_are_drawn_again() {
        let config = PhysicsConfig::default();
        let layout = TableLayout::new(3, 1, &TableConfig::default());
        // 5.9 cm each way on 12 cm cells: a cup and a sponge on neighbouring cells often meet.
        let v = VariationConfig {
            placement: 0.059,
            yaw_degrees: 180.0,
            ..VariationConfig::default()
        };
        let redrawn = (0..200)
            .map(|seed| {
                v.draw(
                    &mut Pcg64Mcg::seed_from_u64(seed),
                    &config,
                    &layout,
                    [Some(1), Some(0)],
                    6,
                )
            })
            .filter(|d| {
                assert!(!d.overlaps(&config, &layout, [Some(1), Some(0)]));
                d.redraws > 0
            })
            .count();
        assert!(redrawn > 10, "{redrawn} of 200 draws were drawn again");
    }

    #[test]
    fn bad_ranges_are_refused_naming_the_field() {
        let cases: [(VariationConfig, &str); 5] = [
            (
                VariationConfig {
                    placement: -0.01,
                    ..Default::default()
                },
                "physics.variation.placement = -0.01: expected a range of at least 0",
            ),
            (
                VariationConfig {
                    placement: 0.06,
                    ..Default::default()
                },
                "physics.variation.placement = 0.06: expected metres below half a cell (0.06)",
            ),
            (
                VariationConfig {
                    mass: 1.0,
                    ..Default::default()
                },
                "physics.variation.mass = 1: expected a range in [0, 1)",
            ),
            (
                VariationConfig {
                    fragility: 1.5,
                    ..Default::default()
                },
                "physics.variation.fragility = 1.5",
            ),
            (
                VariationConfig {
                    yaw_degrees: 190.0,
                    ..Default::default()
                },
                "physics.variation.yaw_degrees = 190: expected degrees in [0, 180]",
            ),
        ];
        for (v, expected) in cases {
            let e = v.validate(0.12).unwrap_err();
            assert!(e.contains(expected), "{e}");
        }
        robosuite().validate(0.12).unwrap();
    }
}
