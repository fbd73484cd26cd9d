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

    /// The answer for `state` if the source has one of its own: a source that answers from what
    /// it has seen (a camera model) has none for a state it never saw, where
    /// [`Affordances::afforded`] falls back to every action. A vote of neighbours leaves such
    /// a state out rather than count its fallback.
    fn known(&mut self, state: StateCode) -> Option<ActionMask> {
        Some(self.afforded(state))
    }

    /// Whether a state's answer never changes, so that a caller may keep it instead of asking
    /// again (a source with per-query noise answers anew each time).
    fn is_fixed(&self) -> bool {
        false
    }

    /// What the source has learned since it was made (a source that learns as a run goes),
    /// to be saved with the run's checkpoint; `None` for a source that learns nothing. A source
    /// may first learn what it was waiting to (the same in a run that is never resumed).
    fn learned(&mut self) -> Option<Vec<u8>> {
        None
    }

    /// Takes back what [`Affordances::learned`] gave, so that a resumed run answers as an
    /// uninterrupted one.
    fn restore_learned(&mut self, _bytes: &[u8]) -> Result<(), String> {
        Err("this source learns nothing to restore".into())
    }
}

impl<A: Affordances + ?Sized> Affordances for Box<A> {
    #[inline]
    fn afforded(&mut self, state: StateCode) -> ActionMask {
        (**self).afforded(state)
    }

    fn known(&mut self, state: StateCode) -> Option<ActionMask> {
        (**self).known(state)
    }

    fn is_fixed(&self) -> bool {
        (**self).is_fixed()
    }

    fn learned(&mut self) -> Option<Vec<u8>> {
        (**self).learned()
    }

    fn restore_learned(&mut self, bytes: &[u8]) -> Result<(), String> {
        (**self).restore_learned(bytes)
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

    fn is_fixed(&self) -> bool {
        true
    }
}

/// Afforded sets worked out in advance for every state of a table (from a learned model, say),
/// so that a query inside SARSA is one lookup. States left out afford every action.
#[derive(Clone, PartialEq, Eq)]
pub struct AffordanceTable {
    grid: Grid,
    /// One mask per state code.
    masks: Vec<u8>,
}

impl AffordanceTable {
    /// A table affording every action everywhere, to be filled with [`AffordanceTable::set`].
    /// `None` when the grid's codes are too many to hold one byte each (over 2^28).
    pub fn new(grid: Grid) -> Option<AffordanceTable> {
        let states = usize::try_from(grid.state_count())
            .ok()
            .filter(|&n| n <= 1 << 28)?;
        Some(AffordanceTable {
            grid,
            masks: vec![grid.all_actions().bits(); states],
        })
    }

    pub fn grid(&self) -> Grid {
        self.grid
    }

    pub fn set(&mut self, state: StateCode, afforded: ActionMask) {
        self.masks[state.0 as usize] = afforded.intersect(self.grid.all_actions()).bits();
    }

    pub fn get(&self, state: StateCode) -> ActionMask {
        ActionMask::from_bits(self.masks[state.0 as usize])
    }
}

impl std::fmt::Debug for AffordanceTable {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "AffordanceTable({}x{})",
            self.grid.width(),
            self.grid.height()
        )
    }
}

impl Affordances for AffordanceTable {
    #[inline]
    fn afforded(&mut self, state: StateCode) -> ActionMask {
        self.get(state)
    }

    fn is_fixed(&self) -> bool {
        true
    }
}
