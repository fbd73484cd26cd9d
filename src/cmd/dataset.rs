//! `tabletop dataset`: the paper's affordance dataset, `(state, action) → (failed, next_state)`,
//! one row per step of SARSA training. On the grid a CSV file; on the physics backend a folder
//! (`tabletop_runs::physical_dataset`) with the physics' reasons, the variation drawn and, with
//! `--cameras`, the frames each action was chosen from, resumable like a training run.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use anyhow::{Result, anyhow, bail};
use clap::Args;
use tabletop_camera::Images;
use tabletop_learn::{EpisodeRecord, Observer};
use tabletop_runs::dataset::Rows;
use tabletop_runs::output::write_atomic;
use tabletop_runs::physical_dataset::{
    COLLECTION_FILE, Collection, MANIFEST_FILE, Manifest, PhysicalRows, RUN_DIR, read_collection,
};
use tabletop_runs::sensing::Eyes;
use tabletop_runs::train::{CONFIG_FILE, SUMMARY_FILE};
use tabletop_runs::{LoadedScene, RunConfig, TrainingRun};

use crate::backend::AnyEnv;
use crate::config::LearnArgs;
use crate::output::{OutputLock, claim_new_file, prepare_dir};
use crate::progress::{EpisodeBar, bar};

#[derive(Args)]
pub struct DatasetArgs {
    #[command(flatten)]
    learn: LearnArgs,
    /// Output: a CSV file on the grid backend, a folder on the physics backend.
    #[arg(long)]
    out: PathBuf,
    /// Replace --out if it exists.
    #[arg(long)]
    force: bool,
    /// Physics: go on with the unfinished dataset in --out (after Ctrl-C or a kill).
    #[arg(long, conflicts_with = "force")]
    resume: bool,
    /// Physics: keep each row's frames from these cameras of the scene (comma-separated; with
    /// no names, every camera of the scene).
    #[arg(long, num_args = 0.., value_delimiter = ',')]
    cameras: Option<Vec<String>>,
    /// The images kept of each camera: rgb, depth, segmentation.
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "depth,segmentation",
        requires = "cameras"
    )]
    images: Vec<String>,
    /// Render each camera at this many pixels a side (its field of view kept) instead of the
    /// scene's size.
    #[arg(long, requires = "cameras", value_parser = clap::value_parser!(u32).range(8..=1024))]
    camera_size: Option<u32>,
    /// Physics: save rows, frames and the run every this many episodes.
    #[arg(long, default_value_t = 10, value_parser = clap::value_parser!(u32).range(1..))]
    checkpoint_every: u32,
}

pub fn run(args: DatasetArgs) -> Result<()> {
    if args.resume || args.learn.backend == "physics" {
        return run_physics(args);
    }
    if args.cameras.is_some() {
        bail!("--cameras needs --backend physics: the grid backend has no cameras");
    }
    let (loaded, spec) = args.learn.resolve(0)?;
    if tabletop_runs::camera_source::camera_model(&spec.method)?.is_some() {
        bail!("a camera model reads what the arm sees: it needs --backend physics");
    }
    let mut env = AnyEnv::new(&args.learn.backend, &loaded, spec.max_steps)?;
    // Held until the file is in place: a second `dataset` on the same file is refused.
    let _lock = claim_new_file(&args.out, args.force)?;
    let progress = bar(spec.episodes as u64, "episodes");
    let mut bar_of_rows = EpisodeBar(progress.clone());
    let mut rows = Rows::new(
        loaded.scene.grid,
        Some(Box::new(move |r: &EpisodeRecord| bar_of_rows.on_episode(r))),
    );
    let result = spec.run_on(&mut env, &mut rows);
    progress.finish_and_clear();
    write_atomic(&args.out, rows.csv.as_bytes())?;
    let steps: u64 = result.records.iter().map(|r| r.steps as u64).sum();
    outln!(
        "wrote {}: {steps} rows from {} episodes on {} ({} failed steps)",
        args.out.display(),
        spec.episodes,
        loaded.source,
        rows.failed
    );
    Ok(())
}

/// A physical dataset in its folder: the run that collects it in `run/`, its rows and frames
/// saved with each of the run's checkpoints.
fn run_physics(args: DatasetArgs) -> Result<()> {
    let dir = args.out.clone();
    let run_dir = dir.join(RUN_DIR);
    let lock = OutputLock::acquire(&dir)?;
    let (mut run, collection) = if args.resume {
        if dir.join(MANIFEST_FILE).exists() {
            bail!(
                "{} holds a complete dataset ({MANIFEST_FILE} exists): nothing to resume",
                dir.display()
            );
        }
        let collection = read_collection(&dir)?;
        if run_dir.join(SUMMARY_FILE).exists() {
            // Killed after its run ended, before its manifest: every row and shard is saved.
            let _ = TrainingRun::resume(&run_dir); // tidies a checkpoint the kill left
            let config = RunConfig::read(&run_dir.join(CONFIG_FILE))?;
            let scene = config.loaded_scene()?;
            let rows = PhysicalRows::open(
                &dir,
                scene.scene.grid,
                Default::default(),
                collection.clone(),
                config.episodes,
                None,
            )?;
            return write_manifest(&dir, &scene, &rows, collection, config.episodes);
        }
        (TrainingRun::resume(&run_dir)?, collection)
    } else {
        let (loaded, spec) = args.learn.resolve(0)?;
        let eyes = match &args.cameras {
            None => None,
            Some(names) => {
                let images = Images::parse(args.images.iter().map(String::as_str))
                    .map_err(|e| anyhow!("--images: {e}"))?;
                let renderer = loaded.renderer(&loaded.physics()?)?;
                Some(Eyes::of(&renderer, names, images, args.camera_size)?)
            }
        };
        let collection = Collection {
            cameras: eyes.as_ref().map(Eyes::specs).unwrap_or_default(),
            segments: eyes
                .as_ref()
                .map(|e| e.renderer.segments().to_vec())
                .unwrap_or_default(),
            checkpoint_every: args.checkpoint_every,
        };
        prepare_dir(&dir, MANIFEST_FILE, args.force, &[])?;
        let config = RunConfig::new("physics", &loaded, &spec);
        let run = TrainingRun::create(&run_dir, config, loaded, true)?;
        write_atomic(
            &dir.join(COLLECTION_FILE),
            serde_json::to_string_pretty(&collection)?.as_bytes(),
        )?;
        (run, collection)
    };
    let eyes = if collection.cameras.is_empty() {
        None
    } else {
        let renderer = run.scene.renderer(&run.scene.physics()?)?;
        Some(Eyes::from_specs(&renderer, &collection.cameras)?)
    };
    let sight = run.sense(eyes)?;
    let mut run = run.checkpoint_every(Some(collection.checkpoint_every));
    let episodes = run.spec.episodes;
    let done_before = run.done_before() as u32;
    let interrupted = Arc::new(AtomicBool::new(false));
    {
        let flag = interrupted.clone();
        let _ = ctrlc::set_handler(move || flag.store(true, Ordering::SeqCst));
    }
    let progress = bar(episodes as u64, "episodes");
    progress.set_position(done_before as u64);
    let mut bar_of_rows = EpisodeBar(progress.clone());
    let grid = run.spec.scene.grid;
    let mut rows = PhysicalRows::open(
        &dir,
        grid,
        sight,
        collection.clone(),
        done_before,
        Some(Box::new(move |r: &EpisodeRecord| bar_of_rows.on_episode(r))),
    )?;
    let finished = run.train_saving(&mut rows, &interrupted)?;
    progress.finish_and_clear();
    if !finished {
        bail!(
            "interrupted after {} of {episodes} episodes, saved in {}: go on with `tabletop dataset --resume --out {}`",
            run.records().len(),
            dir.display(),
            dir.display()
        );
    }
    use tabletop_runs::train::RunObserver;
    rows.before_checkpoint(episodes)?;
    let scene = run.scene.clone();
    run.finish()?;
    write_manifest(&dir, &scene, &rows, collection, episodes)?;
    drop(lock);
    Ok(())
}

/// `dataset.json`, the mark of a complete dataset, and what it says.
fn write_manifest(
    dir: &Path,
    scene: &LoadedScene,
    rows: &PhysicalRows,
    collection: Collection,
    episodes: u32,
) -> Result<()> {
    let manifest = Manifest {
        scene: scene.source.clone(),
        size: scene.size(),
        episodes,
        rows: rows.rows(),
        failed: rows.failed,
        disagreements: rows.disagreements,
        variation: scene.file.physics.variation.describe(),
        cameras: collection.cameras,
        shards: rows.shards().to_vec(),
    };
    write_atomic(
        &dir.join(MANIFEST_FILE),
        serde_json::to_string_pretty(&manifest)?.as_bytes(),
    )?;
    outln!(
        "wrote {}: {} rows from {episodes} episodes on {} ({} failed steps, {} where the rules say otherwise; {} frame shards)",
        dir.display(),
        manifest.rows,
        manifest.scene,
        manifest.failed,
        manifest.disagreements,
        manifest.shards.len()
    );
    Ok(())
}
