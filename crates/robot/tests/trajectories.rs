//! Long episodes in physics stay in step with the grid rules: the same actions from the same
//! start give the same observations, rewards and ends, step after step (small offsets left by
//! one primitive must not add up to a different grid state).

use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64Mcg;
use tabletop_grid::{Env, GridEnv, Scene};
use tabletop_physics::PhysicsConfig;
use tabletop_robot::{PhysicsEnv, RobotConfig, WorldBuilder};

fn episodes_agree(scene: Scene, episodes: u64, max_steps: u32) {
    let builder = WorldBuilder::new(
        std::path::Path::new("."),
        &PhysicsConfig::default(),
        &RobotConfig::default(),
        scene.grid,
    )
    .unwrap();
    let mut physics = PhysicsEnv::new(builder, scene, max_steps).unwrap();
    let mut grid = GridEnv::new(scene, max_steps);
    let mut rng = Pcg64Mcg::seed_from_u64(11);
    let actions = scene.grid.actions();
    for episode in 0..episodes {
        assert_eq!(physics.reset(episode), grid.reset(episode));
        for step in 0..max_steps {
            // Mostly safe actions, so that episodes run long.
            let safe = grid.action_mask();
            let action = if rng.random_bool(0.9) && !safe.is_empty() {
                safe.nth(rng.random_range(0..safe.len() as u32) as usize)
                    .unwrap()
            } else {
                actions[rng.random_range(0..actions.len())]
            };
            let (p, g) = (physics.step(action), grid.step(action));
            assert_eq!(p, g, "episode {episode}, step {step}, {action}");
            if g.terminated || g.truncated {
                break;
            }
        }
    }
}

#[test]
fn random_3x1_episodes_run_the_same_in_physics_and_by_the_rules() {
    episodes_agree(Scene::paper(3, 1).unwrap(), 6, 60);
}

#[test]
fn random_2x2_episodes_run_the_same_in_physics_and_by_the_rules() {
    episodes_agree(Scene::paper(2, 2).unwrap(), 4, 60);
}
