//! `tabletop render`: camera frames of a scene as PNG files, for a quick look — the start
//! state, or each step of a policy played greedily in physics.

use std::io::{BufWriter, Write};
use std::path::PathBuf;

use anyhow::{Context, Result, anyhow};
use clap::Args;
use serde::Serialize;
use tabletop_camera::{
    Frame, Images, Renderer, write_depth_png, write_rgb_png, write_segmentation_png,
};
use tabletop_grid::Env;
use tabletop_physics::World;
use tabletop_robot::PhysicsEnv;
use tabletop_runs::GreedyPolicy;

use crate::output::{OutputLock, prepare_dir, write_atomic, write_atomic_with};
use crate::scene_file;

#[derive(Args)]
pub struct RenderArgs {
    /// Scene file, such as scenes/3x1.toml.
    #[arg(long)]
    scene: PathBuf,
    /// A Q-table checkpoint to play greedily (a frame after every step); without one, the
    /// scene's start state alone.
    #[arg(long)]
    policy: Option<PathBuf>,
    /// The cameras to render, by name (all of the scene's by default: `front` and `wrist` when
    /// it declares none).
    #[arg(long, value_delimiter = ',')]
    camera: Vec<String>,
    /// The images to write: rgb, depth, segmentation.
    #[arg(long, value_delimiter = ',', default_value = "rgb,depth,segmentation")]
    images: Vec<String>,
    /// Episodes to play with --policy.
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..))]
    episodes: u32,
    /// Steps after which an episode is truncated.
    #[arg(long, default_value_t = 100, value_parser = clap::value_parser!(u32).range(1..))]
    max_steps: u32,
    /// Seed of placements and tie-breaking.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Threads each frame is rendered on.
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..=256))]
    threads: u32,
    /// Output folder: NNNN-CAMERA-rgb.png (8-bit colour), -depth.png (16-bit millimetres, 0
    /// where nothing is in range), -segmentation.png (16-bit ids), and frames.json.
    #[arg(long)]
    out: PathBuf,
    /// Replace the frames in --out.
    #[arg(long)]
    force: bool,
}

/// `frames.json`: the cameras, what the segmentation ids name, and each frame's files.
#[derive(Serialize)]
struct Index {
    scene: String,
    policy: Option<String>,
    cameras: Vec<CameraIndex>,
    segments: Vec<String>,
    frames: Vec<FrameIndex>,
}

#[derive(Serialize)]
struct CameraIndex {
    name: String,
    width: usize,
    height: usize,
    focal_length_pixels: f32,
    near: f32,
    far: f32,
    link: Option<String>,
}

#[derive(Serialize)]
struct FrameIndex {
    frame: usize,
    episode: u32,
    step: u32,
    /// The action that led here (none at an episode's start).
    action: Option<&'static str>,
    state: u64,
    files: Vec<String>,
}

pub fn run(args: RenderArgs) -> Result<()> {
    let images = Images::parse(args.images.iter().map(String::as_str))
        .map_err(|e| anyhow!("--images: {e}"))?;
    let loaded = scene_file::load(&args.scene)?;
    let builder = loaded.physics()?;
    let scene_error = |e: &dyn std::fmt::Display| anyhow!("scene {}: {e}", loaded.source);
    let mut renderer = loaded
        .renderer(&builder)?
        .with_threads(args.threads as usize)
        .map_err(|e| scene_error(&e))?;
    let cameras: Vec<usize> = if args.camera.is_empty() {
        (0..renderer.cameras().len()).collect()
    } else {
        args.camera
            .iter()
            .map(|name| renderer.camera(name).map_err(|e| anyhow!("--camera: {e}")))
            .collect::<Result<_>>()?
    };
    let mut policy = args
        .policy
        .as_deref()
        .map(|p| GreedyPolicy::load(p, &loaded, args.seed))
        .transpose()?;
    prepare_dir(&args.out, "frames.json", args.force, &[])?;
    let _lock = OutputLock::acquire(&args.out)?;

    let mut env =
        PhysicsEnv::new(builder, loaded.scene, args.max_steps).map_err(|e| scene_error(&e))?;
    let mut writer = Writer {
        out: args.out.clone(),
        images,
        frame: Frame::default(),
        frames: Vec::new(),
    };
    let episodes = if policy.is_some() { args.episodes } else { 1 };
    for episode in 0..episodes {
        let mut state = env.reset(args.seed.wrapping_add(episode as u64));
        let world = env.world().expect("reset built a world");
        writer.write(&mut renderer, world, &cameras, (episode, 0, None, state.0))?;
        let Some(policy) = policy.as_mut() else {
            break;
        };
        for step in 1.. {
            let action = policy.decide(state).action;
            let result = env.step(action);
            state = result.observation;
            let world = env.world().expect("an episode is under way");
            writer.write(
                &mut renderer,
                world,
                &cameras,
                (episode, step, Some(action.name()), state.0),
            )?;
            if result.terminated || result.truncated {
                break;
            }
        }
    }
    let index = Index {
        scene: loaded.source.clone(),
        policy: policy.as_ref().map(|p| p.source.clone()),
        cameras: cameras
            .iter()
            .map(|&c| {
                let camera = &renderer.cameras()[c];
                CameraIndex {
                    name: camera.name().to_string(),
                    width: camera.width(),
                    height: camera.height(),
                    focal_length_pixels: camera.focal_length(),
                    near: camera.config().near,
                    far: camera.config().far,
                    link: camera.link().map(str::to_string),
                }
            })
            .collect(),
        segments: renderer.segments().to_vec(),
        frames: writer.frames,
    };
    // Written last: it marks the folder's frames complete.
    let json = serde_json::to_string_pretty(&index).expect("the index serializes");
    write_atomic(&args.out.join("frames.json"), json.as_bytes())?;
    outln!(
        "rendered {} frames of {} camera(s) ({}) of {} to {}",
        index.frames.len(),
        cameras.len(),
        images.names().join(", "),
        loaded.source,
        args.out.display()
    );
    Ok(())
}

/// Writes each frame's images, atomically, and keeps their index.
struct Writer {
    out: PathBuf,
    images: Images,
    frame: Frame,
    frames: Vec<FrameIndex>,
}

impl Writer {
    fn write(
        &mut self,
        renderer: &mut Renderer,
        world: &World,
        cameras: &[usize],
        (episode, step, action, state): (u32, u32, Option<&'static str>, u64),
    ) -> Result<()> {
        let number = self.frames.len();
        let mut files = Vec::new();
        for &camera in cameras {
            renderer.render_into(world, camera, self.images, &mut self.frame);
            let name = renderer.cameras()[camera].name();
            type Encode = fn(&mut BufWriter<std::fs::File>, &Frame) -> std::io::Result<()>;
            let kinds: [(bool, &str, Encode); 3] = [
                (self.images.rgb, "rgb", |f, frame| write_rgb_png(f, frame)),
                (self.images.depth, "depth", |f, frame| {
                    write_depth_png(f, frame)
                }),
                (self.images.segmentation, "segmentation", |f, frame| {
                    write_segmentation_png(f, frame)
                }),
            ];
            for (on, kind, encode) in kinds {
                if !on {
                    continue;
                }
                let file = format!("{number:04}-{name}-{kind}.png");
                let path = self.out.join(&file);
                let frame = &self.frame;
                write_atomic_with(&path, |temp| {
                    let cannot = || format!("cannot write {}", path.display());
                    let mut out = BufWriter::new(std::fs::File::create(temp).with_context(cannot)?);
                    encode(&mut out, frame).with_context(cannot)?;
                    out.flush().with_context(cannot)
                })?;
                files.push(file);
            }
        }
        self.frames.push(FrameIndex {
            frame: number,
            episode,
            step,
            action,
            state,
            files,
        });
        Ok(())
    }
}
