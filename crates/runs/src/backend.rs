//! The environment a command runs on: the grid rules or the physics.

use anyhow::{Result, anyhow, bail};
use tabletop_grid::{Action, ActionMask, Env, Grid, GridEnv, State, StateCode, Step};
use tabletop_robot::PhysicsEnv;

use crate::scene_file::LoadedScene;
use crate::sensing::{Eyes, Sensing, SharedSight};

/// Accepted values of `--backend`.
pub const BACKENDS: [&str; 2] = ["grid", "physics"];

/// Either backend behind one [`Env`].
pub enum AnyEnv {
    Grid(GridEnv),
    Physics(Box<PhysicsEnv>),
    /// The physics, keeping what the arm sensed (its cameras' frames, the variation drawn,
    /// what broke).
    Sensing(Box<Sensing>),
}

impl AnyEnv {
    /// The `backend` environment of `scene`, episodes truncated after `max_steps`.
    pub fn new(backend: &str, scene: &LoadedScene, max_steps: u32) -> Result<AnyEnv> {
        match backend {
            "grid" => Ok(AnyEnv::Grid(GridEnv::new(scene.scene, max_steps))),
            "physics" => {
                let builder = scene.physics()?;
                let env = PhysicsEnv::new(builder, scene.scene, max_steps)
                    .map_err(|e| anyhow!("scene {}: {e}", scene.source))?;
                Ok(AnyEnv::Physics(Box::new(env)))
            }
            other => bail!("unknown backend `{other}`: expected grid or physics"),
        }
    }
}

impl AnyEnv {
    /// The physics environment under either physics variant.
    pub fn physics(&self) -> Option<&PhysicsEnv> {
        match self {
            AnyEnv::Grid(_) => None,
            AnyEnv::Physics(e) => Some(e),
            AnyEnv::Sensing(e) => Some(e.physics()),
        }
    }

    pub fn physics_mut(&mut self) -> Option<&mut PhysicsEnv> {
        match self {
            AnyEnv::Grid(_) => None,
            AnyEnv::Physics(e) => Some(e),
            AnyEnv::Sensing(e) => Some(e.physics_mut()),
        }
    }

    /// The physics environment of `scene`, sensing with `eyes` (none: it still keeps the
    /// variation drawn and what broke), and what it senses.
    pub fn sensing(
        scene: &LoadedScene,
        max_steps: u32,
        eyes: Option<Eyes>,
    ) -> Result<(AnyEnv, SharedSight)> {
        let AnyEnv::Physics(env) = AnyEnv::new("physics", scene, max_steps)? else {
            unreachable!("the physics backend builds a physics environment")
        };
        let sensing = Sensing::new(env, eyes);
        let sight = sensing.sight();
        Ok((AnyEnv::Sensing(Box::new(sensing)), sight))
    }
}

impl Env for AnyEnv {
    fn grid(&self) -> &Grid {
        match self {
            AnyEnv::Grid(e) => e.grid(),
            AnyEnv::Physics(e) => e.grid(),
            AnyEnv::Sensing(e) => e.grid(),
        }
    }

    fn reset(&mut self, seed: u64) -> StateCode {
        match self {
            AnyEnv::Grid(e) => e.reset(seed),
            AnyEnv::Physics(e) => e.reset(seed),
            AnyEnv::Sensing(e) => e.reset(seed),
        }
    }

    fn reset_to(&mut self, seed: u64, start: &State) -> Result<StateCode, String> {
        match self {
            AnyEnv::Grid(e) => e.reset_to(seed, start),
            AnyEnv::Physics(e) => e.reset_to(seed, start),
            AnyEnv::Sensing(e) => e.reset_to(seed, start),
        }
    }

    #[inline]
    fn step(&mut self, action: Action) -> Step {
        match self {
            AnyEnv::Grid(e) => e.step(action),
            AnyEnv::Physics(e) => e.step(action),
            AnyEnv::Sensing(e) => e.step(action),
        }
    }

    fn action_mask(&self) -> ActionMask {
        match self {
            AnyEnv::Grid(e) => e.action_mask(),
            AnyEnv::Physics(e) => e.action_mask(),
            AnyEnv::Sensing(e) => e.action_mask(),
        }
    }
}
