//! Writes each default camera's RGB, depth and segmentation of a 3x1 world as PNG files:
//! `cargo run --release -p tabletop-camera --example snapshot -- OUT_DIR [URDF]`.

use std::fs::File;
use std::io::BufWriter;
use std::path::PathBuf;

use tabletop_camera::{Images, Renderer, write_depth_png, write_rgb_png, write_segmentation_png};
use tabletop_physics::{ArmModel, PhysicsConfig, World};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let out = PathBuf::from(std::env::args().nth(1).unwrap_or_else(|| ".".into()));
    std::fs::create_dir_all(&out)?;
    let model = ArmModel::builtin();
    let mut config = PhysicsConfig::default();
    config.cameras.clear();
    let mut world = World::new(&config, 3, 1, &model, 1, 0)?;
    world.set_dirty(2, false);
    let mut renderer = Renderer::new(&world, &model)?;
    for camera in 0..renderer.cameras().len() {
        let name = renderer.cameras()[camera].name().to_string();
        let frame = renderer.render(&world, camera, Images::ALL);
        let file =
            |kind: &str| File::create(out.join(format!("{name}-{kind}.png"))).map(BufWriter::new);
        write_rgb_png(file("rgb")?, &frame)?;
        write_depth_png(file("depth")?, &frame)?;
        write_segmentation_png(file("segmentation")?, &frame)?;
    }
    Ok(())
}
