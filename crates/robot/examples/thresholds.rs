//! The breakage table's cases re-measured: the windowed peak impulse on the cup (N·s, from
//! the table and from anything else) as the primitives meet each case, at the solver
//! iterations given (default: the scene default), so that a change of stepping shows whether
//! the thresholds (table 0.5, others 0.02) still sit between the gentle and damaging cases.
//!
//!     cargo run --release -p tabletop-robot --example thresholds -- [--json] [ITERATIONS…]
//!
//! With `--json`, one object: the thresholds and, per case, its peaks (what
//! `tabletop docs tables` writes the guide's breakage table from).

use std::path::Path;

use tabletop_grid::{Action, Grid, Object, State};
use tabletop_physics::{PhysicsConfig, Vector};
use tabletop_robot::{RobotConfig, WorldBuilder, execute};

fn main() {
    let json = std::env::args().any(|a| a == "--json");
    let iterations: Vec<usize> = std::env::args()
        .skip(1)
        .filter(|a| a != "--json")
        .map(|a| a.parse().expect("solver iterations: a whole number"))
        .collect();
    let iterations = if iterations.is_empty() {
        vec![PhysicsConfig::default().solver_iterations]
    } else {
        iterations
    };
    let s = |arm, cup, sponge, held| State {
        dirty: 0b111,
        arm,
        cup,
        sponge,
        held,
    };
    // (case, gentle?, state, action); None: the cup standing still for 1 s.
    let cases: [(&str, bool, State, Option<Action>); 8] = [
        ("resting", true, s(0, 1, 0, None), None),
        ("picked up", true, s(1, 1, 0, None), Some(Action::PickUp)),
        (
            "put down by the arm",
            true,
            s(2, 2, 0, Some(Object::Cup)),
            Some(Action::PutDown),
        ),
        (
            "held cup pressed into the table (Pick Up)",
            false,
            s(2, 2, 0, Some(Object::Cup)),
            Some(Action::PickUp),
        ),
        (
            "held cup cleaned with (Clean)",
            false,
            s(2, 2, 0, Some(Object::Cup)),
            Some(Action::Clean),
        ),
        (
            "cup set on the sponge",
            false,
            s(0, 0, 0, Some(Object::Cup)),
            Some(Action::PutDown),
        ),
        (
            "bare tool wiping into it",
            false,
            s(1, 1, 0, None),
            Some(Action::Clean),
        ),
        (
            "sponge pressed onto the cup",
            false,
            s(1, 1, 1, Some(Object::Sponge)),
            Some(Action::PutDown),
        ),
    ];
    let mut rows = Vec::new();
    for &n in &iterations {
        let physics = PhysicsConfig {
            solver_iterations: n,
            ..Default::default()
        };
        let builder = WorldBuilder::new(
            Path::new("."),
            &physics,
            &RobotConfig::default(),
            Grid::new(3, 1).unwrap(),
        )
        .expect("the built-in arm over 3x1");
        if !json {
            println!(
                "solver iterations {n}: windowed peak impulse on the cup, N·s (table, others), broken?"
            );
        }
        for &(name, gentle, state, action) in &cases {
            let (mut world, arm) = builder.build(&state).expect("a reachable state");
            match action {
                Some(action) => {
                    execute(
                        &mut world,
                        &arm,
                        &builder.robot,
                        &builder.grid,
                        state.arm as usize,
                        action,
                    )
                    .expect("the primitive runs");
                }
                None => world.run_for(1.0).expect("steps"),
            }
            rows.push(measured(&world, n, name, gentle, json));
        }
        for drop in [0.002f32, 0.005, 0.01, 0.02] {
            let (mut world, _) = builder.build(&s(0, 1, 0, None)).expect("the start");
            world.run_for(0.3).expect("steps");
            let cup = world.object_body(tabletop_physics::Object::Cup);
            let p = world.object_pose(tabletop_physics::Object::Cup).translation;
            world.physics_mut().bodies[cup].set_translation(p + Vector::new(0.0, 0.0, drop), true);
            world.run_for(0.5).expect("steps");
            let case = format!("dropped {:.0} mm", drop * 1000.0);
            rows.push(measured(&world, n, &case, true, json));
        }
    }
    if json {
        let breakage = PhysicsConfig::default().breakage;
        let out = serde_json::json!({
            "thresholds": {"table": breakage.table_impulse, "others": breakage.contact_impulse},
            "cases": rows,
        });
        println!("{}", serde_json::to_string_pretty(&out).expect("JSON"));
    }
}

/// A case's peaks as the JSON row, printed as a line unless `json`.
fn measured(
    world: &tabletop_physics::World,
    iterations: usize,
    case: &str,
    gentle: bool,
    json: bool,
) -> serde_json::Value {
    let (table, others) = world.peak_impulses();
    if !json {
        println!(
            "  {case:<44} {} table {table:.3}  others {others:.3}  {:?}",
            if gentle { "gentle  " } else { "damaging" },
            world.breakage()
        );
    }
    serde_json::json!({
        "solver_iterations": iterations, "case": case, "gentle": gentle,
        "table": table, "others": others, "broken": world.breakage().is_some(),
    })
}
