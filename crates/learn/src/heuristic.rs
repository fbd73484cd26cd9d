//! A learned estimate of the steps from a state to the final state: least squares on the
//! decoded state's flags (its dirty cells, where the arm, the cup and the sponge stand, what is
//! held), fitted to the steps of the shortest known route from each state that has one. It
//! guides the search for shorter routes once one is known; the values stay tabular.

use tabletop_grid::{Grid, StateCode};

use crate::model::{Model, StateIndex};

/// Ridge term: keeps the normal equations solvable when a flag never varies.
const RIDGE: f64 = 1e-3;

/// `h(s) = w · x(s)`, `x` the state's flags and a constant 1.
#[derive(Clone, Debug, PartialEq)]
pub struct StepsEstimate {
    pub(crate) weights: Vec<f64>,
}

/// The indices of the ones among a state's features: its flags, then the constant.
fn features(grid: &Grid, code: StateCode, flags: &mut [u8], out: &mut Vec<usize>) {
    grid.write_features(code, flags);
    out.clear();
    out.extend(
        flags
            .iter()
            .enumerate()
            .filter(|(_, f)| **f == 1)
            .map(|(i, _)| i),
    );
    out.push(flags.len());
}

/// Features per state: the flags and the constant.
pub(crate) fn feature_count(grid: &Grid) -> usize {
    grid.feature_count() + 1
}

impl StepsEstimate {
    /// The least-squares fit of `to_goal` (steps, `u32::MAX` where no route is known) on the
    /// states' features, `(XᵀX + εI) w = Xᵀy`; `None` when no state has a known route.
    pub fn fit(model: &Model, grid: &Grid, to_goal: &[u32]) -> Option<StepsEstimate> {
        let d = feature_count(grid);
        let (mut xtx, mut xty) = (vec![0.0f64; d * d], vec![0.0f64; d]);
        let (mut flags, mut x) = (vec![0u8; d - 1], Vec::with_capacity(d));
        let mut any = false;
        for i in 0..model.len() as StateIndex {
            let y = to_goal[i as usize];
            if y == u32::MAX {
                continue;
            }
            any = true;
            // The features are 0 or 1: accumulate over the ones only.
            features(grid, model.state(i).code, &mut flags, &mut x);
            for &r in &x {
                xty[r] += y as f64;
                for &c in &x {
                    xtx[r * d + c] += 1.0;
                }
            }
        }
        if !any {
            return None;
        }
        for r in 0..d {
            xtx[r * d + r] += RIDGE;
        }
        Some(StepsEstimate {
            weights: solve(&mut xtx, &mut xty, d),
        })
    }

    /// `h(s)`, at least 1: a state that is not final is a step from it at best.
    pub fn steps(&self, grid: &Grid, code: StateCode) -> f64 {
        // At most 4 × 32 + 3 flags (the largest table's), on the stack: this runs in the search.
        let mut buffer = [0u8; 4 * tabletop_grid::MAX_CELLS as usize + 3];
        let flags = &mut buffer[..self.weights.len() - 1];
        grid.write_features(code, flags);
        let h = flags
            .iter()
            .zip(&self.weights)
            .filter(|(f, _)| **f == 1)
            .map(|(_, w)| w)
            .sum::<f64>();
        (h + self.weights[flags.len()]).max(1.0)
    }
}

/// Solves `a x = b` (`a` is `n × n`) by Gaussian elimination with partial pivoting; `a` and
/// `b` are overwritten.
fn solve(a: &mut [f64], b: &mut [f64], n: usize) -> Vec<f64> {
    for col in 0..n {
        let pivot = (col..n)
            .max_by(|&i, &j| a[i * n + col].abs().total_cmp(&a[j * n + col].abs()))
            .expect("a row");
        if pivot != col {
            for c in 0..n {
                a.swap(col * n + c, pivot * n + c);
            }
            b.swap(col, pivot);
        }
        let p = a[col * n + col];
        for r in col + 1..n {
            let f = a[r * n + col] / p;
            if f == 0.0 {
                continue;
            }
            for c in col..n {
                a[r * n + c] -= f * a[col * n + c];
            }
            b[r] -= f * b[col];
        }
    }
    let mut x = vec![0.0; n];
    for r in (0..n).rev() {
        let s: f64 = (r + 1..n).map(|c| a[r * n + c] * x[c]).sum();
        x[r] = (b[r] - s) / a[r * n + r];
    }
    x
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::test_step;
    use tabletop_grid::{Action, Object, State, Status};

    /// By hand: 2x + y = 3, x + 3y = 5 gives x = 0.8, y = 1.4 (a pivot swap on the way).
    #[test]
    fn solves_a_small_system_by_hand() {
        let mut a = vec![1.0, 3.0, 2.0, 1.0];
        let mut b = vec![5.0, 3.0];
        let x = solve(&mut a, &mut b, 2);
        assert!(
            (x[0] - 0.8).abs() < 1e-12 && (x[1] - 1.4).abs() < 1e-12,
            "{x:?}"
        );
    }

    /// Two known states, one cleaned cell apart, 3 and 1 steps from the goal: the fit gives
    /// each its steps back (the two differ in one flag, the rest is shared), and a state it
    /// never saw with both cells cleaned extrapolates the cleaned cell's weight.
    #[test]
    fn the_fit_reproduces_the_known_steps() {
        let grid = Grid::new(3, 1).unwrap();
        let state = |dirty| State {
            dirty,
            arm: 0,
            cup: 2,
            sponge: 0,
            held: Some(Object::Sponge),
        };
        let (far, near) = (grid.encode(&state(0b111)), grid.encode(&state(0b110)));
        let mut model = Model::new();
        model.see(far, 0);
        model.observe(
            far,
            Action::Clean,
            &test_step(near.0, -0.01, Status::Running),
        );
        let final_code = grid.encode(&state(0));
        model.observe(
            near,
            Action::Clean,
            &test_step(final_code.0, 1.0, Status::Final),
        );
        let to_goal = [3, 1, u32::MAX];
        let h = StepsEstimate::fit(&model, &grid, &to_goal).unwrap();
        assert!((h.steps(&grid, far) - 3.0).abs() < 1e-2);
        assert!((h.steps(&grid, near) - 1.0).abs() < 1e-2);
        // Cleaning cell 0 was worth 2 steps: cell 1 dirty alone extrapolates below 1, kept at 1.
        assert_eq!(h.steps(&grid, grid.encode(&state(0b010))), 1.0);
    }
}
