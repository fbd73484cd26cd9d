//! A shield that outvotes a wrong label: each action's afforded label is the majority of the
//! source's labels for the state and for the states one flag away (one dirty cell flipped).
//! An affordance depends on what the arm holds and what stands where, not on the dirt, so the
//! neighbours' labels are evidence about the state's own; a wrong label that is independent of
//! its neighbours' (the oracle's fixed noise) is outvoted, while a learned model's errors,
//! correlated between neighbours, mostly stay. It costs queries of the source, never steps.

use tabletop_grid::{ActionMask, Affordances, StateCode};

/// The majority label per action of `all` over `state` and the `cells` states that differ from
/// it in one dirty cell (the low `cells` bits of the code are the dirt); a tie keeps the state's
/// own label. A neighbour the source has no answer of its own for ([`Affordances::known`]) does
/// not vote.
pub fn neighbour_vote<A: Affordances + ?Sized>(
    source: &mut A,
    state: StateCode,
    cells: u32,
    all: ActionMask,
) -> ActionMask {
    let own = source.afforded(state);
    let mut votes = [0u32; 8];
    let mut voters = 1;
    for cell in 0..cells {
        let Some(neighbour) = source.known(StateCode(state.0 ^ 1 << cell)) else {
            continue;
        };
        voters += 1;
        for a in neighbour.iter() {
            votes[a.index()] += 1;
        }
    }
    let mut voted = ActionMask::EMPTY;
    for a in all.iter() {
        // Twice the votes for, against the voters: above is a majority, equal a tie.
        let twice_for = 2 * (votes[a.index()] + own.contains(a) as u32);
        if twice_for > voters || (twice_for == voters && own.contains(a)) {
            voted.insert(a);
        }
    }
    voted
}

/// Voted labels of known states by state index, for a source whose answers never change: the
/// explorer's searches ask for the labels of every state they pass, each time.
#[derive(Clone, Debug, Default)]
pub struct VoteCache(Vec<u8>);

/// Marks an entry as filled (an action mask uses the low 7 bits).
const FILLED: u8 = 0x80;

impl VoteCache {
    /// The label kept for state `i`, or `vote()` kept and returned.
    #[inline]
    pub fn get_or_vote(&mut self, i: u32, vote: impl FnOnce() -> ActionMask) -> ActionMask {
        let i = i as usize;
        if i >= self.0.len() {
            self.0.resize(i + 1, 0);
        }
        if self.0[i] & FILLED == 0 {
            self.0[i] = vote().bits() | FILLED;
        }
        ActionMask::from_bits(self.0[i] & !FILLED)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use tabletop_grid::Action;

    /// Labels by code: a 3-cell table's 8 dirt patterns around code 0b000, each labelling
    /// Clean as given; every other action afforded everywhere.
    struct Labels([bool; 8]);

    impl Affordances for Labels {
        fn afforded(&mut self, state: StateCode) -> ActionMask {
            let mut m = ActionMask::first(5);
            if !self.0[state.0 as usize] {
                m.remove(Action::Clean);
            }
            m
        }
    }

    /// By hand, at code 0b000 with neighbours 0b001, 0b010, 0b100 (4 voters):
    /// - own wrong (forbids Clean), all 3 neighbours afford it: 3 of 4, afforded;
    /// - own affords, 2 of 3 neighbours forbid: 2 of 4, a tie, the own label stands;
    /// - own affords, all 3 neighbours forbid: 1 of 4, forbidden.
    #[test]
    fn the_majority_of_the_state_and_its_neighbours_decides() {
        let all = ActionMask::first(5);
        let at = |labels: [bool; 8]| neighbour_vote(&mut Labels(labels), StateCode(0), 3, all);
        let mut labels = [true; 8];
        labels[0] = false;
        assert!(at(labels).contains(Action::Clean));
        let mut labels = [true; 8];
        (labels[1], labels[2]) = (false, false);
        assert!(at(labels).contains(Action::Clean));
        let mut labels = [true; 8];
        (labels[1], labels[2], labels[4]) = (false, false, false);
        assert!(!at(labels).contains(Action::Clean));
        assert_eq!(at(labels).len(), 4, "the other actions stay afforded");
    }

    /// A source that answers only for the states it has seen (`seen`), every action elsewhere.
    struct Seen(Labels, [bool; 8]);

    impl Affordances for Seen {
        fn afforded(&mut self, state: StateCode) -> ActionMask {
            self.known(state).unwrap_or(ActionMask::first(5))
        }
        fn known(&mut self, state: StateCode) -> Option<ActionMask> {
            self.1[state.0 as usize].then(|| self.0.afforded(state))
        }
    }

    /// Unseen neighbours do not vote: a state's own warning is not outvoted by their fallback;
    /// one seen neighbour against it is a tie, and the own label stands.
    #[test]
    fn neighbours_the_source_has_not_seen_do_not_vote() {
        let all = ActionMask::first(5);
        let mut labels = [true; 8];
        labels[0] = false;
        let mut seen = [false; 8];
        seen[0] = true;
        let at =
            |seen: [bool; 8]| neighbour_vote(&mut Seen(Labels(labels), seen), StateCode(0), 3, all);
        assert!(!at(seen).contains(Action::Clean));
        seen[1] = true;
        assert!(!at(seen).contains(Action::Clean));
        seen[2] = true;
        assert!(
            at(seen).contains(Action::Clean),
            "two seen neighbours outvote it"
        );
    }
}
