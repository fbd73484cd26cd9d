//! `tabletop check`: physics against the grid rules, action by action.

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::time::Instant;

use anyhow::Result;
use clap::Args;
use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64Mcg;
use serde::Serialize;
use tabletop_grid::State;
use tabletop_physics::VariationConfig;
use tabletop_report::Table;
use tabletop_robot::{Agreement, Trial, trials};

use crate::scene_file;

#[derive(Args)]
pub struct CheckArgs {
    /// Scene file, such as scenes/3x1.toml.
    #[arg(long)]
    scene: PathBuf,
    /// Reachable states to sample (all of them when there are fewer); every action is tried
    /// from each.
    #[arg(long, default_value_t = 50, value_parser = clap::value_parser!(u32).range(1..))]
    samples: u32,
    /// Seed of the sample.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Print JSON.
    #[arg(long)]
    json: bool,
    /// Also sweep the placement offset (0 to just under half a cell) and the cup's fragility
    /// (0 to 0.5), the rest of the variation as the scene sets it, and write the agreement
    /// against each to DIR (`agreement-placement.png`, `agreement-fragility.png`,
    /// `agreement-sweep.json`).
    #[arg(long)]
    figures: Option<PathBuf>,
}

#[derive(Serialize)]
struct Disagreement {
    state: String,
    action: String,
    expected: String,
    observed: String,
    /// What decided it physically.
    reason: String,
}

#[derive(Serialize)]
struct CheckReport {
    scene: String,
    states: usize,
    /// The scene's variation, when it has one: the rules are then no longer ground truth.
    #[serde(skip_serializing_if = "Option::is_none")]
    variation: Option<VariationConfig>,
    agreement: Agreement,
    /// Disagreements by what decided them physically.
    by_reason: BTreeMap<String, usize>,
    disagreements: Vec<Disagreement>,
}

fn describe(s: &State) -> String {
    let held = s
        .held
        .map_or("nothing".to_string(), |o| o.name().to_string());
    format!(
        "arm {} cup {} sponge {} holding {held} dirty {:#b}",
        s.arm, s.cup, s.sponge, s.dirty
    )
}

fn disagreement(t: &Trial) -> Disagreement {
    Disagreement {
        state: describe(&t.state),
        action: t.action.name().into(),
        expected: format!(
            "{} → {}",
            t.expected.effect.name(),
            describe(&t.expected.next)
        ),
        observed: match &t.observed {
            Ok(o) => format!("{} → {}", o.effect.name(), describe(&o.state)),
            Err(e) => format!("error: {e}"),
        },
        reason: t.reason().unwrap_or_default(),
    }
}

pub fn run(args: CheckArgs) -> Result<()> {
    let loaded = scene_file::load(&args.scene)?;
    let builder = loaded.physics()?;
    let all: Vec<State> = loaded.scene.grid.reachable_states().collect();
    let states: Vec<State> = if args.samples as usize >= all.len() {
        all
    } else {
        // A seeded partial Fisher–Yates shuffle: the first `samples` of a random order.
        let mut rng = Pcg64Mcg::seed_from_u64(args.seed);
        let mut order: Vec<usize> = (0..all.len()).collect();
        for i in 0..args.samples as usize {
            let j = rng.random_range(i..order.len());
            order.swap(i, j);
        }
        let mut picked = order[..args.samples as usize].to_vec();
        picked.sort_unstable();
        picked.into_iter().map(|i| all[i]).collect()
    };
    let started = Instant::now();
    let results = trials(&builder, &states, args.seed);
    let seconds = started.elapsed().as_secs_f64();
    let variation = &builder.physics.variation;
    let disagreements: Vec<Disagreement> = results
        .iter()
        .filter(|t| !t.agrees())
        .map(disagreement)
        .collect();
    let mut by_reason = BTreeMap::new();
    for d in &disagreements {
        *by_reason.entry(d.reason.clone()).or_insert(0) += 1;
    }
    let report = CheckReport {
        scene: loaded.source.clone(),
        states: states.len(),
        variation: (!variation.is_off()).then(|| variation.clone()),
        agreement: Agreement::of(&results),
        by_reason,
        disagreements,
    };
    if let Some(dir) = &args.figures {
        crate::cmd::check_sweep::write(dir, &builder, &states, args.seed, &loaded.source)?;
    }
    if args.json {
        outln!("{}", serde_json::to_string_pretty(&report)?);
        return Ok(());
    }
    let a = &report.agreement;
    if report.variation.is_some() {
        outln!(
            "{} varies ([physics.variation]): the rules are not ground truth here, the physics decides every outcome",
            report.scene
        );
    }
    outln!(
        "{}: {} states × {} actions = {} trials in {seconds:.1} s; agreement {}/{} ({:.1}%)",
        report.scene,
        report.states,
        loaded.scene.grid.action_count(),
        a.total.trials,
        a.total.agree,
        a.total.trials,
        100.0 * a.total.rate()
    );
    for (title, rows) in [
        ("action", &a.by_action),
        ("outcome (by the rules)", &a.by_outcome),
    ] {
        let mut t = Table::new([title, "trials", "agree", "rate"]);
        for (name, tally) in rows {
            t.row([
                name.clone(),
                tally.trials.to_string(),
                tally.agree.to_string(),
                format!("{:.1}%", 100.0 * tally.rate()),
            ]);
        }
        outln!("\n{}", t.render().trim_end());
    }
    if !report.by_reason.is_empty() {
        let mut t = Table::new(["what decided a disagreement", "trials", "share"]);
        let total = report.disagreements.len();
        for (reason, count) in &report.by_reason {
            t.row([
                reason.clone(),
                count.to_string(),
                format!("{:.0}%", 100.0 * *count as f64 / total as f64),
            ]);
        }
        outln!("\n{}", t.render().trim_end());
    }
    for d in report.disagreements.iter().take(20) {
        outln!(
            "\ndisagrees: {} from {} ({})\n  rules:   {}\n  physics: {}",
            d.action,
            d.state,
            d.reason,
            d.expected,
            d.observed
        );
    }
    Ok(())
}
