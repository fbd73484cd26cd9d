//! The physical world read as the grid: building any state and reading it back, breakage and
//! dirt as the primitives meet them, and scenes the arm cannot serve.

use tabletop_grid::{Action, Grid, Object as G, State};
use tabletop_physics::{Breakage, Object};
use tabletop_robot::*;

fn builder(w: u32, h: u32) -> WorldBuilder {
    WorldBuilder::builtin(Grid::new(w, h).unwrap())
}

fn round_trip(builder: &WorldBuilder, state: &State) {
    let (world, _) = builder
        .build(state)
        .unwrap_or_else(|e| panic!("{state:?}: {e}"));
    let snapshot = discretize(&world, &builder.grid, builder.robot.cell_tolerance).unwrap();
    assert_eq!(snapshot.state, *state);
    assert_eq!(snapshot.verdict, Verdict::Intact, "{state:?}");
}

#[test]
fn every_reachable_state_of_3x1_and_2x2_reads_back_as_itself() {
    for (w, h) in [(3, 1), (2, 2)] {
        let builder = builder(w, h);
        let states: Vec<State> = builder.grid.reachable_states().collect();
        assert!(states.len() >= 288);
        for state in &states {
            round_trip(&builder, state);
        }
    }
}

#[test]
fn a_random_sample_of_3x2_states_reads_back() {
    let builder = builder(3, 2);
    let states: Vec<State> = builder.grid.reachable_states().collect();
    // A fixed stride through the list: every placement kind, many dirt patterns.
    for state in states.iter().step_by(states.len() / 150) {
        round_trip(&builder, state);
    }
}

fn act(
    builder: &WorldBuilder,
    state: State,
    action: Action,
) -> (Snapshot, tabletop_physics::World) {
    let (mut world, arm) = builder.build(&state).unwrap();
    execute(
        &mut world,
        &arm,
        &builder.robot,
        &builder.grid,
        state.arm as usize,
        action,
    )
    .unwrap();
    let snapshot = discretize(&world, &builder.grid, builder.robot.cell_tolerance).unwrap();
    (snapshot, world)
}

#[test]
fn a_put_down_at_normal_speed_leaves_the_cup_intact() {
    let builder = builder(3, 1);
    let holding = State {
        dirty: 0b111,
        arm: 2,
        cup: 2,
        sponge: 0,
        held: Some(G::Cup),
    };
    let (snapshot, world) = act(&builder, holding, Action::PutDown);
    assert_eq!(
        snapshot.verdict,
        Verdict::Intact,
        "peaks {:?}",
        world.peak_impulses()
    );
    assert_eq!(
        snapshot.state,
        State {
            held: None,
            ..holding
        }
    );
    // Well below the table threshold.
    assert!(world.peak_impulses().0 < world.config().breakage.table_impulse / 3.0);
}

#[test]
fn sweeping_the_arm_through_the_cup_breaks_it() {
    let builder = builder(3, 1);
    let bare = State {
        dirty: 0b111,
        arm: 1,
        cup: 1,
        sponge: 0,
        held: None,
    };
    let (snapshot, _) = act(&builder, bare, Action::Clean);
    assert!(
        matches!(&snapshot.verdict, Verdict::Broken(Breakage::Struck { .. })),
        "{:?}",
        snapshot.verdict
    );
}

#[test]
fn a_held_cup_driven_into_the_table_breaks() {
    let builder = builder(3, 1);
    let holding = State {
        dirty: 0b111,
        arm: 2,
        cup: 2,
        sponge: 0,
        held: Some(G::Cup),
    };
    let (snapshot, _) = act(&builder, holding, Action::PickUp);
    assert!(
        matches!(
            &snapshot.verdict,
            Verdict::Broken(Breakage::PressedIntoTable { .. })
        ),
        "{:?}",
        snapshot.verdict
    );
}

#[test]
fn wiping_a_cell_cleans_it_and_no_other() {
    // The middle of the far row of a 3x2 table: five neighbours around it.
    let builder = builder(3, 2);
    let state = State {
        dirty: 0b111111,
        arm: 4,
        cup: 0,
        sponge: 4,
        held: Some(G::Sponge),
    };
    let (snapshot, world) = act(&builder, state, Action::Clean);
    assert_eq!(snapshot.verdict, Verdict::Intact);
    assert_eq!(snapshot.state.dirty, 0b101111);
    assert_eq!(world.dirt().wiped_fraction(4), 1.0);
    for cell in [0, 1, 2, 3, 5] {
        assert_eq!(world.dirt().wiped_fraction(cell), 0.0, "cell {cell}");
    }
}

#[test]
fn the_bare_tool_and_a_held_cup_wipe_nothing() {
    let builder = builder(3, 1);
    let bare = State {
        dirty: 0b111,
        arm: 2,
        cup: 1,
        sponge: 0,
        held: None,
    };
    let (snapshot, world) = act(&builder, bare, Action::Clean);
    assert_eq!(snapshot.state, bare);
    assert_eq!(world.dirt().wiped_fraction(2), 0.0);
    // A sponge set down is not wiping either.
    let holding = State {
        dirty: 0b111,
        arm: 2,
        cup: 1,
        sponge: 2,
        held: Some(G::Sponge),
    };
    let (snapshot, world) = act(&builder, holding, Action::PutDown);
    assert_eq!(snapshot.state.dirty, 0b111);
    assert_eq!(world.dirt().wiped_fraction(2), 0.0);
}

#[test]
fn an_object_between_cells_is_an_error_not_a_rounding() {
    let builder = builder(3, 1);
    let state = State {
        dirty: 0b111,
        arm: 0,
        cup: 1,
        sponge: 0,
        held: None,
    };
    let (mut world, _) = builder.build(&state).unwrap();
    let cup = world.object_body(Object::Cup);
    let at = world.object_pose(Object::Cup).translation;
    // Half a cell towards cell 2 (grid x runs along world −y).
    world.physics_mut().bodies[cup]
        .set_translation(at + tabletop_physics::Vector::new(0.0, -0.06, 0.0), true);
    let err = discretize(&world, &builder.grid, 0.03)
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("cup is between cells") && err.contains("0.060"),
        "{err}"
    );
}

#[test]
fn a_grid_out_of_the_arms_reach_is_refused_naming_the_field() {
    let mut far = builder(3, 1);
    far.physics.table.grid_center = [1.4, 0.0];
    let world = tabletop_physics::World::new(&far.physics, 3, 1, &far.model, 1, 0).unwrap();
    let arm = ArmKinematics::new(&far.model, &far.physics, &world).unwrap();
    let err = check_reach(&world, &arm, &far.robot)
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("out of the arm's reach") && err.contains("physics.table.grid_center"),
        "{err}"
    );
    // The shipped layout is within reach for every shipped size.
    for (w, h) in [(7, 1), (3, 3), (4, 4)] {
        let near = builder(w, h);
        let world =
            tabletop_physics::World::new(&near.physics, w as usize, h as usize, &near.model, 1, 0)
                .unwrap();
        let arm = ArmKinematics::new(&near.model, &near.physics, &world).unwrap();
        check_reach(&world, &arm, &near.robot).unwrap();
    }
}
