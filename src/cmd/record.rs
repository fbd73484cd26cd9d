//! `tabletop record`: a policy played greedily in physics, recorded for rerun's viewer.

use std::path::PathBuf;

use anyhow::{Result, anyhow, bail};
use clap::Args;
use tabletop_camera::Images;
use tabletop_grid::Env;
use tabletop_record::{GridStepLog, Recorder};
use tabletop_robot::PhysicsEnv;
use tabletop_runs::GreedyPolicy;

use crate::output::TempFile;
use crate::scene_file;

#[derive(Args)]
pub struct RecordArgs {
    /// Scene file, such as scenes/3x1.toml.
    #[arg(long)]
    scene: PathBuf,
    /// A Q-table checkpoint, such as runs/NAME/q.bin (the config.toml beside it, if any, gives
    /// the method, so that a shielded policy keeps its shield and the recording shows its
    /// afforded sets).
    #[arg(long)]
    policy: PathBuf,
    /// Episodes to record.
    #[arg(long, default_value_t = 3, value_parser = clap::value_parser!(u32).range(1..))]
    episodes: u32,
    /// Steps after which an episode is truncated.
    #[arg(long, default_value_t = 100, value_parser = clap::value_parser!(u32).range(1..))]
    max_steps: u32,
    /// Seed of tie-breaking and random placements.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Frames per simulated second.
    #[arg(long, default_value_t = 30.0)]
    rate: f64,
    /// Recording file (`.rrd`).
    #[arg(long, conflicts_with_all = ["connect", "spawn"], required_unless_present_any = ["connect", "spawn"])]
    out: Option<PathBuf>,
    /// Stream to a running viewer instead (at URL, or rerun's default address).
    #[arg(long, num_args = 0..=1, default_missing_value = "")]
    connect: Option<String>,
    /// Start a viewer (the `rerun` executable on the PATH) and stream to it.
    #[arg(long)]
    spawn: bool,
    /// Replace --out if it exists.
    #[arg(long)]
    force: bool,
    /// Log the scene's cameras too: each one's pose at every frame (its frustum in the 3D
    /// view) and its RGB, depth and segmentation images at every grid step.
    #[arg(long)]
    cameras: bool,
}

pub fn run(args: RecordArgs) -> Result<()> {
    if !(args.rate > 0.0 && args.rate.is_finite()) {
        bail!(
            "--rate {} is out of range: expected a positive number of frames per second",
            args.rate
        );
    }
    let loaded = scene_file::load(&args.scene)?;
    let mut policy = GreedyPolicy::load(&args.policy, &loaded, args.seed)?;
    let builder = loaded.physics()?;
    let mut env = PhysicsEnv::new(builder.clone(), loaded.scene, args.max_steps)
        .map_err(|e| anyhow!("scene {}: {e}", loaded.source))?;
    // Held until the recording is in place: a second run on the same file is refused.
    let _lock = args
        .out
        .as_deref()
        .map(|out| crate::output::claim_new_file(out, args.force))
        .transpose()?;
    // A file is written under a temporary name and moved into place once complete.
    let file = args.out.as_deref().map(TempFile::new);
    let recorder = match (&file, &args.connect, args.spawn) {
        (Some(file), _, _) => Recorder::save(file.temp(), args.rate),
        (None, Some(url), _) => {
            Recorder::connect((!url.is_empty()).then_some(url.as_str()), args.rate)
        }
        _ => Recorder::spawn(args.rate),
    }?;
    let recorder = if args.cameras {
        let renderer = loaded.renderer(&builder)?;
        recorder.with_cameras(renderer, Images::ALL)?
    } else {
        recorder
    };
    let hooks = recorder.clone();
    env.set_hooks(Some(Box::new(move || hooks.frame_hook())));

    let grid = loaded.scene.grid;
    let mut global_step = 0u64;
    let mut outcomes = Vec::new();
    for episode in 0..args.episodes {
        let mut s = env.reset(args.seed.wrapping_add(episode as u64));
        let world = env.world().expect("reset built a world");
        if episode == 0 {
            recorder.log_scene(world, &builder.model)?;
        }
        recorder.start_episode(episode, world)?;
        let mut ret = 0.0;
        for step in 0.. {
            let decision = policy.decide(s);
            let action = decision.action;
            global_step += 1;
            recorder.begin_step(global_step);
            let result = env.step(action);
            ret += result.reward as f64;
            let outcome = match &result.info.truncation {
                Some(why) => format!("truncated ({why})"),
                None => result.info.effect.name(),
            };
            recorder.log_grid_step(
                global_step,
                &GridStepLog {
                    episode,
                    step,
                    action: action.name(),
                    reward: result.reward,
                    ret,
                    q_values: grid
                        .actions()
                        .iter()
                        .map(|a| (a.name(), decision.q[a.index()]))
                        .collect(),
                    afforded: grid
                        .actions()
                        .iter()
                        .map(|&a| (a.name(), decision.afforded.contains(a)))
                        .collect(),
                    outcome,
                },
            )?;
            if result.terminated || result.truncated {
                outcomes.push(format!(
                    "{:?} after {} steps, return {ret:+.2}",
                    result.info.status,
                    step + 1
                ));
                break;
            }
            s = result.observation;
        }
    }
    if let (Some(file), Some(out)) = (file, &args.out) {
        // Ended and checked before it is moved into place: never a torn file under its name.
        recorder
            .finish()
            .map_err(|e| anyhow!("{}: {e}", out.display()))?;
        file.commit()?;
    } else {
        recorder.flush();
    }
    let target = match (&args.out, &args.connect) {
        (Some(out), _) => out.display().to_string(),
        (None, Some(_)) => "the viewer".into(),
        _ => "a spawned viewer".into(),
    };
    outln!(
        "recorded {} episodes ({} frames, {} grid steps) of {} on {} to {target}: {}",
        args.episodes,
        recorder.frames(),
        global_step,
        policy.source,
        loaded.source,
        outcomes.join("; ")
    );
    Ok(())
}
