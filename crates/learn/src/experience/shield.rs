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
        self.corrected(state, label, known)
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
        self.corrected(known.code, label, own.then_some(known))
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
    fn corrected(
        &mut self,
        state: StateCode,
        label: ActionMask,
        known: Option<&crate::model::Known>,
    ) -> ActionMask {
        // A pair seen both to fail and not is the source's own call on the state (a camera's, of
        // the moment), not outvoted by its neighbours' answers from other moments.
        let label = match known {
            Some(k) if !k.varied.is_empty() && self.vote.is_some() => {
                let own = self.source.afforded(state);
                ActionMask::from_bits(
                    (label.bits() & !k.varied.bits()) | (own.bits() & k.varied.bits()),
                )
            }
            _ => label,
        };
        let afforded = label.intersect(self.all);
        // A failure kept for its objects' placement keeps the action out whatever the dirt,
        // unless this very state has seen it safe.
        let afforded = match self.model {
            Some(m) => ActionMask::from_bits(afforded.bits() & !m.failed_by_objects(state).bits()),
            None => afforded,
        };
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::test_step;
    use tabletop_grid::{Action, Status};

    struct Every(ActionMask);
    impl Affordances for Every {
        fn afforded(&mut self, _state: StateCode) -> ActionMask {
            self.0
        }
    }

    /// Clean afforded everywhere but in state 0b000 (a camera's warning of the moment there).
    struct WarnsAtZero(ActionMask);
    impl Affordances for WarnsAtZero {
        fn afforded(&mut self, state: StateCode) -> ActionMask {
            let mut m = self.0;
            if state.0 == 0 {
                m.remove(Action::Clean);
            }
            m
        }
    }

    /// At 0b000, with the vote over its 3 neighbours (which afford Clean), Clean is outvoted
    /// back in while its outcomes agree; once it has both failed and not there, the source's
    /// own warning stands.
    #[test]
    fn a_pair_seen_both_ways_is_the_sources_own_call() {
        let all = ActionMask::first(5);
        let mut source = WarnsAtZero(all);
        let mut model = Model::new();
        let shield = |source: &mut WarnsAtZero, model: &Model| {
            Shielded {
                source,
                model: Some(model),
                all,
                vote: Some(3),
                votes: None,
            }
            .afforded(StateCode(0))
        };
        assert!(shield(&mut source, &model).contains(Action::Clean));
        model.observe(
            StateCode(0),
            Action::Clean,
            &test_step(1, -1.0, Status::Failed),
        );
        assert!(!shield(&mut source, &model).contains(Action::Clean));
        model.observe(
            StateCode(0),
            Action::Clean,
            &test_step(0, -0.01, Status::Running),
        );
        assert!(
            model
                .get(StateCode(0))
                .unwrap()
                .varied
                .contains(Action::Clean)
        );
        assert!(!shield(&mut source, &model).contains(Action::Clean));
        // Experience leaves it to the label: where that affords it, so does the correction.
        let k = model.get(StateCode(0)).unwrap();
        assert!(Model::correct_known(k, all).contains(Action::Clean));
    }

    /// Codes of 3 dirt bits: 0b10_101 and 0b10_011 are one placement of the objects (`0b10`)
    /// under other dirt, 0b11_011 another. Pick Up fails in the first: it is kept out of the
    /// second, not of the third, and a state of the placement that saw it safe keeps it.
    #[test]
    fn a_failure_kept_by_objects_keeps_the_action_out_whatever_the_dirt() {
        let all = ActionMask::first(5);
        let mut model = Model::new();
        model.keep_failures_by_objects(3);
        let failed = test_step(0b10_101, -1.0, Status::Failed);
        model.observe(StateCode(0b10_101), Action::PickUp, &failed);
        let safe = test_step(0b10_110, -0.01, Status::Running);
        model.observe(StateCode(0b10_110), Action::PickUp, &safe);
        let mut source = Every(all);
        let mut shield = Shielded {
            source: &mut source,
            model: Some(&model),
            all,
            vote: None,
            votes: None,
        };
        assert!(
            !shield
                .afforded(StateCode(0b10_011))
                .contains(Action::PickUp)
        );
        assert!(
            shield
                .afforded(StateCode(0b11_011))
                .contains(Action::PickUp)
        );
        assert!(
            shield
                .afforded(StateCode(0b10_110))
                .contains(Action::PickUp)
        );
        // Kept only once asked for: without it, the failure stays with its own state.
        let mut plain = Model::new();
        plain.observe(StateCode(0b10_101), Action::PickUp, &failed);
        assert_eq!(
            plain.failed_by_objects(StateCode(0b10_011)),
            ActionMask::EMPTY
        );
        plain.keep_failures_by_objects(3);
        assert!(
            plain
                .failed_by_objects(StateCode(0b10_011))
                .contains(Action::PickUp)
        );
    }
}
