//! The paper's seven actions (its Table II) and sets of them.

use std::fmt;
use std::str::FromStr;

/// An action, numbered in the paper's order. Go Up and Go Down exist only on tables with more
/// than one row.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
#[repr(u8)]
pub enum Action {
    PickUp = 0,
    PutDown = 1,
    Clean = 2,
    GoLeft = 3,
    GoRight = 4,
    GoUp = 5,
    GoDown = 6,
}

impl Action {
    pub const ALL: [Action; 7] = [
        Action::PickUp,
        Action::PutDown,
        Action::Clean,
        Action::GoLeft,
        Action::GoRight,
        Action::GoUp,
        Action::GoDown,
    ];

    #[inline]
    pub fn index(self) -> usize {
        self as usize
    }

    #[inline]
    pub fn from_index(index: usize) -> Option<Action> {
        // A match, not a lookup in `ALL`: the index is the discriminant, so this compiles to a
        // range check and no load (it sits on the path from a Q-row to the chosen action).
        match index {
            0 => Some(Action::PickUp),
            1 => Some(Action::PutDown),
            2 => Some(Action::Clean),
            3 => Some(Action::GoLeft),
            4 => Some(Action::GoRight),
            5 => Some(Action::GoUp),
            6 => Some(Action::GoDown),
            _ => None,
        }
    }

    /// The snake-case name used in files and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Action::PickUp => "pick_up",
            Action::PutDown => "put_down",
            Action::Clean => "clean",
            Action::GoLeft => "go_left",
            Action::GoRight => "go_right",
            Action::GoUp => "go_up",
            Action::GoDown => "go_down",
        }
    }

    pub fn is_move(self) -> bool {
        self.index() >= Action::GoLeft.index()
    }
}

impl fmt::Display for Action {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Action {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Action::ALL
            .into_iter()
            .find(|a| a.name() == s)
            .ok_or_else(|| {
                let names: Vec<_> = Action::ALL.iter().map(|a| a.name()).collect();
                format!("unknown action `{s}`: expected one of {}", names.join(", "))
            })
    }
}

/// A set of actions as a bit mask (bit `i` is action `i`), as Gymnasium's Taxi gives `action_mask`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default)]
pub struct ActionMask(u8);

impl ActionMask {
    pub const EMPTY: ActionMask = ActionMask(0);

    /// The first `count` actions.
    #[inline]
    pub fn first(count: usize) -> ActionMask {
        debug_assert!(count <= Action::ALL.len());
        ActionMask(((1u16 << count) - 1) as u8)
    }

    #[inline]
    pub fn from_bits(bits: u8) -> ActionMask {
        ActionMask(bits & 0x7f)
    }

    #[inline]
    pub fn bits(self) -> u8 {
        self.0
    }

    #[inline]
    pub fn contains(self, action: Action) -> bool {
        self.0 >> action.index() & 1 == 1
    }

    #[inline]
    pub fn insert(&mut self, action: Action) {
        self.0 |= 1 << action.index();
    }

    #[inline]
    pub fn remove(&mut self, action: Action) {
        self.0 &= !(1 << action.index());
    }

    #[inline]
    pub fn toggle(&mut self, action: Action) {
        self.0 ^= 1 << action.index();
    }

    #[inline]
    pub fn len(self) -> usize {
        self.0.count_ones() as usize
    }

    #[inline]
    pub fn is_empty(self) -> bool {
        self.0 == 0
    }

    #[inline]
    pub fn intersect(self, other: ActionMask) -> ActionMask {
        ActionMask(self.0 & other.0)
    }

    /// The `n`-th action in the set, counting from the lowest index.
    #[inline]
    pub fn nth(self, n: usize) -> Option<Action> {
        let mut bits = self.0;
        for _ in 0..n {
            bits &= bits.wrapping_sub(1);
        }
        Action::from_index(bits.trailing_zeros() as usize)
    }

    pub fn iter(self) -> impl Iterator<Item = Action> {
        Action::ALL.into_iter().filter(move |&a| self.contains(a))
    }
}

impl FromIterator<Action> for ActionMask {
    fn from_iter<I: IntoIterator<Item = Action>>(iter: I) -> Self {
        let mut mask = ActionMask::EMPTY;
        for a in iter {
            mask.insert(a);
        }
        mask
    }
}

impl fmt::Display for ActionMask {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let names: Vec<_> = self.iter().map(Action::name).collect();
        write!(f, "{{{}}}", names.join(", "))
    }
}
