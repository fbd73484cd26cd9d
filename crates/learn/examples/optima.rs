//! The shortest route to the final state from each paper table's fixed start, by breadth-first
//! search over the rules, and the greedy return it is worth: the ceiling of the report's returns.
//!
//! `cargo run --release -p tabletop-learn --example optima`

use std::collections::{HashSet, VecDeque};

use tabletop_grid::{Scene, Status};

fn main() {
    for (w, h) in [
        (3, 1),
        (4, 1),
        (5, 1),
        (6, 1),
        (7, 1),
        (2, 2),
        (3, 2),
        (3, 3),
    ] {
        let scene = Scene::paper(w, h).expect("a paper size");
        let grid = &scene.grid;
        let start = scene.initial_state(0);
        let mut seen = HashSet::from([grid.encode(&start).0]);
        let mut queue = VecDeque::from([(start, 0u32)]);
        let steps = 'search: loop {
            let (state, d) = queue.pop_front().expect("the final state is reachable");
            for &action in grid.actions() {
                let t = grid.transition(&state, action);
                match t.status {
                    Status::Final => break 'search d + 1,
                    Status::Failed => {}
                    Status::Running => {
                        if seen.insert(grid.encode(&t.next).0) {
                            queue.push_back((t.next, d + 1));
                        }
                    }
                }
            }
        };
        let ret = 1.0 - 0.01 * (steps - 1) as f64;
        println!("{w}x{h}: {steps} steps, greedy return {ret:.2}");
    }
}
