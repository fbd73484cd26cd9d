//! The table's dimensions and the paper's state encoding.

use crate::action::{Action, ActionMask};
use crate::error::GridError;
use crate::state::{Cell, Object, State, StateCode};

/// Largest table side, in cells.
pub const MAX_SIDE: u32 = 16;
/// Largest number of cells: the dirty flags must fit a `u32`, the encoded state a `u64`.
pub const MAX_CELLS: u32 = 32;

/// A `width × height` table of cells and the paper's encoding of its states.
///
/// The code of a state, from the lowest bit: `n` dirty flags (bit `i` for cell `i`, 1 = dirty),
/// then `ceil(log2 n)` bits each for the arm cell, the sponge cell and the cup cell, and in the
/// highest bits the held object (0 none, 1 cup, 2 sponge). So there are `3 · 2^(n + 3·ceil(log2 n))`
/// codes, the paper's Table III; codes with a cell index `>= n` are unused.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Grid {
    width: u8,
    height: u8,
    cells: u8,
    position_bits: u8,
    /// Per cell, where Go Left, Right, Up and Down lead (the cell itself at an edge): moves are
    /// on the hot path, and this spares them a division by the width.
    moves: [[Cell; 4]; MAX_CELLS as usize],
}

impl Grid {
    pub fn new(width: u32, height: u32) -> Result<Grid, GridError> {
        for (field, value) in [("width", width), ("height", height)] {
            if value == 0 || value > MAX_SIDE {
                return Err(GridError::Side {
                    field,
                    value,
                    max: MAX_SIDE,
                });
            }
        }
        let cells = width * height;
        if !(2..=MAX_CELLS).contains(&cells) {
            return Err(GridError::CellCount {
                width,
                height,
                cells,
                max: MAX_CELLS,
            });
        }
        let mut moves = [[0; 4]; MAX_CELLS as usize];
        for cell in 0..cells {
            let (x, y) = (cell % width, cell / width);
            let to = |ok: bool, other: u32| (if ok { other } else { cell }) as Cell;
            moves[cell as usize] = [
                to(x > 0, cell.wrapping_sub(1)),
                to(x + 1 < width, cell + 1),
                to(y + 1 < height, cell + width),
                to(y > 0, cell.wrapping_sub(width)),
            ];
        }
        Ok(Grid {
            width: width as u8,
            height: height as u8,
            cells: cells as u8,
            position_bits: (u32::BITS - (cells - 1).leading_zeros()) as u8,
            moves,
        })
    }

    #[inline]
    pub fn width(&self) -> u32 {
        self.width as u32
    }

    #[inline]
    pub fn height(&self) -> u32 {
        self.height as u32
    }

    /// `n`, the number of cells.
    #[inline]
    pub fn cells(&self) -> u32 {
        self.cells as u32
    }

    /// `ceil(log2 n)`: the bits of one position in the code.
    #[inline]
    pub fn position_bits(&self) -> u32 {
        self.position_bits as u32
    }

    /// The number of state codes, as in the paper's Table III.
    pub fn state_count(&self) -> u64 {
        3u64 << (self.cells() + 3 * self.position_bits())
    }

    /// 5 actions on a one-row table (Go Up and Go Down disabled), 7 otherwise.
    #[inline]
    pub fn action_count(&self) -> usize {
        if self.height == 1 { 5 } else { 7 }
    }

    #[inline]
    pub fn actions(&self) -> &'static [Action] {
        &Action::ALL[..self.action_count()]
    }

    /// Every action of this table.
    #[inline]
    pub fn all_actions(&self) -> ActionMask {
        ActionMask::first(self.action_count())
    }

    /// The number of (state, action) pairs, as in the paper's Table III.
    pub fn pair_count(&self) -> u64 {
        self.state_count() * self.action_count() as u64
    }

    /// Every cell dirty.
    #[inline]
    pub fn all_dirty(&self) -> u32 {
        ((1u64 << self.cells) - 1) as u32
    }

    /// `(x, y)` of a cell.
    #[inline]
    pub fn xy(&self, cell: Cell) -> (u32, u32) {
        (cell as u32 % self.width(), cell as u32 / self.width())
    }

    /// The cell at `(x, y)`.
    #[inline]
    pub fn cell_at(&self, x: u32, y: u32) -> Cell {
        debug_assert!(x < self.width() && y < self.height());
        (y * self.width() + x) as Cell
    }

    /// The cell a move action leads to, or `None` at the table's edge (and for other actions).
    #[inline]
    pub fn neighbour(&self, cell: Cell, action: Action) -> Option<Cell> {
        let direction = action.index().checked_sub(Action::GoLeft.index())?;
        let to = self.moves[cell as usize][direction];
        (to != cell).then_some(to)
    }

    /// The paper's single-integer code of `state`.
    #[inline]
    pub fn encode(&self, state: &State) -> StateCode {
        let n = self.cells as u32;
        let p = self.position_bits as u32;
        let held = match state.held {
            None => 0u64,
            Some(Object::Cup) => 1,
            Some(Object::Sponge) => 2,
        };
        StateCode(
            state.dirty as u64
                | (state.arm as u64) << n
                | (state.sponge as u64) << (n + p)
                | (state.cup as u64) << (n + 2 * p)
                | held << (n + 3 * p),
        )
    }

    /// The exact inverse of [`Grid::encode`] for the codes it produces, checking every field.
    pub fn decode(&self, code: StateCode) -> Result<State, GridError> {
        let bad = |reason: String| GridError::Code {
            code: code.0,
            width: self.width(),
            height: self.height(),
            reason,
        };
        if code.0 >= self.state_count() {
            return Err(bad(format!("codes end at {}", self.state_count() - 1)));
        }
        let state = self.decode_fields(code);
        for (name, cell) in [
            ("arm", state.arm),
            ("sponge", state.sponge),
            ("cup", state.cup),
        ] {
            if cell as u32 >= self.cells() {
                return Err(bad(format!(
                    "its {name} cell {cell} is off the table (an unused code)"
                )));
            }
        }
        Ok(state)
    }

    /// Splits a code into its fields without checking them: for codes this grid produced.
    #[inline]
    pub fn decode_fields(&self, code: StateCode) -> State {
        let n = self.cells as u32;
        let p = self.position_bits as u32;
        let position_mask = (1u64 << p) - 1;
        let c = code.0;
        State {
            dirty: (c & ((1u64 << n) - 1)) as u32,
            arm: (c >> n & position_mask) as Cell,
            sponge: (c >> (n + p) & position_mask) as Cell,
            cup: (c >> (n + 2 * p) & position_mask) as Cell,
            held: match c >> (n + 3 * p) {
                0 => None,
                1 => Some(Object::Cup),
                _ => Some(Object::Sponge),
            },
        }
    }

    /// Checks that `state` is one the rules can reach on this table: every cell on the table,
    /// no dirt beyond it, a held object in the arm's cell, and the two objects on distinct cells
    /// while both stand on the table.
    pub fn check(&self, state: &State) -> Result<(), GridError> {
        let last = self.cells() - 1;
        for (field, cell) in [
            ("arm", state.arm),
            ("cup", state.cup),
            ("sponge", state.sponge),
        ] {
            if cell as u32 > last {
                return Err(GridError::Cell {
                    field,
                    value: cell as u32,
                    width: self.width(),
                    height: self.height(),
                    last,
                });
            }
        }
        if state.dirty & !self.all_dirty() != 0 {
            return Err(GridError::Unreachable(format!(
                "dirty flags {:#b} name cells beyond the {} of a {}x{} table",
                state.dirty,
                self.cells(),
                self.width(),
                self.height()
            )));
        }
        if let Some(held) = state.held {
            if state.cell_of(held) != state.arm {
                return Err(GridError::Unreachable(format!(
                    "the held {held} is in cell {} but the arm is in cell {}",
                    state.cell_of(held),
                    state.arm
                )));
            }
        } else if state.cup == state.sponge {
            return Err(GridError::Unreachable(format!(
                "the cup and the sponge both stand in cell {}",
                state.cup
            )));
        }
        Ok(())
    }

    /// Every state [`Grid::check`] accepts, in increasing code order of its fields. Their number
    /// grows as `2^n`: meant for small tables and tests.
    pub fn reachable_states(&self) -> impl Iterator<Item = State> + '_ {
        let n = self.cells as Cell;
        let holds = [None, Some(Object::Cup), Some(Object::Sponge)];
        holds.into_iter().flat_map(move |held| {
            (0..n).flat_map(move |cup| {
                (0..n).flat_map(move |sponge| {
                    (0..n).flat_map(move |arm| {
                        (0..=self.all_dirty()).filter_map(move |dirty| {
                            let state = State {
                                dirty,
                                arm,
                                cup,
                                sponge,
                                held,
                            };
                            self.check(&state).ok().map(|_| state)
                        })
                    })
                })
            })
        })
    }
}
