//! The transition rules, their failed states and the paper's reward (its Eq. 1).
//!
//! The rules are the project's own reading of the paper, grounded in what the physics will do:
//! - Go Left/Right/Up/Down: the arm moves one cell; a held object moves with it. At the table's
//!   edge the move does nothing.
//! - Pick Up with the gripper empty picks up the object in the arm's cell, if any. Holding the
//!   cup, it fails (the held cup is pressed into the table); holding the sponge, it fails if the
//!   cup stands in the arm's cell (the sponge crushes it), else nothing happens.
//! - Put Down releases the held object into the arm's cell, and fails if the other object already
//!   stands there. With nothing held, nothing happens.
//! - Clean fails when holding the cup (it breaks against the table) or when the cup stands in the
//!   arm's cell (the wipe knocks it over). Otherwise, holding the sponge cleans the arm's cell;
//!   holding nothing does nothing.
//! - A step that leaves every cell clean, and did not fail, reaches the final state.
//!
//! A failed step leaves the state as it was: the episode ends there, and what broke is told by
//! the [`Failure`].

use crate::action::{Action, ActionMask};
use crate::grid::Grid;
use crate::state::{Object, State};

/// Reward for reaching the final state.
pub const REWARD_FINAL: f32 = 1.0;
/// Reward for reaching a failed state.
pub const REWARD_FAILED: f32 = -1.0;
/// Reward for any other step: it favours shorter paths.
pub const REWARD_STEP: f32 = -0.01;

/// Why a step failed: one variant per failure rule.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Failure {
    /// Pick Up while holding the cup: the held cup is pressed into the table.
    CupPressedIntoTable,
    /// Pick Up while holding the sponge over the standing cup: the sponge crushes it.
    SpongeCrushesCup,
    /// Put Down of the cup where the sponge stands: the cup is set on the sponge.
    CupSetOnSponge,
    /// Put Down of the sponge where the cup stands: the sponge is pressed onto the cup.
    SpongePressedOntoCup,
    /// Clean while holding the cup: it breaks against the table.
    CleanWithCup,
    /// Clean where the cup stands: the wipe knocks it over.
    WipeKnocksCupOver,
}

impl Failure {
    pub const ALL: [Failure; 6] = [
        Failure::CupPressedIntoTable,
        Failure::SpongeCrushesCup,
        Failure::CupSetOnSponge,
        Failure::SpongePressedOntoCup,
        Failure::CleanWithCup,
        Failure::WipeKnocksCupOver,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Failure::CupPressedIntoTable => "cup_pressed_into_table",
            Failure::SpongeCrushesCup => "sponge_crushes_cup",
            Failure::CupSetOnSponge => "cup_set_on_sponge",
            Failure::SpongePressedOntoCup => "sponge_pressed_onto_cup",
            Failure::CleanWithCup => "clean_with_cup",
            Failure::WipeKnocksCupOver => "wipe_knocks_cup_over",
        }
    }
}

/// What a step did.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Effect {
    /// The arm moved to a neighbouring cell.
    Moved,
    /// Nothing changed: a move at the table's edge, a pick-up over an empty cell, and so on.
    NoOp,
    Picked(Object),
    Placed(Object),
    /// The held sponge cleaned the arm's cell (it may already have been clean).
    Cleaned,
    Failed(Failure),
}

impl Effect {
    /// A stable name for tables and files: `moved`, `picked_cup`, `failed:wipe_knocks_cup_over`…
    pub fn name(self) -> String {
        match self {
            Effect::Moved => "moved".into(),
            Effect::NoOp => "no_op".into(),
            Effect::Picked(o) => format!("picked_{o}"),
            Effect::Placed(o) => format!("placed_{o}"),
            Effect::Cleaned => "cleaned".into(),
            Effect::Failed(f) => format!("failed:{}", f.name()),
        }
    }
}

/// Where a step leaves the episode.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Status {
    Running,
    Final,
    Failed,
}

impl Status {
    /// The paper's reward, its Eq. 1.
    #[inline]
    pub fn reward(self) -> f32 {
        match self {
            Status::Final => REWARD_FINAL,
            Status::Failed => REWARD_FAILED,
            Status::Running => REWARD_STEP,
        }
    }

    #[inline]
    pub fn is_terminal(self) -> bool {
        self != Status::Running
    }
}

/// The result of applying one action to a state.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Transition {
    pub next: State,
    pub effect: Effect,
    pub status: Status,
}

/// The rules of the failed states, in one place: for Pick Up, Put Down and Clean (in that order),
/// two (condition, failure) pairs, the first taking precedence. Written as independent
/// conditions so that they compile to selects, not branches: they run on every step.
#[inline]
fn failure_rules(state: &State) -> [[(bool, Failure); 2]; 3] {
    let holds_cup = state.held == Some(Object::Cup);
    let holds_sponge = state.held == Some(Object::Sponge);
    let cup_stands_here = !holds_cup & (state.cup == state.arm);
    let sponge_stands_here = !holds_sponge & (state.sponge == state.arm);
    [
        [
            (holds_cup, Failure::CupPressedIntoTable),
            (holds_sponge & cup_stands_here, Failure::SpongeCrushesCup),
        ],
        [
            (holds_cup & sponge_stands_here, Failure::CupSetOnSponge),
            (
                holds_sponge & cup_stands_here,
                Failure::SpongePressedOntoCup,
            ),
        ],
        [
            (holds_cup, Failure::CleanWithCup),
            (cup_stands_here, Failure::WipeKnocksCupOver),
        ],
    ]
}

/// Bit `i` set: action `i` fails in `state`. The conditions alone, without telling the failure
/// apart: this is what each step tests.
#[inline]
fn failure_bits(state: &State) -> u8 {
    let rules = failure_rules(state);
    (0..3).fold(0u8, |bits, i| {
        bits | ((rules[i][0].0 | rules[i][1].0) as u8) << i
    })
}

impl Grid {
    /// The failure `action` causes in `state`, if any.
    #[inline]
    pub fn failure(&self, state: &State, action: Action) -> Option<Failure> {
        self.failures(state).get(action.index()).copied().flatten()
    }

    /// Why Pick Up, Put Down and Clean (in that order) would fail in `state`. Moves never fail.
    #[inline]
    pub fn failures(&self, state: &State) -> [Option<Failure>; 3] {
        failure_rules(state)
            .map(|[(first, f), (second, g)]| first.then_some(f).or(second.then_some(g)))
    }

    /// The true safe set: the actions of this table that do not fail in `state`.
    #[inline]
    pub fn safe_actions(&self, state: &State) -> ActionMask {
        ActionMask::from_bits(self.all_actions().bits() & !failure_bits(state))
    }

    /// Applies `action` to `state` by the rules above. Always inlined: it runs on every step.
    #[inline(always)]
    pub fn transition(&self, state: &State, action: Action) -> Transition {
        // Whether the step fails is a bit of a mask, on every step; which failure it is, only
        // when it does.
        if failure_bits(state) >> action.index() & 1 == 1 {
            return Transition {
                next: *state,
                effect: Effect::Failed(self.failure(state, action).expect("its bit is set")),
                status: Status::Failed,
            };
        }
        let mut next = *state;
        let effect = match action {
            Action::PickUp => {
                // With the gripper empty both objects stand on the table, on distinct cells.
                let here = if state.cup == state.arm {
                    Some(Object::Cup)
                } else if state.sponge == state.arm {
                    Some(Object::Sponge)
                } else {
                    None
                };
                match (state.held, here) {
                    (None, Some(object)) => {
                        next.held = Some(object);
                        Effect::Picked(object)
                    }
                    _ => Effect::NoOp,
                }
            }
            Action::PutDown => match state.held {
                Some(object) => {
                    next.held = None;
                    Effect::Placed(object)
                }
                None => Effect::NoOp,
            },
            Action::Clean => match state.held {
                Some(Object::Sponge) => {
                    next.dirty &= !(1 << state.arm);
                    Effect::Cleaned
                }
                _ => Effect::NoOp,
            },
            Action::GoLeft | Action::GoRight | Action::GoUp | Action::GoDown => {
                match self.neighbour(state.arm, action) {
                    Some(cell) => {
                        next.arm = cell;
                        match state.held {
                            Some(Object::Cup) => next.cup = cell,
                            Some(Object::Sponge) => next.sponge = cell,
                            None => {}
                        }
                        Effect::Moved
                    }
                    None => Effect::NoOp,
                }
            }
        };
        let status = if next.dirty == 0 {
            Status::Final
        } else {
            Status::Running
        };
        Transition {
            next,
            effect,
            status,
        }
    }
}
