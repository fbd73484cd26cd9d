//! The physics steps to the bit as it did on the released rapier3d 0.36.1: the vendored crate's
//! multibody patch (vendor/rapier3d.patch) is meant to be faster only. The digests below were
//! printed by `cargo run --release --example physics_digest -- --episodes 5` and
//! `-- --arm-moving 2000` on the build before the patch (and equal it after); a change to the
//! physics, meant or not, changes them.

use std::path::Path;

use tabletop_runs::{digest, scene_file};

fn load(scene: &str) -> scene_file::LoadedScene {
    scene_file::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join(scene)).expect("a shipped scene")
}

#[test]
fn random_episodes_step_the_physics_of_the_released_rapier() {
    for (scene, actions, failures, steps, expected) in [
        ("scenes/3x1.toml", 85, 4, 8548, "1496450e74451f90"),
        ("scenes/2x2.toml", 99, 2, 7134, "c6d31d6045668fea"),
        ("scenes/panda-2x2.toml", 99, 2, 7150, "7e88fcc3bf671e10"),
    ] {
        let run = digest::random_episodes(&load(scene), 5).expect("the run");
        assert_eq!(
            (
                run.actions,
                run.failures,
                run.physics_steps,
                run.digest.as_str()
            ),
            (actions, failures, steps, expected),
            "{scene}"
        );
    }
}

#[test]
fn the_moving_arm_steps_the_physics_of_the_released_rapier() {
    let run = digest::arm_moving(&load("scenes/3x1.toml"), 2000).expect("the run");
    assert_eq!(run.digest, "50bafa2cf26295be");
}

/// A scene named by a relative path steps the same world as by its absolute one (the Panda's
/// collision meshes were once missed from a relative path: rapier3d-urdf joined the URDF's
/// folder to the mesh's relative path a second time, and skipped what it could not read).
#[test]
fn a_scene_steps_the_same_from_a_relative_path() {
    let relative = scene_file::load(Path::new("scenes/panda-2x2.toml")).expect("run from the root");
    let absolute = load("scenes/panda-2x2.toml");
    assert_eq!(
        digest::arm_moving(&relative, 20).expect("the run").digest,
        digest::arm_moving(&absolute, 20).expect("the run").digest
    );
}
