//! The shortest route from a start to the final state by the rules: the ceiling of every
//! method's greedy return (a route of `n` steps is worth `1 − 0.01 (n − 1)`).

use std::cmp::Reverse;
use std::collections::{BinaryHeap, HashMap};

use crate::{Cell, Grid, Object, State, Status};

/// The fewest steps from `start` to the final state, failed steps excluded, by A* over at most
/// `budget` states; `None` when the search passes it first.
///
/// The bound on the steps left, `steps_left_bound`, never exceeds the true count, so the first
/// route found to the final state is a shortest one; since it may drop by more than one in a
/// step, a state reached again by a shorter way is searched again.
pub fn shortest_route(grid: &Grid, start: &State, budget: usize) -> Option<u32> {
    let mut best: HashMap<u64, u32> = HashMap::from([(grid.encode(start).0, 0)]);
    // Ordered by the least estimate of the whole route, then the longest way so far (the nearer
    // the goal, the sooner), then the state's code (a fixed order among ties).
    let mut open = BinaryHeap::from([Reverse((
        steps_left_bound(grid, start),
        Reverse(0u32),
        grid.encode(start).0,
    ))]);
    while let Some(Reverse((_, Reverse(d), code))) = open.pop() {
        if best.get(&code).is_some_and(|&b| b < d) {
            continue; // reached again by a shorter way since
        }
        let state = grid.decode_fields(crate::StateCode(code));
        for &action in grid.actions() {
            let t = grid.transition(&state, action);
            match t.status {
                Status::Final => return Some(d + 1),
                Status::Failed => {}
                Status::Running => {
                    let next = grid.encode(&t.next).0;
                    if best.get(&next).is_none_or(|&b| d + 1 < b) {
                        if best.insert(next, d + 1).is_none() && best.len() > budget {
                            return None;
                        }
                        let f = d + 1 + steps_left_bound(grid, &t.next);
                        open.push(Reverse((f, Reverse(d + 1), next)));
                    }
                }
            }
        }
    }
    None
}

/// At most the steps from `state` to the final state, counting only steps every route must
/// take, each of a different kind:
/// - a Clean per dirty cell;
/// - the moves: holding the sponge, to the farthest dirty cell; else to the sponge, then from it
///   to the farthest dirty cell (the sponge moves only when held);
/// - a Pick Up of the sponge when it is not held, with a Put Down first of a held cup;
/// - a Pick Up and a Put Down of a cup standing on a dirty cell (a cell is cleaned only with the
///   cup elsewhere), with a Put Down and a Pick Up again of a held sponge around them.
fn steps_left_bound(grid: &Grid, state: &State) -> u32 {
    let dirty_cells: Vec<Cell> = (0..grid.cells() as Cell)
        .filter(|&c| state.is_dirty(c))
        .collect();
    if dirty_cells.is_empty() {
        return 0;
    }
    let distance = |a: Cell, b: Cell| {
        let ((ax, ay), (bx, by)) = (grid.xy(a), grid.xy(b));
        ax.abs_diff(bx) + ay.abs_diff(by)
    };
    let farthest_from = |from: Cell| {
        dirty_cells
            .iter()
            .map(|&c| distance(from, c))
            .max()
            .unwrap_or(0)
    };
    let holds_sponge = state.held == Some(Object::Sponge);
    let holds_cup = state.held == Some(Object::Cup);
    let mut steps = dirty_cells.len() as u32;
    if holds_sponge {
        steps += farthest_from(state.arm);
    } else {
        steps += distance(state.arm, state.sponge) + farthest_from(state.sponge);
        steps += 1 + holds_cup as u32;
    }
    if !holds_cup && state.is_dirty(state.cup) {
        steps += 2 + 2 * holds_sponge as u32;
    }
    steps
}

/// The greedy return of a route of `steps` steps: +1 at the end, −0.01 for each step before.
pub fn route_return(steps: u32) -> f64 {
    1.0 - 0.01 * f64::from(steps.saturating_sub(1))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Scene;

    /// The paper sizes' optima from their fixed starts (15 steps on 3x1 … 22 on 7x1), and a
    /// budget of 10 states too small to find one.
    #[test]
    fn the_paper_sizes_optima_are_found_and_a_small_budget_gives_up() {
        let optimum = |w, h| {
            let scene = Scene::paper(w, h).unwrap();
            shortest_route(&scene.grid, &scene.initial_state(0), 1 << 24)
        };
        assert_eq!(
            [(3, 1), (4, 1), (5, 1), (6, 1), (7, 1), (2, 2), (3, 2)].map(|(w, h)| optimum(w, h)),
            [15, 16, 18, 20, 22, 16, 20].map(Some)
        );
        let scene = Scene::paper(3, 1).unwrap();
        assert_eq!(
            shortest_route(&scene.grid, &scene.initial_state(0), 10),
            None
        );
        assert!((route_return(15) - 0.86).abs() < 1e-12);
    }

    /// The 3x1 start by hand: 3 cleans; the sponge is under the arm, so the moves are from it
    /// to cell 2, 2; its Pick Up, 1; the cup stands on dirty cell 1, so its Pick Up and Put
    /// Down, 2: 8 of the 15 steps.
    #[test]
    fn the_bound_on_the_3x1_start_counts_what_every_route_takes() {
        let scene = Scene::paper(3, 1).unwrap();
        assert_eq!(steps_left_bound(&scene.grid, &scene.initial_state(0)), 8);
    }

    /// The bound never passes the true steps left, from every reachable state of 3x1 and 2x2:
    /// so A* finds shortest routes.
    #[test]
    fn the_bound_is_never_above_the_steps_left() {
        for (w, h) in [(3, 1), (2, 2)] {
            let grid = Scene::paper(w, h).unwrap().grid;
            for state in grid.reachable_states() {
                if state.dirty == 0 {
                    continue;
                }
                let exact = shortest_route(&grid, &state, 1 << 20);
                if let Some(exact) = exact {
                    assert!(steps_left_bound(&grid, &state) <= exact, "{state:?}");
                }
            }
        }
    }
}
