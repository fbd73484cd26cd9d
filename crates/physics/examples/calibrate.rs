// Windowed impulses on the cup for drops of several heights, at two time steps.
use tabletop_physics::*;
fn main() {
    for dt in [1.0 / 240.0, 1.0 / 480.0] {
        for drop in [0.002f32, 0.005, 0.01, 0.02] {
            let config = PhysicsConfig {
                time_step: dt,
                ..Default::default()
            };
            let mut world = World::new(&config, 3, 1, &ArmModel::builtin(), 1, 0).unwrap();
            world.run_for(0.3).unwrap();
            let cup = world.object_body(Object::Cup);
            let p = world.object_pose(Object::Cup).translation;
            world.physics_mut().bodies[cup].set_translation(p + Vector::new(0.0, 0.0, drop), true);
            world.run_for(0.5).unwrap();
            println!(
                "dt 1/{:.0} drop {:.0} mm: table peak {:.3} N·s over 20 ms; broken {:?}",
                1.0 / dt,
                drop * 1000.0,
                world.peak_impulses().0,
                world.breakage()
            );
        }
    }
}
