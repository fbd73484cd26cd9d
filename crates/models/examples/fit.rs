//! Trains a model on a dataset and prints its evaluation: for measuring while developing.
//! `cargo run --release -p tabletop-models --example fit -- data.csv mlp [steps]`

use std::time::Instant;

use tabletop_models::{Dataset, ModelKind, StateSplit, TrainConfig, evaluate, train};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let text = std::fs::read_to_string(&args[1]).unwrap();
    let dataset = Dataset::parse(&text).unwrap();
    let kind = ModelKind::parse(&args[2]).unwrap();
    let mut config = TrainConfig::default_for(kind);
    if let Some(steps) = args.get(3) {
        config.steps = steps.parse().unwrap();
    }
    let started = Instant::now();
    let model = train(kind, &dataset, &config, &mut |step, loss| {
        if step % 100 == 0 {
            eprintln!(
                "step {step} loss {loss:.4} at {:.1} s",
                started.elapsed().as_secs_f64()
            );
        }
    })
    .unwrap();
    let trained = started.elapsed().as_secs_f64();
    let eval = evaluate(&model, &dataset, StateSplit::default()).unwrap();
    let t = Instant::now();
    let table = model.tabulate().unwrap();
    let tab = t.elapsed().as_secs_f64();
    let _ = table;
    println!(
        "{} params {} trained {trained:.1} s tabulate {tab:.2} s bytes {}",
        kind.name(),
        model.info.parameters,
        model.to_bytes().unwrap().len()
    );
    for (name, c) in [
        ("held-out", eval.held_out),
        ("training", eval.training),
        ("all states", eval.all_states),
    ] {
        println!(
            "{name:>10}: pairs {} accuracy {:.4} precision {:.4} recall {:.4}",
            c.total(),
            c.accuracy(),
            c.precision(),
            c.recall()
        );
    }
}
