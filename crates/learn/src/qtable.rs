//! Q-tables: dense while all states fit a memory budget, sparse over visited states beyond it.

use rustc_hash::FxHashMap;
use tabletop_grid::{Action, Grid, StateCode};

/// Default memory budget for a dense table: 512 MiB (a 3x3 table's 7 × 3·2^21 values take 168 MiB).
pub const DEFAULT_DENSE_BUDGET: u64 = 512 << 20;

const ZERO_ROW: [f32; 7] = [0.0; 7];

/// A run's table is dense while the codes are at most this many times the states it can visit
/// (one per step): beyond, most of a dense table would never be touched.
pub const DENSE_VISIT_RATIO: u64 = 4;

/// How a [`QTable`] stores its values.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Storage {
    /// One row per state code, indexed by the code.
    Dense,
    /// One row per visited state, in a hash map.
    Sparse,
}

impl Storage {
    pub fn name(self) -> &'static str {
        match self {
            Storage::Dense => "dense",
            Storage::Sparse => "sparse",
        }
    }
}

/// Action values `Q(s, a)`, all 0 at the start (the paper's initialisation).
#[derive(Clone, Debug, PartialEq)]
pub struct QTable {
    actions: usize,
    values: Vec<f32>,
    /// `None` when dense; else the row of each visited state in `values`.
    rows: Option<FxHashMap<u64, u32>>,
}

impl QTable {
    /// A dense table when `state_count × actions × 4` bytes fit `dense_budget`, else sparse.
    pub fn new(grid: &Grid, dense_budget: u64) -> QTable {
        let bytes = grid.pair_count().saturating_mul(4);
        QTable::with_storage(
            grid,
            if bytes <= dense_budget {
                Storage::Dense
            } else {
                Storage::Sparse
            },
        )
    }

    /// The storage a run of at most `visits` environment steps needs: dense (one row per code)
    /// when it fits `dense_budget` and the codes are at most `DENSE_VISIT_RATIO` times the
    /// states the run can visit, else sparse over the visited states.
    pub fn for_run(grid: &Grid, dense_budget: u64, visits: u64) -> QTable {
        let dense = grid.pair_count().saturating_mul(4) <= dense_budget
            && grid.state_count() <= visits.saturating_add(1).saturating_mul(DENSE_VISIT_RATIO);
        QTable::with_storage(
            grid,
            if dense {
                Storage::Dense
            } else {
                Storage::Sparse
            },
        )
    }

    pub fn with_storage(grid: &Grid, storage: Storage) -> QTable {
        let actions = grid.action_count();
        match storage {
            Storage::Dense => QTable {
                actions,
                values: vec![0.0; grid.pair_count() as usize],
                rows: None,
            },
            Storage::Sparse => QTable {
                actions,
                values: Vec::new(),
                rows: Some(FxHashMap::default()),
            },
        }
    }

    pub fn storage(&self) -> Storage {
        if self.rows.is_some() {
            Storage::Sparse
        } else {
            Storage::Dense
        }
    }

    /// Actions per state.
    pub fn action_count(&self) -> usize {
        self.actions
    }

    /// `Q(s, ·)`.
    #[inline]
    pub fn row(&self, state: StateCode) -> &[f32] {
        let start = match &self.rows {
            None => state.index() * self.actions,
            Some(rows) => match rows.get(&state.0) {
                Some(&row) => row as usize * self.actions,
                None => return &ZERO_ROW[..self.actions],
            },
        };
        &self.values[start..start + self.actions]
    }

    /// `Q(s, a)`.
    #[inline]
    pub fn get(&self, state: StateCode, action: Action) -> f32 {
        self.row(state)[action.index()]
    }

    /// `Q(s, a)` to update; a sparse table adds the state's row on first write.
    #[inline(always)]
    pub fn value_mut(&mut self, state: StateCode, action: Action) -> &mut f32 {
        let start = match self.rows {
            None => state.index() * self.actions,
            Some(_) => self.sparse_row_start(state),
        };
        &mut self.values[start + action.index()]
    }

    /// Where a sparse table's row of `state` starts, adding the row if the state is new.
    #[inline(never)]
    fn sparse_row_start(&mut self, state: StateCode) -> usize {
        let rows = self.rows.as_mut().expect("a sparse table");
        let next = (self.values.len() / self.actions) as u32;
        let row = *rows.entry(state.0).or_insert(next);
        if row == next {
            self.values.extend_from_slice(&ZERO_ROW[..self.actions]);
        }
        row as usize * self.actions
    }

    /// The rows of a dense table of `N` actions, for the learner's loop; `None` when the table
    /// is sparse or its rows have another width.
    #[inline]
    pub(crate) fn dense_rows<const N: usize>(&mut self) -> Option<DenseRows<'_, N>> {
        if self.rows.is_some() || self.actions != N {
            return None;
        }
        let (rows, rest) = self.values.as_chunks_mut();
        debug_assert!(rest.is_empty());
        Some(DenseRows(rows))
    }

    /// A dense table from all its values, `actions` per state in code order.
    pub(crate) fn dense_from_values(actions: usize, values: Vec<f32>) -> QTable {
        QTable {
            actions,
            values,
            rows: None,
        }
    }

    /// Bytes held by the values (and, when sparse, an estimate of the index).
    pub fn memory_bytes(&self) -> u64 {
        let values = self.values.capacity() as u64 * 4;
        let index = self.rows.as_ref().map_or(0, |r| r.capacity() as u64 * 16);
        values + index
    }

    /// States with a stored row: all codes when dense, visited ones when sparse.
    pub fn stored_states(&self) -> u64 {
        match &self.rows {
            None => (self.values.len() / self.actions) as u64,
            Some(rows) => rows.len() as u64,
        }
    }

    /// Every stored row in increasing code order.
    pub fn rows(&self) -> Vec<(StateCode, &[f32])> {
        match &self.rows {
            None => self
                .values
                .chunks_exact(self.actions)
                .enumerate()
                .map(|(i, row)| (StateCode(i as u64), row))
                .collect(),
            Some(rows) => {
                let mut out: Vec<_> = rows
                    .iter()
                    .map(|(&code, &row)| {
                        let start = row as usize * self.actions;
                        (StateCode(code), &self.values[start..start + self.actions])
                    })
                    .collect();
                out.sort_unstable_by_key(|(code, _)| *code);
                out
            }
        }
    }
}

/// Row access as the learner's loop needs it: from a [`QTable`], or from [`DenseRows`].
pub(crate) trait Rows {
    /// `Q(s, ·)`.
    fn row(&self, state: StateCode) -> &[f32];
    /// `Q(s, a)` to update.
    fn value_mut(&mut self, state: StateCode, action: Action) -> &mut f32;
}

impl Rows for QTable {
    #[inline(always)]
    fn row(&self, state: StateCode) -> &[f32] {
        QTable::row(self, state)
    }

    #[inline(always)]
    fn value_mut(&mut self, state: StateCode, action: Action) -> &mut f32 {
        QTable::value_mut(self, state, action)
    }
}

/// A dense table's values borrowed as rows of `N` actions. Held in a local for an episode, it
/// spares each access the storage test and the multiply by a run-time width: one bounds check.
pub(crate) struct DenseRows<'a, const N: usize>(&'a mut [[f32; N]]);

impl<const N: usize> Rows for DenseRows<'_, N> {
    #[inline(always)]
    fn row(&self, state: StateCode) -> &[f32] {
        &self.0[state.index()]
    }

    #[inline(always)]
    fn value_mut(&mut self, state: StateCode, action: Action) -> &mut f32 {
        &mut self.0[state.index()][action.index()]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dense_and_sparse_agree() {
        let grid = Grid::new(3, 1).unwrap();
        let mut dense = QTable::with_storage(&grid, Storage::Dense);
        let mut sparse = QTable::with_storage(&grid, Storage::Sparse);
        for (i, code) in [5u64, 900, 5, 1535].into_iter().enumerate() {
            let a = Action::from_index(i % 5).unwrap();
            *dense.value_mut(StateCode(code), a) += 0.5;
            *sparse.value_mut(StateCode(code), a) += 0.5;
        }
        for code in 0..grid.state_count() {
            assert_eq!(dense.row(StateCode(code)), sparse.row(StateCode(code)));
        }
        assert_eq!(sparse.stored_states(), 3);
        assert_eq!(dense.stored_states(), 1536);
    }

    #[test]
    fn budget_picks_storage() {
        let g7 = Grid::new(7, 1).unwrap();
        let dense = QTable::new(&g7, DEFAULT_DENSE_BUDGET);
        assert_eq!(dense.storage(), Storage::Dense);
        // The paper's largest table: 983,040 values, about 4 MB.
        assert_eq!(dense.memory_bytes(), 983_040 * 4);
        // A run of the paper's budget visits at most 100,000 states: 7x1's 196,608 codes are
        // dense, 3x3's 6.3 million sparse though they would fit the budget.
        assert_eq!(
            QTable::for_run(&g7, DEFAULT_DENSE_BUDGET, 100_000).storage(),
            Storage::Dense
        );
        let g3x3 = Grid::new(3, 3).unwrap();
        assert_eq!(
            QTable::new(&g3x3, DEFAULT_DENSE_BUDGET).storage(),
            Storage::Dense
        );
        assert_eq!(
            QTable::for_run(&g3x3, DEFAULT_DENSE_BUDGET, 100_000).storage(),
            Storage::Sparse
        );
        let g4x4 = Grid::new(4, 4).unwrap();
        assert_eq!(
            QTable::new(&g4x4, DEFAULT_DENSE_BUDGET).storage(),
            Storage::Sparse
        );
    }
}
