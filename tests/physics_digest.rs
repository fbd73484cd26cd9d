//! The physics steps to the bit as it does on the released rapier3d 0.36.1: the vendored crate's
//! multibody patch (vendor/rapier3d.patch) is meant to be faster only. The digests below were
//! printed by `cargo run --release --example physics_digest -- SCENE --episodes 5` and
//! `-- scenes/3x1.toml --arm-moving 2000`, the same from a build on the released crate (the
//! root `Cargo.toml` without its `[patch.crates-io]`) and from the patched one; a change to the
//! physics or the motion, meant or not, changes them (they last changed with the faster
//! primitives and the 1/180 s time step: see the guide's physics chapter).

use std::path::Path;

use tabletop_runs::{digest, scene_file};

fn load(scene: &str) -> scene_file::LoadedScene {
    scene_file::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join(scene)).expect("a shipped scene")
}

#[test]
fn random_episodes_step_the_physics_of_the_released_rapier() {
    for (scene, actions, failures, steps, expected) in [
        ("scenes/3x1.toml", 85, 4, 2888, "979f5c68b85066a3"),
        ("scenes/2x2.toml", 99, 2, 2368, "b4e8dbebb68b7a7e"),
        ("scenes/panda-2x2.toml", 99, 2, 3206, "9014ffeed1cfe0e6"),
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
    assert_eq!(run.digest, "b92a7d552f7fa0f3");
}

/// With the velocity-dependent forces explicit (one mass matrix a step, MuJoCo's Euler
/// integrator's treatment), the physics differs from the released crate's in rounding and is
/// pinned by its own digests: determinism at every thread count rests on them too.
#[test]
fn explicit_coriolis_forces_step_the_physics_they_stepped() {
    let mut scene = load("scenes/3x1.toml");
    scene.file.physics.coriolis = tabletop_physics::Coriolis::Explicit;
    let run = digest::random_episodes(&scene, 5).expect("the run");
    assert_eq!(
        (
            run.actions,
            run.failures,
            run.physics_steps,
            run.digest.as_str()
        ),
        (85, 4, 2888, "560eac6a8d0e4b91")
    );
    assert_eq!(
        digest::arm_moving(&scene, 2000).expect("the run").digest,
        "45934986af499368"
    );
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
