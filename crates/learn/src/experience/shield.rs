//! The shield an agent keeps to: the source's afforded set, corrected by experience in
//! adaptive mode and voted on over the neighbours with the vote.

use tabletop_grid::{ActionMask, Affordances, StateCode};

use crate::model::{Model, StateIndex};
use crate::policy::Mode;
use crate::vote::{VoteCache, neighbour_vote};

/// The afforded set a shield keeps to: the source's, corrected by experience in adaptive mode;
/// an empty set stands for every action.
pub struct Shielded<'a, A: ?Sized> {
    pub source: &'a mut A,
    /// Set in adaptive mode.
    pub model: Option<&'a Model>,
    pub all: ActionMask,
    /// With the neighbours' vote: the table's cells.
    pub vote: Option<u32>,
    /// Where the voted labels of known states are kept, for a source whose answers never change.
    pub votes: Option<&'a mut VoteCache>,
}

impl<A: Affordances + ?Sized> Affordances for Shielded<'_, A> {
    #[inline]
    fn afforded(&mut self, state: StateCode) -> ActionMask {
        let known = self.model.and_then(|m| m.get(state));
        let label = self.label(state);
        self.corrected(label, known)
    }
}

impl<A: Affordances + ?Sized> Shielded<'_, A> {
    /// [`Affordances::afforded`] for the known state `i` of `model` (the shield's own), without
    /// looking its code up: the explorer's searches ask this of every state they pass.
    #[inline]
    pub fn afforded_at(&mut self, model: &Model, i: StateIndex) -> ActionMask {
        let known = model.state(i);
        let own = self.model.is_some();
        let label = match (self.vote, self.votes.as_deref_mut()) {
            (Some(cells), Some(votes)) if self.source.is_fixed() => {
                let (source, all) = (&mut *self.source, self.all);
                votes.get_or_vote(i, || neighbour_vote(source, known.code, cells, all))
            }
            _ => self.label(known.code),
        };
        self.corrected(label, own.then_some(known))
    }

    /// The source's label of `state`, or the neighbours' vote on it.
    #[inline]
    fn label(&mut self, state: StateCode) -> ActionMask {
        match self.vote {
            Some(cells) => neighbour_vote(self.source, state, cells, self.all),
            None => self.source.afforded(state),
        }
    }

    #[inline]
    fn corrected(&mut self, label: ActionMask, known: Option<&crate::model::Known>) -> ActionMask {
        let afforded = label.intersect(self.all);
        let afforded = match known {
            Some(k) => Model::correct_known(k, afforded).intersect(self.all),
            None => afforded,
        };
        if afforded.is_empty() {
            self.all
        } else {
            afforded
        }
    }
}

/// `A_s` as `mode` keeps to it: corrected by `model` in adaptive mode, voted on over `vote`
/// cells' neighbours when set.
pub fn shielded<'a, A: Affordances + ?Sized>(
    source: &'a mut A,
    model: &'a Model,
    mode: Mode,
    all: ActionMask,
    vote: Option<u32>,
    votes: Option<&'a mut VoteCache>,
) -> Shielded<'a, A> {
    Shielded {
        source,
        model: (mode == Mode::Adaptive).then_some(model),
        all,
        vote,
        votes,
    }
}
