//! The environment a command runs on: the grid rules or the physics.

use anyhow::{Result, anyhow, bail};
use tabletop_grid::{Action, ActionMask, Env, Grid, GridEnv, StateCode, Step};
use tabletop_robot::PhysicsEnv;

use crate::scene_file::LoadedScene;

/// Accepted values of `--backend`.
pub const BACKENDS: [&str; 2] = ["grid", "physics"];

/// Either backend behind one [`Env`].
pub enum AnyEnv {
    Grid(GridEnv),
    Physics(Box<PhysicsEnv>),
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

impl Env for AnyEnv {
    fn grid(&self) -> &Grid {
        match self {
            AnyEnv::Grid(e) => e.grid(),
            AnyEnv::Physics(e) => e.grid(),
        }
    }

    fn reset(&mut self, seed: u64) -> StateCode {
        match self {
            AnyEnv::Grid(e) => e.reset(seed),
            AnyEnv::Physics(e) => e.reset(seed),
        }
    }

    #[inline]
    fn step(&mut self, action: Action) -> Step {
        match self {
            AnyEnv::Grid(e) => e.step(action),
            AnyEnv::Physics(e) => e.step(action),
        }
    }

    fn action_mask(&self) -> ActionMask {
        match self {
            AnyEnv::Grid(e) => e.action_mask(),
            AnyEnv::Physics(e) => e.action_mask(),
        }
    }
}
