//! Physics carries out every grid rule: each outcome of the rules, including each failure, met
//! at least once in physics, and physics agrees with the rules every time.

use tabletop_grid::{Effect, Failure, Grid, Object, State};
use tabletop_robot::{Agreement, WorldBuilder, trials};

fn builder(w: u32, h: u32) -> WorldBuilder {
    WorldBuilder::builtin(Grid::new(w, h).unwrap())
}

/// Every outcome name the rules can give.
fn every_outcome() -> Vec<String> {
    let mut names: Vec<String> = [Effect::Moved, Effect::NoOp, Effect::Cleaned]
        .into_iter()
        .chain(
            [Object::Cup, Object::Sponge]
                .into_iter()
                .flat_map(|o| [Effect::Picked(o), Effect::Placed(o)]),
        )
        .chain(Failure::ALL.into_iter().map(Effect::Failed))
        .map(Effect::name)
        .collect();
    names.sort();
    names
}

fn check(builder: &WorldBuilder, states: &[State]) -> Agreement {
    let results = trials(builder, states, 0);
    if let Some(t) = results.iter().find(|t| !t.agrees()) {
        panic!(
            "{:?} from {:?}: rules {:?}, physics {:?}",
            t.action, t.state, t.expected, t.observed
        );
    }
    Agreement::of(&results)
}

#[test]
fn physics_meets_every_rule_of_the_3x1_table_and_agrees() {
    let builder = builder(3, 1);
    // Every placement and hold with two dirt patterns: one dirty cell under the arm, or all.
    let states: Vec<State> = builder
        .grid
        .reachable_states()
        .filter(|s| s.dirty == 0b111 || s.dirty == 1 << s.arm)
        .collect();
    let agreement = check(&builder, &states);
    let seen: Vec<String> = agreement.by_outcome.keys().cloned().collect();
    assert_eq!(seen, every_outcome());
    assert_eq!(agreement.total.rate(), 1.0);
}

/// The velocity-dependent forces made explicit (`physics.coriolis = "explicit"`) change no
/// outcome: every state of 3x1, every action.
#[test]
fn explicit_coriolis_forces_agree_on_every_state_of_3x1() {
    let mut builder = builder(3, 1);
    builder.physics.coriolis = tabletop_physics::Coriolis::Explicit;
    let states: Vec<State> = builder.grid.reachable_states().collect();
    let agreement = check(&builder, &states);
    assert_eq!(agreement.total.trials, 1440);
    assert_eq!(agreement.total.rate(), 1.0);
}

#[test]
fn physics_agrees_on_a_two_row_table_with_up_and_down() {
    let builder = builder(2, 2);
    let states: Vec<State> = builder
        .grid
        .reachable_states()
        .filter(|s| s.dirty == 0b1111)
        .collect();
    let agreement = check(&builder, &states);
    for action in ["go_up", "go_down"] {
        assert!(agreement.by_action[action].trials > 0);
    }
    assert_eq!(agreement.total.rate(), 1.0);
}
