//! Prints the physics digest (`tabletop_runs::digest`) of fixed runs: random grid actions on
//! each scene given (the shipped 3x1 and 2x2 and the Panda's 2x2 by default), or the bench's
//! "arm moving" case. Run it on two builds to check that they step the same physics to the bit;
//! under callgrind, `--arm-moving` counts a step's instructions.
//!
//!     cargo run --release --example physics_digest -- [--episodes N] [SCENE…]
//!     cargo run --release --example physics_digest -- --arm-moving STEPS [SCENE]

use std::path::PathBuf;

use anyhow::{Result, anyhow};
use tabletop_runs::{digest, scene_file};

fn main() -> Result<()> {
    let mut args: Vec<String> = std::env::args().skip(1).collect();
    let mut take = |flag: &str| -> Result<Option<u64>> {
        let Some(i) = args.iter().position(|a| a == flag) else {
            return Ok(None);
        };
        let n = args.get(i + 1).and_then(|n| n.parse().ok());
        args.drain(i..(i + 2).min(args.len()));
        n.map(Some)
            .ok_or_else(|| anyhow!("{flag} takes a whole number"))
    };
    let episodes = take("--episodes")?.unwrap_or(20);
    let arm_moving = take("--arm-moving")?;
    let scenes: Vec<PathBuf> = match args.is_empty() {
        true => [
            "scenes/3x1.toml",
            "scenes/2x2.toml",
            "scenes/panda-2x2.toml",
        ]
        .iter()
        .map(PathBuf::from)
        .collect(),
        false => args.iter().map(PathBuf::from).collect(),
    };
    for path in &scenes {
        let loaded = scene_file::load(path)?;
        let run = match arm_moving {
            Some(steps) => digest::arm_moving(&loaded, steps)?,
            None => digest::random_episodes(&loaded, episodes)?,
        };
        println!(
            "{}: {} actions, {} failed, {} physics steps: digest {}",
            run.scene, run.actions, run.failures, run.physics_steps, run.digest
        );
        if arm_moving.is_some() {
            break;
        }
    }
    Ok(())
}
