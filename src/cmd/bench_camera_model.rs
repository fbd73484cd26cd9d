//! `tabletop bench affordances --model CNN`: what a camera model costs a physics step (a grid
//! action carried out by the primitives): the primitives alone, rendering the model's cameras,
//! and the model's forward pass on those frames, each per action.

use std::path::Path;
use std::time::Instant;

use anyhow::Result;
use rand::{RngExt, SeedableRng};
use serde::Serialize;
use tabletop_grid::Env;
use tabletop_models::{AffordanceModel, SeenImages};
use tabletop_runs::backend::AnyEnv;
use tabletop_runs::sensing::Eyes;

use crate::scene_file::paper_scene;

#[derive(Serialize)]
struct CameraModelReport {
    benchmark: String,
    model: String,
    scene: String,
    cameras: Vec<String>,
    actions: u64,
    /// Wall milliseconds per grid action, the world rebuilt at resets included.
    primitives_ms: f64,
    /// Rendering the model's cameras after each action.
    render_ms: f64,
    /// The network's forward pass on one moment's frames.
    inference_ms: f64,
    /// Inference over the whole of a step with the camera shield, the three parts above
    /// (target: at most 0.2).
    inference_share: f64,
    /// Grid actions per second with the camera shield (primitives, frames and inference), as
    /// the sensing run went.
    actions_per_second: f64,
    /// Without cameras or a model.
    plain_actions_per_second: f64,
}

/// The same seeded uniformly random actions twice, on the physics without eyes and on the
/// physics rendering the model's cameras (the same world, so the same trajectory), the model
/// asked about every frame of the second.
pub fn run(
    path: &Path,
    model: &AffordanceModel,
    scene: Option<&Path>,
    seconds: f64,
    json: bool,
) -> Result<()> {
    let loaded = match scene {
        Some(path) => crate::scene_file::load(path)?,
        None => paper_scene("3x1")?,
    };
    let renderer = loaded.renderer(&loaded.physics()?)?;
    let eyes = Eyes::for_model(&renderer, model.cameras(), &path.display().to_string())?;
    let cameras = eyes
        .renderer
        .camera_names()
        .iter()
        .map(|s| s.to_string())
        .collect();
    let grid = loaded.scene.grid;
    // Actions for at least `seconds` of the plain physics, then the same ones with eyes.
    let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(0);
    let mut plain = AnyEnv::new("physics", &loaded, 100)?;
    let mut episodes: Vec<Vec<tabletop_grid::Action>> = Vec::new();
    let started = Instant::now();
    while started.elapsed().as_secs_f64() < seconds || episodes.is_empty() {
        let seed = episodes.len() as u64;
        plain.reset(seed);
        let mut actions = Vec::new();
        loop {
            let action = grid.actions()[rng.random_range(0..grid.action_count())];
            actions.push(action);
            let step = plain.step(action);
            if step.terminated || step.truncated {
                break;
            }
        }
        episodes.push(actions);
    }
    let plain_seconds = started.elapsed().as_secs_f64();
    let actions: u64 = episodes.iter().map(|e| e.len() as u64).sum();
    // Renders again what the sensing environment rendered, to time the frames on their own.
    let (mut renderer, images) = (eyes.renderer.clone(), eyes.images);
    let mut scratch = tabletop_camera::Frame::default();
    let (mut sensing, sight) = AnyEnv::sensing(&loaded, 100, Some(eyes))?;
    let mut network = model.moment_network()?;
    let (mut sensing_seconds, mut inference_seconds, mut render_seconds) = (0.0, 0.0, 0.0);
    for (seed, episode) in episodes.iter().enumerate() {
        let started = Instant::now();
        let mut state = sensing.reset(seed as u64);
        sensing_seconds += started.elapsed().as_secs_f64();
        for &action in episode {
            let started = Instant::now();
            {
                let sight = sight.lock();
                let seen: Vec<SeenImages<'_>> = sight
                    .frames
                    .iter()
                    .map(|f| SeenImages {
                        rgb: &f.rgb,
                        depth: &f.depth,
                        segmentation: &f.segmentation,
                    })
                    .collect();
                let held = grid.decode_fields(state).held;
                std::hint::black_box(network.failure_probabilities(&seen, held));
            }
            inference_seconds += started.elapsed().as_secs_f64();
            let started = Instant::now();
            let step = sensing.step(action);
            sensing_seconds += started.elapsed().as_secs_f64();
            state = step.observation;
            if let Some(world) = sensing.physics().and_then(|p| p.world()) {
                let started = Instant::now();
                for camera in 0..renderer.cameras().len() {
                    renderer.render_into(world, camera, images, &mut scratch);
                }
                render_seconds += started.elapsed().as_secs_f64();
            }
        }
    }
    let per = |s: f64| 1e3 * s / actions as f64;
    let shielded = sensing_seconds + inference_seconds;
    let report = CameraModelReport {
        benchmark: "affordances".into(),
        model: path.display().to_string(),
        scene: loaded.source.clone(),
        cameras,
        actions,
        primitives_ms: per(plain_seconds),
        render_ms: per(render_seconds),
        inference_ms: per(inference_seconds),
        inference_share: inference_seconds / (plain_seconds + render_seconds + inference_seconds),
        actions_per_second: actions as f64 / shielded,
        plain_actions_per_second: actions as f64 / plain_seconds,
    };
    if json {
        outln!("{}", serde_json::to_string_pretty(&report)?);
        return Ok(());
    }
    outln!(
        "cnn model {} on {} ({} grid actions, cameras {}): per action {:.2} ms primitives, {:.2} ms rendering, {:.2} ms inference",
        report.model,
        report.scene,
        report.actions,
        report.cameras.join(", "),
        report.primitives_ms,
        report.render_ms,
        report.inference_ms
    );
    outln!(
        "inference is {:.1}% of a step with the camera shield: {:.0} grid actions/s (without cameras: {:.0}/s)",
        100.0 * report.inference_share,
        report.actions_per_second,
        report.plain_actions_per_second
    );
    Ok(())
}
