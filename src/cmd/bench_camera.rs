//! `tabletop bench camera`: frames per second of each image kind, at 84², 128² and 256², on the
//! shipped arm's 3x1 scene and the Panda's, on one thread and on all.

use std::time::Instant;

use anyhow::{Result, anyhow};
use serde::Serialize;
use tabletop_camera::{Frame, Images, Renderer};
use tabletop_runs::LoadedScene;

use crate::scene_file::{self, paper_scene};

/// The Panda's scene, in the checkout this binary was built from.
const PANDA_SCENE: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/panda-3x1.toml");
pub const SIDES: [u32; 3] = [84, 128, 256];

#[derive(Serialize)]
struct CameraCase {
    scene: String,
    camera: String,
    width: u32,
    height: u32,
    image: &'static str,
    threads: usize,
    frames: u64,
    seconds: f64,
    frames_per_second: f64,
}

/// The camera measured, so that a peer can place its own where ours is.
#[derive(Serialize)]
struct CameraPlacement {
    scene: String,
    name: String,
    eye: [f32; 3],
    target: [f32; 3],
    up: [f32; 3],
    fov_degrees: f32,
}

#[derive(Serialize)]
struct CameraReport {
    benchmark: &'static str,
    cameras: Vec<CameraPlacement>,
    cases: Vec<CameraCase>,
}

/// Renders the `front` camera of each scene's start state (the arm at its ready pose over the
/// table) back to back for `seconds` per case.
pub fn run(scene: Option<&std::path::Path>, seconds: f64, json: bool) -> Result<()> {
    let scenes: Vec<LoadedScene> = match scene {
        Some(path) => vec![scene_file::load(path)?],
        None => {
            let mut scenes = vec![paper_scene("3x1")?];
            if std::path::Path::new(PANDA_SCENE).is_file() {
                scenes.push(scene_file::load(std::path::Path::new(PANDA_SCENE))?);
            }
            scenes
        }
    };
    let all = std::thread::available_parallelism().map_or(1, |n| n.get());
    let threads: Vec<usize> = if all > 1 { vec![1, all] } else { vec![1] };
    let kinds = [
        ("rgb", Images::RGB),
        ("depth", Images::DEPTH),
        ("segmentation", Images::SEGMENTATION),
    ];
    let mut report = CameraReport {
        benchmark: "camera",
        cameras: Vec::new(),
        cases: Vec::new(),
    };
    for loaded in &scenes {
        let builder = loaded.physics()?;
        let scene_error = |e: &dyn std::fmt::Display| anyhow!("scene {}: {e}", loaded.source);
        let (world, _) = builder
            .build(&loaded.scene.initial_state(0))
            .map_err(|e| scene_error(&e))?;
        let base = Renderer::new(&world, &builder.model).map_err(|e| scene_error(&e))?;
        let front = base.camera("front").map_err(|e| scene_error(&e))?;
        let config = base.cameras()[front].config().clone();
        report.cameras.push(CameraPlacement {
            scene: loaded.source.clone(),
            name: config.name.clone(),
            eye: config.eye,
            target: config.target,
            up: config.up,
            fov_degrees: config.fov_degrees,
        });
        for side in SIDES {
            let mut camera = config.clone();
            (camera.width, camera.height) = (side, side);
            let renderer = base.with_cameras(&[camera]).map_err(|e| scene_error(&e))?;
            for &(image, images) in &kinds {
                for &n in &threads {
                    let mut renderer = renderer
                        .clone()
                        .with_threads(n)
                        .map_err(|e| scene_error(&e))?;
                    let mut frame = Frame::default();
                    renderer.render_into(&world, 0, images, &mut frame);
                    let (mut frames, started) = (0u64, Instant::now());
                    while started.elapsed().as_secs_f64() < seconds {
                        renderer.render_into(&world, 0, images, &mut frame);
                        frames += 1;
                    }
                    let elapsed = started.elapsed().as_secs_f64();
                    report.cases.push(CameraCase {
                        scene: loaded.source.clone(),
                        camera: config.name.clone(),
                        width: side,
                        height: side,
                        image,
                        threads: n,
                        frames,
                        seconds: elapsed,
                        frames_per_second: frames as f64 / elapsed,
                    });
                }
            }
        }
    }
    if json {
        outln!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        for c in &report.cases {
            outln!(
                "{} {} {}x{} {}: {:.0} frames/s on {} thread(s)",
                c.scene,
                c.camera,
                c.width,
                c.height,
                c.image,
                c.frames_per_second,
                c.threads
            );
        }
    }
    Ok(())
}
