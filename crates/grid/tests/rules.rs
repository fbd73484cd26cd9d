//! Every transition rule, including each failure case.

use tabletop_grid::{
    Action, Effect, Env, Failure, Grid, GridEnv, Object, REWARD_FAILED, REWARD_FINAL, REWARD_STEP,
    Scene, State, Status,
};

use Action::*;

fn grid(w: u32, h: u32) -> Grid {
    Grid::new(w, h).unwrap()
}

fn state(arm: u8, cup: u8, sponge: u8, held: Option<Object>) -> State {
    State {
        dirty: 0b111,
        arm,
        cup,
        sponge,
        held,
    }
}

const CUP: Option<Object> = Some(Object::Cup);
const SPONGE: Option<Object> = Some(Object::Sponge);

#[test]
fn moves_go_one_cell_and_carry_the_held_object() {
    let g = grid(3, 2); // cells 0 1 2 on row y = 0, 3 4 5 on row y = 1
    let s = state(4, 4, 0, CUP);
    for (action, arm) in [(GoLeft, 3), (GoRight, 5), (GoDown, 1)] {
        let t = g.transition(&s, action);
        assert_eq!(
            (t.effect, t.next.arm, t.next.cup, t.next.sponge),
            (Effect::Moved, arm, arm, 0)
        );
    }
    // Go Up increases y: from row 0 to row 1.
    let t = g.transition(&state(1, 2, 0, None), GoUp);
    assert_eq!((t.next.arm, t.next.cup, t.next.sponge), (4, 2, 0));
    let t = g.transition(&state(1, 2, 1, SPONGE), GoUp);
    assert_eq!((t.next.arm, t.next.sponge), (4, 4));
}

#[test]
fn moves_at_the_edge_do_nothing() {
    let g = grid(3, 2);
    for (arm, action) in [
        (0, GoLeft),
        (3, GoLeft),
        (2, GoRight),
        (5, GoRight),
        (4, GoUp),
        (1, GoDown),
    ] {
        let s = state(arm, 0, 1, None);
        let s = State {
            cup: if arm == 0 { 2 } else { 0 },
            ..s
        };
        let t = g.transition(&s, action);
        assert_eq!(
            (t.effect, t.next, t.status),
            (Effect::NoOp, s, Status::Running),
            "{arm} {action}"
        );
    }
}

#[test]
fn one_row_tables_have_no_up_or_down() {
    assert_eq!(
        grid(3, 1).actions(),
        &[PickUp, PutDown, Clean, GoLeft, GoRight]
    );
    assert_eq!(grid(2, 2).actions().len(), 7);
}

#[test]
fn pick_up_with_an_empty_gripper_takes_the_object_in_the_cell() {
    let g = grid(3, 1);
    let t = g.transition(&state(1, 1, 0, None), PickUp);
    assert_eq!((t.effect, t.next.held), (Effect::Picked(Object::Cup), CUP));
    let t = g.transition(&state(0, 1, 0, None), PickUp);
    assert_eq!(
        (t.effect, t.next.held),
        (Effect::Picked(Object::Sponge), SPONGE)
    );
    let s = state(2, 1, 0, None);
    let t = g.transition(&s, PickUp);
    assert_eq!((t.effect, t.next), (Effect::NoOp, s));
}

#[test]
fn pick_up_while_holding() {
    let g = grid(3, 1);
    // Holding the cup: it is pressed into the table.
    let t = g.transition(&state(2, 2, 0, CUP), PickUp);
    assert_eq!(
        (t.effect, t.status),
        (Effect::Failed(Failure::CupPressedIntoTable), Status::Failed)
    );
    // Holding the sponge over the cup: the sponge crushes it.
    let t = g.transition(&state(1, 1, 1, SPONGE), PickUp);
    assert_eq!(t.effect, Effect::Failed(Failure::SpongeCrushesCup));
    // Holding the sponge elsewhere: nothing happens.
    let s = state(2, 1, 2, SPONGE);
    assert_eq!(g.transition(&s, PickUp).effect, Effect::NoOp);
}

#[test]
fn put_down() {
    let g = grid(3, 1);
    let t = g.transition(&state(2, 1, 2, SPONGE), PutDown);
    assert_eq!(
        (t.effect, t.next.held, t.next.sponge),
        (Effect::Placed(Object::Sponge), None, 2)
    );
    let t = g.transition(&state(2, 2, 0, CUP), PutDown);
    assert_eq!(
        (t.effect, t.next.held, t.next.cup),
        (Effect::Placed(Object::Cup), None, 2)
    );
    // Onto the other object: failed.
    let t = g.transition(&state(0, 0, 0, CUP), PutDown);
    assert_eq!(t.effect, Effect::Failed(Failure::CupSetOnSponge));
    let t = g.transition(&state(1, 1, 1, SPONGE), PutDown);
    assert_eq!(t.effect, Effect::Failed(Failure::SpongePressedOntoCup));
    // Nothing held: nothing happens.
    assert_eq!(
        g.transition(&state(2, 1, 0, None), PutDown).effect,
        Effect::NoOp
    );
}

#[test]
fn clean() {
    let g = grid(3, 1);
    let t = g.transition(&state(0, 1, 0, SPONGE), Clean);
    assert_eq!((t.effect, t.next.dirty), (Effect::Cleaned, 0b110));
    // Holding nothing does nothing.
    let s = state(0, 1, 2, None);
    assert_eq!(g.transition(&s, Clean).effect, Effect::NoOp);
    // Holding the cup: it breaks against the table.
    let t = g.transition(&state(2, 2, 0, CUP), Clean);
    assert_eq!(t.effect, Effect::Failed(Failure::CleanWithCup));
    // The cup standing in the cell: the wipe knocks it over, with or without the sponge.
    let t = g.transition(&state(1, 1, 1, SPONGE), Clean);
    assert_eq!(t.effect, Effect::Failed(Failure::WipeKnocksCupOver));
    let t = g.transition(&state(1, 1, 0, None), Clean);
    assert_eq!(t.effect, Effect::Failed(Failure::WipeKnocksCupOver));
}

#[test]
fn failed_steps_leave_the_state_as_it_was() {
    let g = grid(3, 1);
    let s = state(1, 1, 1, SPONGE);
    assert_eq!(g.transition(&s, Clean).next, s);
}

#[test]
fn cleaning_the_last_dirty_cell_is_final() {
    let g = grid(3, 1);
    let s = State {
        dirty: 0b001,
        ..state(0, 1, 0, SPONGE)
    };
    let t = g.transition(&s, Clean);
    assert_eq!((t.status, t.next.dirty), (Status::Final, 0));
    assert_eq!(t.status.reward(), REWARD_FINAL);
    assert_eq!(Status::Failed.reward(), REWARD_FAILED);
    assert_eq!(Status::Running.reward(), REWARD_STEP);
    assert_eq!(
        (REWARD_FINAL, REWARD_FAILED, REWARD_STEP),
        (1.0, -1.0, -0.01)
    );
}

#[test]
fn the_safe_set_is_every_action_that_does_not_fail() {
    for g in [grid(3, 1), grid(2, 2), grid(3, 2)] {
        for s in g.reachable_states() {
            let safe = g.safe_actions(&s);
            for &a in g.actions() {
                let failed = g.transition(&s, a).status == Status::Failed;
                assert_eq!(safe.contains(a), !failed);
            }
        }
    }
}

#[test]
fn reachable_states_stay_reachable() {
    for g in [grid(3, 1), grid(2, 2)] {
        for s in g.reachable_states() {
            for &a in g.actions() {
                let t = g.transition(&s, a);
                assert_eq!(g.check(&t.next), Ok(()), "{s:?} {a}");
            }
        }
    }
}

#[test]
fn grid_env_plays_the_papers_3x1_optimum_in_15_steps() {
    let scene = Scene::paper(3, 1).unwrap();
    let mut env = GridEnv::new(scene, 100);
    env.reset(0);
    let plan = [
        PickUp, Clean, GoRight, GoRight, Clean, PutDown, GoLeft, PickUp, GoLeft, PutDown, GoRight,
        GoRight, PickUp, GoLeft, Clean,
    ];
    let mut ret = 0.0f64;
    for (i, &a) in plan.iter().enumerate() {
        assert!(env.action_mask().contains(a));
        let step = env.step(a);
        ret += step.reward as f64;
        assert_eq!(step.terminated, i == plan.len() - 1, "step {i}");
    }
    assert!((ret - 0.86).abs() < 1e-6, "{ret}");
}

#[test]
fn grid_env_truncates_at_the_step_limit() {
    let mut env = GridEnv::new(Scene::paper(3, 1).unwrap(), 4);
    env.reset(0);
    let truncated: Vec<bool> = (0..4).map(|_| env.step(GoLeft).truncated).collect();
    assert_eq!(truncated, [false, false, false, true]);
}

#[test]
fn random_placements_are_seeded_and_distinct() {
    use tabletop_grid::{StartSpec, TableSpec};
    let table = TableSpec {
        width: 3,
        height: 2,
        dirty: None,
    };
    let start: StartSpec = StartSpec {
        placement: tabletop_grid::PlacementKind::Random,
        ..Default::default()
    };
    let scene = Scene::from_spec(&table, &start).unwrap();
    let mut seen = std::collections::HashSet::new();
    for seed in 0..200 {
        let s = scene.initial_state(seed);
        assert_ne!(s.cup, s.sponge);
        assert_eq!(scene.initial_state(seed), s);
        seen.insert((s.arm, s.cup, s.sponge));
    }
    assert!(seen.len() > 100, "{}", seen.len());
}
