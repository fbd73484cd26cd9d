use std::time::Instant;
use tabletop_physics::*;
fn main() {
    let config = PhysicsConfig::default();
    let model = ArmModel::builtin();
    let mut world = World::new(&config, 3, 1, &model, 1, 0).unwrap();
    println!("tool at start {:?}", world.tool_pose().translation);
    println!(
        "joints {:?}",
        world
            .arm()
            .joints
            .iter()
            .map(|j| (&j.name, j.limits, j.max_force))
            .collect::<Vec<_>>()
    );
    let cup0 = world.object_pose(Object::Cup).translation;
    let sp0 = world.object_pose(Object::Sponge).translation;
    let t = Instant::now();
    world.run_for(2.0).unwrap();
    let el = t.elapsed().as_secs_f64();
    println!("2 s at rest: {:.0} steps/s", 480.0 / el);
    println!(
        "cup moved {:.6} m, sponge moved {:.6} m",
        (world.object_pose(Object::Cup).translation - cup0).length(),
        (world.object_pose(Object::Sponge).translation - sp0).length()
    );
    println!(
        "tool after {:?}, joints {:?}",
        world.tool_pose().translation,
        world.joint_positions()
    );
    println!(
        "breakage {:?} peaks {:?}",
        world.breakage(),
        world.peak_impulses()
    );
    // Move: sinusoidal targets
    let t = Instant::now();
    let n = 2400;
    for i in 0..n {
        let s = (i as f32 / 240.0 * 2.0).sin();
        world.set_joint_targets(&[0.5 * s, 0.6 + 0.3 * s, 1.2, 0.8, 0.0, 0.0]);
        world.step().unwrap();
    }
    let el = t.elapsed().as_secs_f64();
    println!(
        "moving: {:.0} steps/s; tool {:?}; joints {:?}",
        n as f64 / el,
        world.tool_pose().translation,
        world.joint_positions()
    );
    println!(
        "breakage {:?} peaks {:?}",
        world.breakage(),
        world.peak_impulses()
    );
}
