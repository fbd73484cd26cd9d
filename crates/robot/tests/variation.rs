//! A world that varies: draws fixed by the seed, varied worlds built as drawn, and a hand-made
//! case where the rules and the physics part ways, named by what decided it.

use tabletop_grid::{Action, Env, Grid, Object, Scene, State};
use tabletop_physics::{Draw, Object as Body, VariationConfig};
use tabletop_robot::{PhysicsEnv, WorldBuilder, trial_with};

fn varied(variation: VariationConfig) -> WorldBuilder {
    let mut builder = WorldBuilder::builtin(Grid::new(3, 1).unwrap());
    builder.physics.variation = variation;
    builder
}

fn robosuite() -> VariationConfig {
    VariationConfig {
        placement: 0.03,
        yaw_degrees: 180.0,
        mass: 0.02,
        friction: 0.1,
        fragility: 0.3,
        arm_noise: 0.02,
    }
}

/// The paper's 3x1 start: arm and sponge on cell 0, the cup on cell 1, all dirty.
fn start() -> State {
    Scene::paper(3, 1).unwrap().initial_state(0)
}

#[test]
fn an_episode_s_draw_is_its_seed_s_alone_and_builds_as_drawn() {
    let builder = varied(robosuite());
    let state = start();
    assert_eq!(builder.draw(7, &state), builder.draw(7, &state));
    assert_ne!(builder.draw(7, &state), builder.draw(8, &state));
    let draw = builder.draw(7, &state);
    let (world, _) = builder.build_with(&state, &draw).unwrap();
    let layout = world.layout();
    // The cup stands where it was drawn: offset along the grid's axes from its cell's centre.
    let local = layout
        .frame()
        .inverse_transform_point(world.object_pose(Body::Cup).translation);
    let centre = layout
        .frame()
        .inverse_transform_point(layout.cell_center(state.cup as usize));
    for axis in 0..2 {
        assert!(
            (local[axis] - centre[axis] - draw.cup_offset[axis]).abs() < 2e-3,
            "axis {axis}: {local:?} vs {centre:?} + {:?}",
            draw.cup_offset
        );
    }
    // Its mass was drawn too, and the breakage thresholds with the fragility.
    let config = world.config();
    assert_eq!(config.cup.mass, builder.physics.cup.mass * draw.cup_mass);
    assert_eq!(
        config.breakage.contact_impulse,
        builder.physics.breakage.contact_impulse * draw.fragility
    );
    // Nothing varies without a [physics.variation].
    let plain = WorldBuilder::builtin(Grid::new(3, 1).unwrap());
    assert_eq!(plain.draw(7, &state), Draw::none());
}

#[test]
fn a_varied_env_replays_its_episodes_and_differs_between_them() {
    let scene = Scene::paper(3, 1).unwrap();
    let play = |seed: u64| {
        let mut env = PhysicsEnv::new(varied(robosuite()), scene, 20).unwrap();
        env.reset(seed);
        let draw = env.draw().clone();
        let outcomes: Vec<_> = [Action::PickUp, Action::GoRight, Action::Clean]
            .into_iter()
            .map(|a| env.step(a))
            .map(|s| (s.observation, s.reward, s.info.effect))
            .collect();
        let world = env.world().unwrap();
        (draw, outcomes, world.object_pose(Body::Cup))
    };
    let (a, b) = (play(3), play(3));
    assert_eq!(a.0, b.0);
    assert_eq!(a.1, b.1);
    assert_eq!(
        format!("{:?}", a.2),
        format!("{:?}", b.2),
        "the same physics, bit for bit"
    );
    assert_ne!(play(3).0, play(4).0);
}

/// The cup stands 4.5 cm off its cell's centre towards cell 0, where the arm wipes with the
/// sponge: the rules say the cell gets cleaned; the sponge sweeps into the cup and breaks it.
#[test]
fn a_passing_sponge_strikes_a_cup_that_stands_off_centre() {
    let builder = varied(VariationConfig {
        placement: 0.05,
        ..VariationConfig::default()
    });
    let state = State {
        held: Some(Object::Sponge),
        ..start()
    };
    // Grid x runs from cell 0 to cell 1: towards cell 0 is −x.
    let draw = Draw {
        cup_offset: [-0.045, 0.0],
        ..Draw::none()
    };
    let t = trial_with(&builder, &state, Action::Clean, &draw);
    assert!(!t.agrees(), "{:?}", t.observed);
    assert_eq!(
        t.reason().as_deref(),
        Some("the cup broke: struck by the sponge")
    );
    // At its cell's centre, the same wipe cleans the cell as the rules say.
    let centred = trial_with(&builder, &state, Action::Clean, &Draw::none());
    assert!(centred.agrees(), "{:?}", centred.observed);
    assert_eq!(centred.reason(), None);
}
