//! Contextual affordances: which actions a source deems safe in a state.
//!
//! The trait lives here, with the domain, so that sources built elsewhere (an oracle from the
//! rules, a learned model) need not depend on the learner.

use crate::action::ActionMask;
use crate::grid::Grid;
use crate::state::StateCode;

/// A source of contextual affordances: the set `A_s` of actions predicted not to lead to a
/// failed state from `state` (paper, Algorithm 2).
pub trait Affordances {
    fn afforded(&mut self, state: StateCode) -> ActionMask;
}

impl<A: Affordances + ?Sized> Affordances for Box<A> {
    #[inline]
    fn afforded(&mut self, state: StateCode) -> ActionMask {
        (**self).afforded(state)
    }
}

/// No affordances: every action is afforded, so learning is the paper's classic ε-greedy SARSA.
#[derive(Clone, Copy, Debug)]
pub struct NoAffordances {
    all: ActionMask,
}

impl NoAffordances {
    pub fn new(grid: &Grid) -> NoAffordances {
        NoAffordances {
            all: grid.all_actions(),
        }
    }
}

impl Affordances for NoAffordances {
    #[inline]
    fn afforded(&mut self, _state: StateCode) -> ActionMask {
        self.all
    }
}
