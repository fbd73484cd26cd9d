//! `tabletop bench`: speed of the learner, single thread.

use std::time::Instant;

use anyhow::Result;
use clap::Args;
use serde::Serialize;
use tabletop_learn::{DEFAULT_DENSE_BUDGET, Method, Mode, RunSpec, SarsaConfig};

use crate::scene_file::paper_scene;

#[derive(Args)]
pub struct BenchArgs {
    /// What to measure: `sarsa` (environment steps per second of grid training).
    #[arg(default_value = "sarsa", value_parser = ["sarsa"])]
    what: String,
    /// Seconds to measure each case, at least.
    #[arg(long, default_value_t = 2.0)]
    seconds: f64,
    /// Print JSON.
    #[arg(long)]
    json: bool,
}

#[derive(Serialize)]
struct Case {
    scene: String,
    method: String,
    runs: u32,
    episodes: u64,
    steps: u64,
    seconds: f64,
    steps_per_second: f64,
}

#[derive(Serialize)]
struct BenchReport {
    benchmark: String,
    threads: usize,
    cases: Vec<Case>,
}

/// Whole paper runs (1000 episodes × 100 steps, fresh Q-table, oracle affordances, Algorithm 2)
/// back to back until `seconds` pass: the step count covers rules, affordance queries, action
/// selection and updates.
fn sarsa_case(size: &str, seconds: f64) -> Result<Case> {
    let scene = paper_scene(size)?.scene;
    let method = Method::oracle(0.9, Mode::Explore);
    let (mut runs, mut episodes, mut steps) = (0u32, 0u64, 0u64);
    let started = Instant::now();
    while started.elapsed().as_secs_f64() < seconds {
        let spec = RunSpec {
            scene,
            method: method.clone(),
            sarsa: SarsaConfig::default(),
            episodes: 1000,
            max_steps: 100,
            seed: runs as u64,
            eval_episodes: 0,
            dense_budget: DEFAULT_DENSE_BUDGET,
        };
        let result = spec.run();
        runs += 1;
        episodes += result.records.len() as u64;
        steps += result.records.iter().map(|r| r.steps as u64).sum::<u64>();
    }
    let elapsed = started.elapsed().as_secs_f64();
    Ok(Case {
        scene: size.into(),
        method: format!("{} ({})", method.label(), method.affordances.label()),
        runs,
        episodes,
        steps,
        seconds: elapsed,
        steps_per_second: steps as f64 / elapsed,
    })
}

pub fn run(args: BenchArgs) -> Result<()> {
    let cases = ["3x1", "6x1"]
        .into_iter()
        .map(|size| sarsa_case(size, args.seconds))
        .collect::<Result<Vec<_>>>()?;
    let report = BenchReport {
        benchmark: args.what,
        threads: 1,
        cases,
    };
    if args.json {
        outln!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        for c in &report.cases {
            outln!(
                "{} {}: {:.1} M steps/s ({} steps in {:.2} s, {} runs of 1000 episodes)",
                c.scene,
                c.method,
                c.steps_per_second / 1e6,
                c.steps,
                c.seconds,
                c.runs
            );
        }
    }
    Ok(())
}
