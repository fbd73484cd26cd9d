//! The shortest route from a start to the final state by the rules: the ceiling of every
//! method's greedy return (a route of `n` steps is worth `1 − 0.01 (n − 1)`).

use std::collections::{HashSet, VecDeque};

use crate::{Grid, State, Status};

/// Codes up to this many are marked seen in a bitset (at most 8 MiB); larger tables in a hash
/// set.
const BITSET_CODES: u64 = 1 << 26;

/// The fewest steps from `start` to the final state, failed steps excluded, by breadth-first
/// search over at most `budget` states; `None` when the search passes it first.
pub fn shortest_route(grid: &Grid, start: &State, budget: usize) -> Option<u32> {
    let mut seen = Seen::new(grid.state_count());
    seen.insert(grid.encode(start).0);
    let mut queue = VecDeque::from([(*start, 0u32)]);
    let mut visited = 1usize;
    while let Some((state, d)) = queue.pop_front() {
        for &action in grid.actions() {
            let t = grid.transition(&state, action);
            match t.status {
                Status::Final => return Some(d + 1),
                Status::Failed => {}
                Status::Running => {
                    if seen.insert(grid.encode(&t.next).0) {
                        visited += 1;
                        if visited > budget {
                            return None;
                        }
                        queue.push_back((t.next, d + 1));
                    }
                }
            }
        }
    }
    None
}

/// The greedy return of a route of `steps` steps: +1 at the end, −0.01 for each step before.
pub fn route_return(steps: u32) -> f64 {
    1.0 - 0.01 * f64::from(steps.saturating_sub(1))
}

enum Seen {
    Bits(Vec<u64>),
    Set(HashSet<u64>),
}

impl Seen {
    fn new(codes: u64) -> Seen {
        if codes <= BITSET_CODES {
            Seen::Bits(vec![0; codes.div_ceil(64) as usize])
        } else {
            Seen::Set(HashSet::new())
        }
    }

    /// Marks `code`; whether it was new.
    fn insert(&mut self, code: u64) -> bool {
        match self {
            Seen::Bits(bits) => {
                let (word, bit) = ((code / 64) as usize, 1u64 << (code % 64));
                let new = bits[word] & bit == 0;
                bits[word] |= bit;
                new
            }
            Seen::Set(set) => set.insert(code),
        }
    }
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
}
