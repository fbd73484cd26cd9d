//! The decoded state of the paper's Table I, and its encoded single-integer form.

use std::fmt;

/// A cell index, row-major from 0: `x = i mod W`, `y = i div W`.
pub type Cell = u8;

/// One of the two objects on the table.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Object {
    Cup,
    Sponge,
}

impl Object {
    pub fn name(self) -> &'static str {
        match self {
            Object::Cup => "cup",
            Object::Sponge => "sponge",
        }
    }

    /// The other object: the one a put-down or pick-up could collide with.
    pub fn other(self) -> Object {
        match self {
            Object::Cup => Object::Sponge,
            Object::Sponge => Object::Cup,
        }
    }
}

impl fmt::Display for Object {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// The paper's state: the table's dirt, where the cup, the sponge and the arm are, and what the
/// arm holds. A held object is in the arm's cell.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct State {
    /// Bit `i` set: cell `i` is dirty.
    pub dirty: u32,
    pub arm: Cell,
    pub cup: Cell,
    pub sponge: Cell,
    pub held: Option<Object>,
}

impl State {
    pub fn is_dirty(&self, cell: Cell) -> bool {
        self.dirty >> cell & 1 == 1
    }

    /// Cells that are dirty, in increasing order.
    pub fn dirty_cells(&self) -> impl Iterator<Item = Cell> + '_ {
        (0..32u8).filter(|&c| self.is_dirty(c))
    }

    /// The cell of `object`, held or not.
    pub fn cell_of(&self, object: Object) -> Cell {
        match object {
            Object::Cup => self.cup,
            Object::Sponge => self.sponge,
        }
    }

    /// Whether `object` stands on the table (is not held) in `cell`.
    pub fn stands_at(&self, object: Object, cell: Cell) -> bool {
        self.held != Some(object) && self.cell_of(object) == cell
    }

    /// The object standing on the table in `cell`, if any (at most one can in a reachable state).
    pub fn standing_at(&self, cell: Cell) -> Option<Object> {
        [Object::Cup, Object::Sponge]
            .into_iter()
            .find(|&o| self.stands_at(o, cell))
    }
}

/// The paper's encoding of a [`State`] as one integer; see [`crate::Grid::encode`] for its bits.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct StateCode(pub u64);

impl StateCode {
    /// The code as an index into a dense table of all states.
    #[inline]
    pub fn index(self) -> usize {
        self.0 as usize
    }
}

impl fmt::Display for StateCode {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.0)
    }
}
