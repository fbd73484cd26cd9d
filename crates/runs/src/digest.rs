//! A digest of everything the physics computes along a fixed run: every body's pose and
//! velocity, bit for bit, after every physics step. Two builds that give the same digest step
//! the same physics to the last bit; a change meant only to be faster (the multibody patch to
//! rapier, say) is checked this way against the build before it.

use anyhow::{Result, anyhow};
use rand::{RngExt, SeedableRng};
use serde::Serialize;
use std::sync::{Arc, Mutex};
use tabletop_grid::{Env, Status};
use tabletop_physics::World;

use crate::scene_file::LoadedScene;

/// What a fixed run did, and the digest of its physics.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Digest {
    pub scene: String,
    /// Grid actions carried out (none for the arm-moving run).
    pub actions: usize,
    pub failures: usize,
    pub physics_steps: u64,
    /// FNV-1a over every body's pose and velocity bits after every step, as 16 hex digits.
    pub digest: String,
}

/// FNV-1a over 64 bits: stable across builds and toolchains, unlike `DefaultHasher`.
struct Fnv(u64);

impl Fnv {
    fn new() -> Fnv {
        Fnv(0xcbf2_9ce4_8422_2325)
    }

    fn world(&mut self, world: &World) {
        for (_, body) in world.physics().bodies.iter() {
            let (p, v) = (body.position(), body.vels());
            let (t, r) = (p.translation, p.rotation);
            for x in [t.x, t.y, t.z, r.x, r.y, r.z, r.w] {
                self.word(x.to_bits());
            }
            for x in [
                v.linvel.x, v.linvel.y, v.linvel.z, v.angvel.x, v.angvel.y, v.angvel.z,
            ] {
                self.word(x.to_bits());
            }
        }
    }

    fn word(&mut self, word: u32) {
        for byte in word.to_le_bytes() {
            self.0 = (self.0 ^ byte as u64).wrapping_mul(0x100_0000_01b3);
        }
    }
}

/// `episodes` episodes of uniformly random grid actions (seed 7, at most 30 steps each) on
/// the physics backend.
pub fn random_episodes(loaded: &LoadedScene, episodes: u64) -> Result<Digest> {
    let grid = loaded.scene.grid;
    let mut env = tabletop_robot::PhysicsEnv::new(loaded.physics()?, loaded.scene, 30)
        .map_err(|e| anyhow!("{}: {e}", loaded.source))?;
    let fnv = Arc::new(Mutex::new((Fnv::new(), 0u64)));
    let into_hooks = fnv.clone();
    env.set_hooks(Some(Box::new(move || {
        let fnv = into_hooks.clone();
        Box::new(move |world: &World| {
            let mut fnv = fnv.lock().expect("one thread");
            fnv.0.world(world);
            fnv.1 += 1;
        })
    })));
    let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(7);
    let (mut actions, mut failures) = (0, 0);
    for episode in 0..episodes {
        env.reset(episode);
        loop {
            let step = env.step(grid.actions()[rng.random_range(0..grid.action_count())]);
            actions += 1;
            failures += (step.info.status == Status::Failed) as usize;
            if step.terminated || step.truncated {
                break;
            }
        }
    }
    let (fnv, physics_steps) = &*fnv.lock().expect("one thread");
    Ok(Digest {
        scene: loaded.source.clone(),
        actions,
        failures,
        physics_steps: *physics_steps,
        digest: format!("{:016x}", fnv.0),
    })
}

/// The joint targets of the "arm moving" case at `step`: every joint ±0.3 rad around `ready`,
/// at 0.5 Hz (what `tabletop bench physics` times and [`arm_moving`] digests).
pub fn swing(ready: &[f32], step: u64, dt: f64) -> Vec<f32> {
    let phase = (step as f64 * dt * std::f64::consts::PI).sin() as f32;
    ready.iter().map(|q| q + 0.3 * phase).collect()
}

/// `tabletop bench physics`'s "arm moving" case for `steps` steps (every joint ±0.3 rad around
/// the ready pose at 0.5 Hz): a fixed amount of stepping, for an instruction count, say.
pub fn arm_moving(loaded: &LoadedScene, steps: u64) -> Result<Digest> {
    let state = loaded.scene.initial_state(0);
    let (mut world, _) = loaded
        .physics()?
        .build(&state)
        .map_err(|e| anyhow!("{}: {e}", loaded.source))?;
    let ready: Vec<f32> = world.arm().targets().to_vec();
    let dt = world.time_step() as f64;
    let mut fnv = Fnv::new();
    for step in 0..steps {
        world.set_joint_targets(&swing(&ready, step, dt));
        world.step()?;
        fnv.world(&world);
    }
    Ok(Digest {
        scene: loaded.source.clone(),
        actions: 0,
        failures: 0,
        physics_steps: steps,
        digest: format!("{:016x}", fnv.0),
    })
}
