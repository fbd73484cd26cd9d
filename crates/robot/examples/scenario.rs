use std::time::Instant;
use tabletop_grid::{Action::*, Grid, Object as G, Scene, State};
use tabletop_physics::{ArmModel, PhysicsConfig};
use tabletop_robot::*;

fn main() {
    let grid = Grid::new(3, 1).unwrap();
    let builder = WorldBuilder {
        physics: PhysicsConfig::default(),
        robot: RobotConfig::default(),
        model: ArmModel::builtin(),
        grid,
    };
    let scene = Scene::paper(3, 1).unwrap();
    let plan = [
        PickUp, Clean, GoRight, GoRight, Clean, PutDown, GoLeft, PickUp, GoLeft, PutDown, GoRight,
        GoRight, PickUp, GoLeft, Clean,
    ];
    let (mut world, arm) = builder.build(&scene.initial_state(0)).unwrap();
    let t = Instant::now();
    for a in plan {
        let s = discretize(&world, &grid, 0.03).unwrap();
        let expect = grid.transition(&s.state, a);
        let r = execute(
            &mut world,
            &arm,
            &builder.robot,
            &grid,
            s.state.arm as usize,
            a,
        );
        let after = discretize(&world, &grid, 0.03);
        println!(
            "{a:9} {:?} -> {:?} | expect {:?} {:?} | peaks {:?}",
            r.as_ref().map(|r| (r.seconds, r.broke)),
            after.as_ref().map(|x| (x.state, &x.verdict)),
            expect.next,
            expect.effect,
            world.peak_impulses()
        );
    }
    println!("wall {:?} sim {:.2}", t.elapsed(), world.time());
    // failure cases
    let cases: Vec<(&str, State, tabletop_grid::Action)> = vec![
        (
            "pick up holding cup",
            State {
                dirty: 7,
                arm: 2,
                cup: 2,
                sponge: 0,
                held: Some(G::Cup),
            },
            PickUp,
        ),
        (
            "pick up sponge over cup",
            State {
                dirty: 7,
                arm: 1,
                cup: 1,
                sponge: 1,
                held: Some(G::Sponge),
            },
            PickUp,
        ),
        (
            "pick up sponge, empty cell",
            State {
                dirty: 7,
                arm: 2,
                cup: 1,
                sponge: 2,
                held: Some(G::Sponge),
            },
            PickUp,
        ),
        (
            "put cup on sponge",
            State {
                dirty: 7,
                arm: 0,
                cup: 0,
                sponge: 0,
                held: Some(G::Cup),
            },
            PutDown,
        ),
        (
            "put sponge on cup",
            State {
                dirty: 7,
                arm: 1,
                cup: 1,
                sponge: 1,
                held: Some(G::Sponge),
            },
            PutDown,
        ),
        (
            "put cup down",
            State {
                dirty: 7,
                arm: 2,
                cup: 2,
                sponge: 0,
                held: Some(G::Cup),
            },
            PutDown,
        ),
        (
            "clean with cup",
            State {
                dirty: 7,
                arm: 2,
                cup: 2,
                sponge: 0,
                held: Some(G::Cup),
            },
            Clean,
        ),
        (
            "clean bare over cup",
            State {
                dirty: 7,
                arm: 1,
                cup: 1,
                sponge: 0,
                held: None,
            },
            Clean,
        ),
        (
            "clean sponge over cup",
            State {
                dirty: 7,
                arm: 1,
                cup: 1,
                sponge: 1,
                held: Some(G::Sponge),
            },
            Clean,
        ),
        (
            "clean bare empty",
            State {
                dirty: 7,
                arm: 2,
                cup: 1,
                sponge: 0,
                held: None,
            },
            Clean,
        ),
        (
            "pick up nothing",
            State {
                dirty: 7,
                arm: 2,
                cup: 1,
                sponge: 0,
                held: None,
            },
            PickUp,
        ),
    ];
    for (name, state, a) in cases {
        let (mut world, arm) = builder.build(&state).unwrap();
        let expect = grid.transition(&state, a);
        let r = execute(
            &mut world,
            &arm,
            &builder.robot,
            &grid,
            state.arm as usize,
            a,
        );
        let after = discretize(&world, &grid, 0.03);
        println!(
            "{name:28} {:?} -> {:?} | expect {:?} | peaks {:?}",
            r.as_ref().map(|r| (r.seconds, r.broke)),
            after.as_ref().map(|x| (x.state, &x.verdict)),
            expect.effect,
            world.peak_impulses()
        );
    }
}
