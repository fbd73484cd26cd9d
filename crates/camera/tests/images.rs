//! Each image kind against hand-worked cases, and what a camera must keep to.

use std::f32::consts::PI;

use tabletop_camera::{CUP, Images, NO_DEPTH, Renderer, SPONGE, TABLE};
use tabletop_physics::{ArmModel, CameraConfig, Object, PhysicsConfig, World};

/// A world of `width × height` with the cup on `cup` and the sponge on `sponge`, seen by
/// `cameras` (the defaults when empty).
fn world(cameras: Vec<CameraConfig>, cup: usize, sponge: usize) -> (World, ArmModel) {
    let model = ArmModel::builtin();
    let config = PhysicsConfig {
        cameras,
        ..PhysicsConfig::default()
    };
    let world = World::new(&config, 3, 1, &model, cup, sponge).unwrap();
    (world, model)
}

/// Turns the arm's base a quarter turn, out of the view of a camera above the table.
fn arm_aside(world: &mut World) {
    let mut q = world.joint_positions();
    q[0] = std::f32::consts::FRAC_PI_2;
    world.set_arm_positions(&q);
}

/// A camera `height` m straight above `point` on the table, 256² pixels, 30° of view.
fn above(world: &World, cell: usize, height: f32) -> CameraConfig {
    let c = world.layout().cell_center(cell);
    let mut camera = CameraConfig::looking("above", [c.x, c.y, c.z + height], [c.x, c.y, c.z]);
    camera.up = [1.0, 0.0, 0.0];
    camera.width = 256;
    camera.height = 256;
    camera.fov_degrees = 30.0;
    camera
}

fn focal(camera: &CameraConfig) -> f32 {
    camera.height as f32 / 2.0 / (camera.fov_degrees.to_radians() / 2.0).tan()
}

fn count(ids: &[u16], id: u16) -> usize {
    ids.iter().filter(|&&i| i == id).count()
}

#[test]
fn a_camera_above_the_cup_sees_its_top_at_its_depth_and_its_projected_area() {
    let (probe, _) = world(vec![], 1, 0);
    let camera = above(&probe, 1, 1.0);
    let (mut world, model) = world(vec![camera.clone()], 1, 0);
    arm_aside(&mut world);
    let mut renderer = Renderer::new(&world, &model).unwrap();
    let frame = renderer.render(&world, 0, Images::ALL);
    let cup = PhysicsConfig::default().cup;
    // The centre pixel looks straight down onto the cup's top.
    let centre = 128 * 256 + 128;
    let expected = 1.0 - cup.height;
    assert!(
        (frame.depth[centre] - expected).abs() < 1e-4,
        "depth {} at the centre, expected {expected}",
        frame.depth[centre]
    );
    assert_eq!(frame.segmentation[centre], CUP);
    // From straight above, the cup covers its top disc, r·f/d pixels in radius.
    let radius = cup.radius * focal(&camera) / expected;
    let area = PI * radius * radius;
    let seen = count(&frame.segmentation, CUP) as f32;
    assert!(
        (seen - area).abs() < 0.03 * area,
        "{seen} cup pixels, expected {area:.0}"
    );
    assert_eq!(renderer.segments()[CUP as usize], "cup");
}

#[test]
fn a_camera_above_the_sponge_sees_its_top_as_a_rectangle() {
    let (probe, _) = world(vec![], 1, 0);
    let camera = above(&probe, 0, 0.4);
    let (mut world, model) = world(vec![camera.clone()], 1, 0);
    arm_aside(&mut world);
    let mut renderer = Renderer::new(&world, &model).unwrap();
    let frame = renderer.render(
        &world,
        0,
        Images {
            depth: true,
            segmentation: true,
            rgb: false,
        },
    );
    assert!(frame.rgb.is_empty(), "RGB was not asked for");
    let [sx, sy, sz] = PhysicsConfig::default().sponge.size;
    let d = 0.4 - sz;
    let centre = 128 * 256 + 128;
    assert!(
        (frame.depth[centre] - d).abs() < 1e-4,
        "{}",
        frame.depth[centre]
    );
    let f = focal(&camera);
    let area = (sx * f / d) * (sy * f / d);
    let seen = count(&frame.segmentation, SPONGE) as f32;
    assert!((seen - area).abs() < 0.03 * area, "{seen} vs {area:.0}");
    // Around it the table, flat below: at 0.4 m along the optical axis in every corner.
    for corner in [0, 255, 255 * 256, 256 * 256 - 1] {
        assert_eq!(frame.segmentation[corner], TABLE);
        assert!(
            (frame.depth[corner] - 0.4).abs() < 1e-4,
            "{}",
            frame.depth[corner]
        );
    }
}

#[test]
fn nothing_in_range_reads_no_depth_and_background() {
    let (probe, _) = world(vec![], 1, 0);
    let mut camera = above(&probe, 1, 1.0);
    camera.far = 0.5;
    let (mut world, model) = world(vec![camera], 1, 0);
    arm_aside(&mut world);
    let mut renderer = Renderer::new(&world, &model).unwrap();
    let frame = renderer.render(&world, 0, Images::ALL);
    assert!(frame.depth.iter().all(|&d| d == NO_DEPTH));
    assert!(frame.segmentation.iter().all(|&s| s == 0));
    assert_eq!(&frame.rgb[..3], &tabletop_camera::look::BACKGROUND_COLOR);
}

#[test]
fn the_dirt_of_a_cleaned_cell_changes_colour_and_nothing_else() {
    let (mut world, model) = world(vec![], 1, 0);
    let mut renderer = Renderer::new(&world, &model).unwrap();
    let front = renderer.camera("front").unwrap();
    let dirty = renderer.render(&world, front, Images::ALL);
    world.set_dirty(2, false);
    let clean = renderer.render(&world, front, Images::ALL);
    assert_eq!(dirty.depth, clean.depth);
    assert_eq!(dirty.segmentation, clean.segmentation);
    let changed = (0..dirty.rgb.len() / 3)
        .filter(|&p| dirty.rgb[3 * p..3 * p + 3] != clean.rgb[3 * p..3 * p + 3])
        .count();
    // Cell 2's square, 11 cm across, is a good part of the front view.
    assert!(changed > 300, "{changed} pixels changed");
    assert!(
        (0..dirty.rgb.len() / 3)
            .filter(|&p| dirty.rgb[3 * p..3 * p + 3] != clean.rgb[3 * p..3 * p + 3])
            .all(|p| dirty.segmentation[p] == TABLE),
        "only table pixels change"
    );
}

#[test]
fn the_wrist_camera_moves_with_the_arm_and_the_front_one_does_not() {
    let (mut world, model) = world(vec![], 1, 0);
    let mut renderer = Renderer::new(&world, &model).unwrap();
    let (front, wrist) = (
        renderer.camera("front").unwrap(),
        renderer.camera("wrist").unwrap(),
    );
    let before = (
        renderer.cameras()[front].pose(&world),
        renderer.cameras()[wrist].pose(&world),
    );
    let seen_before = renderer.render(&world, wrist, Images::ALL);
    let mut q = world.joint_positions();
    q[0] += 0.4;
    world.set_arm_positions(&q);
    let after = (
        renderer.cameras()[front].pose(&world),
        renderer.cameras()[wrist].pose(&world),
    );
    assert_eq!(before.0, after.0);
    let moved = (before.1.translation - after.1.translation).length();
    assert!(moved > 0.1, "the wrist camera moved {moved} m");
    let seen_after = renderer.render(&world, wrist, Images::ALL);
    assert_ne!(seen_before.depth, seen_after.depth);
    // It looks along the tool: down at the table, which fills the middle of its view.
    let (w, h) = (seen_after.width, seen_after.height);
    assert_eq!(seen_after.segmentation[h / 2 * w + w / 2], TABLE);
}

#[test]
fn the_same_frames_byte_for_byte_on_any_number_of_threads() {
    let (mut world, model) = world(vec![], 1, 0);
    world.attach(Object::Sponge);
    let one = Renderer::new(&world, &model).unwrap();
    for camera in 0..one.cameras().len() {
        let reference = one.clone().render(&world, camera, Images::ALL);
        for threads in [2, 3, 5] {
            let mut many = one.clone().with_threads(threads).unwrap();
            assert_eq!(many.threads(), threads);
            assert!(many.render(&world, camera, Images::ALL) == reference);
        }
    }
}

#[test]
fn each_image_alone_equals_its_part_of_all_three() {
    let (world, model) = world(vec![], 1, 0);
    let mut renderer = Renderer::new(&world, &model).unwrap();
    let all = renderer.render(&world, 0, Images::ALL);
    assert_eq!(renderer.render(&world, 0, Images::RGB).rgb, all.rgb);
    assert_eq!(renderer.render(&world, 0, Images::DEPTH).depth, all.depth);
    assert_eq!(
        renderer
            .render(&world, 0, Images::SEGMENTATION)
            .segmentation,
        all.segmentation
    );
}

#[test]
fn a_camera_on_a_link_the_arm_lacks_is_refused_naming_it() {
    let (probe, _) = world(vec![], 1, 0);
    let mut camera = above(&probe, 1, 1.0);
    camera.link = Some("elbow".into());
    let model = ArmModel::builtin();
    let config = PhysicsConfig {
        cameras: vec![camera],
        ..PhysicsConfig::default()
    };
    let e = World::new(&config, 3, 1, &model, 1, 0)
        .err()
        .unwrap()
        .to_string();
    assert!(
        e.contains("physics.camera[0].link") && e.contains("elbow"),
        "{e}"
    );
    assert!(e.contains("wrist_3_link"), "names the links there are: {e}");
}

#[test]
fn an_unknown_camera_is_refused_naming_the_scene_s() {
    let (world, model) = world(vec![], 1, 0);
    let renderer = Renderer::new(&world, &model).unwrap();
    let e = renderer.camera("top").unwrap_err().to_string();
    assert!(e.contains("`top`") && e.contains("front, wrist"), "{e}");
}
