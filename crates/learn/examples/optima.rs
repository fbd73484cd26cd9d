//! The shortest route to the final state from each paper table's fixed start, by A* over the
//! rules, and the greedy return it is worth: the ceiling of the report's returns.
//!
//! `cargo run --release -p tabletop-learn --example optima`

use tabletop_grid::{Scene, route_return, shortest_route};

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
        (4, 4),
    ] {
        let scene = Scene::paper(w, h).expect("a paper size");
        let started = std::time::Instant::now();
        match shortest_route(&scene.grid, &scene.initial_state(0), 1 << 26) {
            Some(steps) => println!(
                "{w}x{h}: {steps} steps, greedy return {:.2} ({:.1} s)",
                route_return(steps),
                started.elapsed().as_secs_f64()
            ),
            None => println!("{w}x{h}: not found within 2^26 states"),
        }
    }
}
