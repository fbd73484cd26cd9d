//! Building the physical world in a grid state: objects on their cells, a held object on the
//! tool, the arm above its cell, the dirt set.

use std::path::Path;

use rand::SeedableRng;
use rand_pcg::Pcg64Mcg;
use tabletop_grid::{Grid, State};
use tabletop_physics::{
    ArmModel, Draw, Object, PhysicsConfig, PhysicsError, Real, TableLayout, World,
};

use crate::arm::ArmKinematics;
use crate::config::RobotConfig;
use crate::discretize::physics_object;
use crate::reach::{BuildError, above_cell, check_reach};

/// Mixed into an episode's seed for its variation's stream.
const VARIATION_STREAM: u64 = 0x7661_7269_6174_696f;

/// A `physics.table.grid_center` (and a smaller `cell_size`, when no centre will do) from which
/// the arm reaches every cell: the nearest to the scene's on a 2.5 cm lattice, then on smaller
/// cells; `None` when none within 1 m of the base works.
fn reachable_placement(builder: &WorldBuilder) -> Option<String> {
    let table = &builder.physics.table;
    let (w, h) = (
        builder.grid.width() as usize,
        builder.grid.height() as usize,
    );
    let [cx, cy] = table.grid_center;
    let mut centres: Vec<[f32; 2]> = (-40..=40)
        .flat_map(|i| (-40..=40).map(move |j| [i as f32 * 0.025, j as f32 * 0.025]))
        .filter(|[x, y]| x * x + y * y <= 1.0 && *x > 0.0)
        .collect();
    // Nearest first; ties in a fixed order, so the suggestion is always the same.
    centres.sort_by(|a, b| {
        let d = |p: &[f32; 2]| (p[0] - cx).powi(2) + (p[1] - cy).powi(2);
        d(a).total_cmp(&d(b))
            .then(a[0].total_cmp(&b[0]))
            .then(a[1].total_cmp(&b[1]))
    });
    let fits = |physics: &PhysicsConfig| {
        let world = World::new(physics, w, h, &builder.model, 0, 1).ok()?;
        let arm = ArmKinematics::new(&builder.model, physics, &world).ok()?;
        check_reach(&world, &arm, &builder.robot).ok()
    };
    for scale in [1.0f32, 0.9, 0.8, 0.7] {
        let mut physics = builder.physics.clone();
        physics.table.cell_size = table.cell_size * scale;
        if physics.validate().is_err() {
            break;
        }
        for &centre in &centres {
            physics.table.grid_center = centre;
            if fits(&physics).is_some() {
                let place = format!(
                    "physics.table.grid_center = [{:.3}, {:.3}]",
                    centre[0], centre[1]
                );
                return Some(if scale == 1.0 {
                    place
                } else {
                    format!(
                        "{place} with physics.table.cell_size = {:.3}",
                        physics.table.cell_size
                    )
                });
            }
        }
    }
    None
}

/// Everything needed to build worlds for one scene.
#[derive(Clone, Debug)]
pub struct WorldBuilder {
    pub physics: PhysicsConfig,
    pub robot: RobotConfig,
    pub model: ArmModel,
    pub grid: Grid,
}

impl WorldBuilder {
    /// The shipped arm with every default, for `grid` (reach is not checked).
    pub fn builtin(grid: Grid) -> WorldBuilder {
        WorldBuilder {
            physics: PhysicsConfig::default(),
            robot: RobotConfig::default(),
            model: ArmModel::builtin(),
            grid,
        }
    }

    /// Checks a scene's physics for a grid: the robot settings, the arm's URDF (relative to
    /// `scene_dir`), its tool and suction links, and that the arm reaches every cell.
    pub fn new(
        scene_dir: &Path,
        physics: &PhysicsConfig,
        robot: &RobotConfig,
        grid: Grid,
    ) -> Result<WorldBuilder, BuildError> {
        robot.validate().map_err(BuildError::State)?;
        physics
            .validate()
            .map_err(|e| BuildError::Physics(PhysicsError::Config(e)))?;
        // A mounted tool's links stand in for the tool and suction links from here on.
        let mut physics = physics.with_tool_links();
        physics.arm.fill_shipped();
        let standing = physics.cup.height.max(physics.sponge.size[2]);
        let model =
            ArmModel::for_config(&physics.arm, scene_dir, standing).map_err(|e| {
                match (&physics.arm.urdf, e) {
                    (
                        Some(path),
                        PhysicsError::Urdf {
                            source_name,
                            message,
                        },
                    ) => BuildError::State(format!(
                        "physics.arm.urdf = {:?}: URDF {source_name}: {message}",
                        path.display().to_string()
                    )),
                    (_, e) => BuildError::Physics(e),
                }
            })?;
        if physics.arm.ready_pose.is_empty() || physics.arm.posture.is_empty() {
            let (ready, posture) = crate::ready::work_out(&model, &physics, robot, grid)?;
            if physics.arm.ready_pose.is_empty() {
                physics.arm.ready_pose = ready;
            }
            if physics.arm.posture.is_empty() {
                physics.arm.posture = posture;
            }
        }
        let physics = &physics;
        let builder = WorldBuilder {
            physics: physics.clone(),
            robot: robot.clone(),
            model,
            grid,
        };
        let (w, h) = (grid.width() as usize, grid.height() as usize);
        let world = World::new(physics, w, h, &builder.model, 0, 1)?;
        let arm = ArmKinematics::new(&builder.model, physics, &world)?;
        if let Err(unreachable) = check_reach(&world, &arm, robot) {
            return Err(match reachable_placement(&builder) {
                Some(fix) => BuildError::State(format!("{unreachable}; {fix} reaches every cell")),
                None => unreachable,
            });
        }
        Ok(builder)
    }

    /// A world in `state` (checked with [`Grid::check`]), settled for a few steps, and the arm's
    /// kinematics.
    pub fn build(&self, state: &State) -> Result<(World, ArmKinematics), BuildError> {
        self.build_with(state, &Draw::none())
    }

    /// The variation of an episode seeded `seed` that starts in `state` (nothing varied when
    /// the scene's `[physics.variation]` is off): drawn from the seed alone.
    pub fn draw(&self, seed: u64, state: &State) -> Draw {
        let variation = &self.physics.variation;
        if variation.is_off() {
            return Draw::none();
        }
        // Its own stream, apart from the placements' and the learner's draws of the same seed.
        let mut rng = Pcg64Mcg::seed_from_u64(seed ^ VARIATION_STREAM);
        let (w, h) = (self.grid.width() as usize, self.grid.height() as usize);
        let layout = TableLayout::new(w, h, &self.physics.table);
        let standing = |object, cell: u8| (state.held != Some(object)).then_some(cell as usize);
        let cells = [
            standing(tabletop_grid::Object::Cup, state.cup),
            standing(tabletop_grid::Object::Sponge, state.sponge),
        ];
        variation.draw(
            &mut rng,
            &self.physics,
            &layout,
            cells,
            self.physics.arm.ready_pose.len(),
        )
    }

    /// How far from a cell's centre an object's centre still reads as on that cell: the
    /// robot's tolerance, or, when placements vary, anywhere over the cell.
    pub fn cell_tolerance(&self) -> Real {
        if self.physics.variation.placement > 0.0 {
            let half_diagonal = self.physics.table.cell_size * std::f32::consts::FRAC_1_SQRT_2;
            self.robot.cell_tolerance.max(half_diagonal)
        } else {
            self.robot.cell_tolerance
        }
    }

    /// [`WorldBuilder::build`] with `draw`'s placements, masses, frictions, fragility and arm
    /// start.
    pub fn build_with(
        &self,
        state: &State,
        draw: &Draw,
    ) -> Result<(World, ArmKinematics), BuildError> {
        self.grid
            .check(state)
            .map_err(|e| BuildError::State(e.to_string()))?;
        let (w, h) = (self.grid.width() as usize, self.grid.height() as usize);
        // Objects start on their cells; a held one is moved onto the tool below.
        let (cup, sponge) = (state.cup as usize, state.sponge as usize);
        let parked = |cell: usize, other: usize| {
            if cell == other {
                (cell + 1) % (w * h)
            } else {
                cell
            }
        };
        let varied;
        let physics = if *draw == Draw::none() {
            &self.physics
        } else {
            varied = draw.applied_to(&self.physics);
            &varied
        };
        let mut world = World::new(physics, w, h, &self.model, cup, parked(sponge, cup))?;
        let arm = ArmKinematics::new(&self.model, physics, &world)?;
        let seed: Vec<f64> = world.arm().targets().iter().map(|&q| q as f64).collect();
        let hover = above_cell(&world, state.arm as usize, self.robot.hover_height);
        let q = arm
            .solve(hover, self.robot.tool_yaw, &seed)
            .map_err(|error| BuildError::Unreachable {
                cell: state.arm as usize,
                width: w,
                height: h,
                what: "hover",
                target: [hover.x, hover.y, hover.z],
                error,
            })?;
        // The arm starts off its pose by the drawn noise (the motors clamp it to the limits).
        let start: Vec<Real> = q
            .iter()
            .enumerate()
            .map(|(i, &v)| match draw.arm_noise.get(i) {
                Some(noise) => v as Real + noise,
                None => v as Real,
            })
            .collect();
        world.set_arm_positions(&start);
        // The held object onto the tool, then the other one onto its cell (it may share the
        // arm's cell, below the held one).
        let held = state.held.map(physics_object);
        if let Some(object) = held {
            world.attach(object);
        }
        for (object, cell) in [(Object::Cup, cup), (Object::Sponge, sponge)] {
            if held != Some(object) {
                let (offset, yaw) = draw.placement(object == Object::Cup);
                world.place_at(object, cell, offset, yaw);
            }
        }
        for cell in 0..w * h {
            world.set_dirty(cell, state.is_dirty(cell as u8));
        }
        // Let contacts settle before anything reads the world.
        world.run_for(0.05)?;
        Ok((world, arm))
    }
}
