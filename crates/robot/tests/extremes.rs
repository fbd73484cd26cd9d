//! The physics backend under extreme but accepted parameters (masses, frictions, time steps,
//! motor gains at the ends of what the scene file accepts): carrying out grid actions never
//! panics; a world that blows up is reported as the error it is.

use tabletop_grid::{Action, Grid, Object, State};
use tabletop_physics::PhysicsConfig;
use tabletop_robot::*;

type Tweak = fn(&mut PhysicsConfig);

fn cases() -> Vec<(&'static str, Tweak)> {
    vec![
        ("time_step 1e-4", |c| c.time_step = 1e-4),
        ("time_step 0.05", |c| c.time_step = 0.05),
        ("gravity 0", |c| c.gravity = 0.0),
        ("gravity -100", |c| c.gravity = -100.0),
        ("cup.mass 1e-3", |c| c.cup.mass = 1e-3),
        ("cup.mass 100", |c| c.cup.mass = 100.0),
        ("sponge.mass 100", |c| c.sponge.mass = 100.0),
        ("frictions 0", |c| {
            c.table.friction = 0.0;
            c.cup.friction = 0.0;
            c.sponge.friction = 0.0;
        }),
        ("frictions 10", |c| {
            c.table.friction = 10.0;
            c.cup.friction = 10.0;
            c.sponge.friction = 10.0;
        }),
        ("restitution 1", |c| {
            c.cup.restitution = 1.0;
            c.sponge.restitution = 1.0;
        }),
        ("motor_stiffness 1", |c| c.arm.motor_stiffness = 1.0),
        ("motor_stiffness 1e8", |c| c.arm.motor_stiffness = 1e8),
        ("motor_damping 0", |c| c.arm.motor_damping = 0.0),
        ("motor_damping 1e6", |c| c.arm.motor_damping = 1e6),
        ("default_max_force 1e-6", |c| c.arm.default_max_force = 1e-6),
        ("default_max_force 1e5", |c| c.arm.default_max_force = 1e5),
    ]
}

#[test]
fn extreme_accepted_parameters_never_panic() {
    let grid = Grid::new(3, 1).unwrap();
    let state = |arm, cup, sponge, held| State {
        dirty: grid.all_dirty(),
        arm,
        cup,
        sponge,
        held,
    };
    // The paper's start, the sponge held, the cup held at the far end.
    let starts = [
        state(0, 1, 0, None),
        state(1, 2, 1, Some(Object::Sponge)),
        state(2, 2, 0, Some(Object::Cup)),
    ];
    let actions = [
        Action::PickUp,
        Action::Clean,
        Action::GoRight,
        Action::GoRight,
        Action::PutDown,
    ];
    let mut report = Vec::new();
    for ((name, tweak), start) in cases().into_iter().flat_map(|c| starts.map(|s| (c, s))) {
        let mut builder = WorldBuilder::builtin(grid);
        tweak(&mut builder.physics);
        assert!(builder.physics.validate().is_ok(), "{name} is not accepted");
        let outcome = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            let (mut world, arm) = match builder.build(&start) {
                Ok(built) => built,
                Err(e) => return format!("build: {e}"),
            };
            let mut cell = 0;
            for action in actions {
                match execute(
                    &mut world,
                    &arm,
                    &builder.robot,
                    &builder.grid,
                    cell,
                    action,
                ) {
                    Ok(_) => {}
                    Err(e) => return format!("{action:?}: {e}"),
                }
                match discretize(&world, &builder.grid, builder.robot.cell_tolerance) {
                    Ok(s) => cell = s.state.arm as usize,
                    Err(e) => return format!("after {action:?}: {e}"),
                }
            }
            "ok".to_string()
        }));
        match outcome {
            Ok(what) => report.push(format!("{name}, from {start:?}: {what}")),
            Err(_) => panic!("{name}: carrying out grid actions panicked"),
        }
    }
    // Every error names what went wrong (non-empty, one line).
    for line in &report {
        assert!(!line.ends_with(": ") && !line.contains('\n'), "{line}");
    }
    eprintln!("{}", report.join("\n"));
}
