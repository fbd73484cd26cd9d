//! `tabletop bench`: speed of the learner, single thread.

use std::time::Instant;

use anyhow::Result;
use clap::Args;
use serde::Serialize;
use tabletop_learn::{
    DEFAULT_DENSE_BUDGET, Exploration, Method, Mode, RunSpec, SarsaConfig, Techniques,
};

use crate::scene_file::paper_scene;

#[derive(Args)]
pub struct BenchArgs {
    /// What to measure: `sarsa` (environment steps per second of grid training), `physics`
    /// (physics steps per second, at rest and with the arm moving) or `primitives` (grid
    /// actions carried out in physics per second) or `affordances` (a learned model's cost
    /// inside SARSA, beside the oracle's; needs --model) or `camera` (frames per second of each
    /// image kind at 84², 128² and 256², shipped arm and Panda, one thread and all).
    #[arg(default_value = "sarsa", value_parser = ["sarsa", "physics", "primitives", "affordances", "camera"])]
    what: String,
    /// Model file of the affordances benchmark.
    #[arg(long)]
    model: Option<std::path::PathBuf>,
    /// Scene of the physics, primitives, camera and camera-model benchmarks (the built-in 3x1
    /// by default).
    #[arg(long)]
    scene: Option<std::path::PathBuf>,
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
    /// Median over runs.
    steps_per_second: f64,
    mean_steps_per_second: f64,
    best_steps_per_second: f64,
}

#[derive(Serialize)]
struct BenchReport {
    benchmark: String,
    threads: usize,
    cases: Vec<Case>,
}

/// The methods of `tabletop reproduce` with the oracle on 3x1 and 6x1, then each technique on
/// its own on 6x1.
fn sarsa_methods() -> Vec<(&'static str, Method)> {
    let oracle = Method::oracle(0.9, Mode::Explore);
    let with = |mode, techniques| Method {
        affordances: oracle.affordances.clone(),
        mode,
        techniques,
    };
    let mut cases = Vec::new();
    for size in ["3x1", "6x1"] {
        cases.extend([
            (size, Method::classic()),
            (size, oracle.clone()),
            (size, Method::oracle(0.9, Mode::Shield)),
            (size, Method::best(oracle.affordances.clone())),
        ]);
    }
    let one = |f: fn(&mut Techniques)| {
        let mut t = Techniques::default();
        f(&mut t);
        t
    };
    cases.extend([
        ("6x1", with(Mode::Explore, one(|t| t.lambda = 0.9))),
        ("6x1", with(Mode::Shield, one(|t| t.planning = 50))),
        (
            "6x1",
            with(Mode::Shield, one(|t| t.exploration = Exploration::Frontier)),
        ),
        (
            "6x1",
            with(Mode::Adaptive, one(|t| t.exploration = Exploration::Guided)),
        ),
        ("6x1", with(Mode::Shield, one(|t| t.vote = true))),
    ]);
    cases
}

/// Whole paper runs (1000 episodes × 100 steps, fresh Q-table, oracle affordances, Algorithm 2)
/// back to back until `seconds` pass: the step count covers rules, affordance queries, action
/// selection and updates. Each run is timed on its own; the rate reported is the median over
/// runs (robust to the machine's other load), beside the overall mean and the best run.
fn sarsa_case(size: &str, seconds: f64) -> Result<Case> {
    sarsa_case_with(size, Method::oracle(0.9, Mode::Explore), seconds)
}

fn sarsa_case_with(size: &str, method: Method, seconds: f64) -> Result<Case> {
    let scene = paper_scene(size)?.scene;
    let (mut episodes, mut steps, mut rates) = (0u64, 0u64, Vec::new());
    let started = Instant::now();
    while started.elapsed().as_secs_f64() < seconds {
        let spec = RunSpec {
            scene,
            method: method.clone(),
            sarsa: SarsaConfig::default(),
            episodes: 1000,
            max_steps: 100,
            seed: rates.len() as u64,
            eval_episodes: 0,
            dense_budget: DEFAULT_DENSE_BUDGET,
        };
        let run_started = Instant::now();
        let result = spec.run();
        let run_seconds = run_started.elapsed().as_secs_f64();
        let run_steps: u64 = result.records.iter().map(|r| r.steps as u64).sum();
        rates.push(run_steps as f64 / run_seconds);
        episodes += result.records.len() as u64;
        steps += run_steps;
    }
    let elapsed = started.elapsed().as_secs_f64();
    rates.sort_by(f64::total_cmp);
    Ok(Case {
        scene: size.into(),
        method: if method.techniques.is_paper() {
            format!("{} ({})", method.label(), method.affordances.label())
        } else {
            method.label()
        },
        runs: rates.len() as u32,
        episodes,
        steps,
        seconds: elapsed,
        steps_per_second: rates[rates.len() / 2],
        mean_steps_per_second: steps as f64 / elapsed,
        best_steps_per_second: *rates.last().expect("at least one run"),
    })
}

pub fn run(args: BenchArgs) -> Result<()> {
    match args.what.as_str() {
        "physics" => return physics(&args),
        "primitives" => return primitives(&args),
        "affordances" => return affordances(&args),
        "camera" => {
            return crate::cmd::bench_camera::run(args.scene.as_deref(), args.seconds, args.json);
        }
        _ => {}
    }
    let cases = sarsa_methods()
        .into_iter()
        .map(|(size, method)| sarsa_case_with(size, method, args.seconds))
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
                "{} {}: {:.1} M steps/s, median over {} runs of 1000 episodes (mean {:.1}, best {:.1}; {} steps in {:.2} s)",
                c.scene,
                c.method,
                c.steps_per_second / 1e6,
                c.runs,
                c.mean_steps_per_second / 1e6,
                c.best_steps_per_second / 1e6,
                c.steps,
                c.seconds
            );
        }
    }
    Ok(())
}

#[derive(Serialize)]
struct PhysicsCase {
    case: String,
    steps: u64,
    simulated_seconds: f64,
    seconds: f64,
    steps_per_second: f64,
}

#[derive(Serialize)]
struct PhysicsReport {
    benchmark: String,
    scene: String,
    threads: usize,
    time_step: f32,
    solver_iterations: usize,
    cases: Vec<PhysicsCase>,
}

/// Physics steps per second on one thread: the scene's initial state at rest, then with every
/// joint swinging (±0.3 rad at 0.5 Hz around the ready pose, the tool sweeping above the table).
fn physics(args: &BenchArgs) -> Result<()> {
    let loaded = match &args.scene {
        Some(path) => crate::scene_file::load(path)?,
        None => paper_scene("3x1")?,
    };
    let builder = loaded.physics()?;
    let state = loaded.scene.initial_state(0);
    let mut cases = Vec::new();
    for case in ["at rest", "arm moving"] {
        let (mut world, _) = builder
            .build(&state)
            .map_err(|e| anyhow::anyhow!("scene {}: {e}", loaded.source))?;
        let ready: Vec<f32> = world.arm().targets().to_vec();
        let dt = world.time_step() as f64;
        let (mut steps, started) = (0u64, Instant::now());
        while started.elapsed().as_secs_f64() < args.seconds {
            for _ in 0..240 {
                if case == "arm moving" {
                    world.set_joint_targets(&tabletop_runs::digest::swing(&ready, steps, dt));
                }
                world.step()?;
                steps += 1;
            }
        }
        let seconds = started.elapsed().as_secs_f64();
        cases.push(PhysicsCase {
            case: case.into(),
            steps,
            simulated_seconds: steps as f64 * dt,
            seconds,
            steps_per_second: steps as f64 / seconds,
        });
    }
    let report = PhysicsReport {
        benchmark: "physics".into(),
        scene: loaded.source.clone(),
        threads: 1,
        time_step: builder.physics.time_step,
        solver_iterations: builder.physics.solver_iterations,
        cases,
    };
    if args.json {
        outln!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        for c in &report.cases {
            outln!(
                "{} {}: {:.0} physics steps/s ({} steps, {:.1} s simulated, in {:.2} s)",
                report.scene,
                c.case,
                c.steps_per_second,
                c.steps,
                c.simulated_seconds,
                c.seconds
            );
        }
    }
    Ok(())
}

#[derive(Serialize)]
struct PrimitiveCase {
    action: String,
    count: usize,
    median_simulated_seconds: f64,
    median_wall_seconds: f64,
}

#[derive(Serialize)]
struct PrimitivesReport {
    benchmark: String,
    scene: String,
    threads: usize,
    actions: usize,
    episodes: usize,
    seconds: f64,
    actions_per_second: f64,
    /// Mean simulated time an action takes, s: the physics steps behind the speed (the same on
    /// every machine for the same number of actions).
    simulated_seconds_per_action: f64,
    /// Wall time of building worlds at resets, included in `seconds`.
    reset_seconds: f64,
    per_action: Vec<PrimitiveCase>,
}

fn median(values: &mut [f64]) -> f64 {
    values.sort_by(f64::total_cmp);
    values.get(values.len() / 2).copied().unwrap_or(f64::NAN)
}

/// Grid actions carried out in physics, one thread: uniformly random actions (seeded) from the
/// scene's initial state, episodes of at most 100 steps, the world rebuilt at each reset.
fn primitives(args: &BenchArgs) -> Result<()> {
    use rand::{RngExt, SeedableRng};
    use tabletop_grid::Env;
    let loaded = match &args.scene {
        Some(path) => crate::scene_file::load(path)?,
        None => paper_scene("3x1")?,
    };
    let builder = loaded.physics()?;
    let grid = loaded.scene.grid;
    let mut env = tabletop_robot::PhysicsEnv::new(builder, loaded.scene, 100)
        .map_err(|e| anyhow::anyhow!("scene {}: {e}", loaded.source))?;
    let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(0);
    let mut samples: std::collections::BTreeMap<&str, (Vec<f64>, Vec<f64>)> = Default::default();
    let (mut actions, mut episodes, mut reset_seconds, mut simulated_total) =
        (0usize, 0usize, 0.0, 0.0);
    let started = Instant::now();
    while started.elapsed().as_secs_f64() < args.seconds {
        let reset_started = Instant::now();
        env.reset(episodes as u64);
        reset_seconds += reset_started.elapsed().as_secs_f64();
        episodes += 1;
        loop {
            let action = grid.actions()[rng.random_range(0..grid.action_count())];
            let step_started = Instant::now();
            let step = env.step(action);
            let wall = step_started.elapsed().as_secs_f64();
            actions += 1;
            let simulated = env.last_primitive().map_or(0.0, |p| p.seconds);
            simulated_total += simulated;
            let entry = samples.entry(action.name()).or_default();
            entry.0.push(simulated);
            entry.1.push(wall);
            if step.terminated || step.truncated || started.elapsed().as_secs_f64() >= args.seconds
            {
                break;
            }
        }
    }
    let seconds = started.elapsed().as_secs_f64();
    let report = PrimitivesReport {
        benchmark: "primitives".into(),
        scene: loaded.source.clone(),
        threads: 1,
        actions,
        episodes,
        seconds,
        actions_per_second: actions as f64 / seconds,
        simulated_seconds_per_action: simulated_total / actions.max(1) as f64,
        reset_seconds,
        per_action: samples
            .into_iter()
            .map(|(action, (mut simulated, mut wall))| PrimitiveCase {
                action: action.into(),
                count: simulated.len(),
                median_simulated_seconds: median(&mut simulated),
                median_wall_seconds: median(&mut wall),
            })
            .collect(),
    };
    if args.json {
        outln!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        outln!(
            "{}: {:.0} grid actions/s, {:.3} simulated s each ({} actions, {} episodes, {:.2} s, of which {:.2} s building worlds at resets)",
            report.scene,
            report.actions_per_second,
            report.simulated_seconds_per_action,
            report.actions,
            report.episodes,
            report.seconds,
            report.reset_seconds
        );
        for c in &report.per_action {
            outln!(
                "  {:9} ×{:5}: median {:.3} s simulated, {:.2} ms wall",
                c.action,
                c.count,
                c.median_simulated_seconds,
                1e3 * c.median_wall_seconds
            );
        }
    }
    Ok(())
}

#[derive(Serialize)]
struct AffordancesReport {
    benchmark: String,
    model: String,
    kind: String,
    /// Reading the file and working out every reachable state's afforded set, once per model.
    load_seconds: f64,
    tabulate_seconds: f64,
    states: u64,
    /// One state's actions through the network, uncached (what a query would cost without the
    /// table), mean over states.
    uncached_query_microseconds: f64,
    /// SARSA with the oracle, then with the model's table.
    cases: Vec<Case>,
    /// Oracle steps per second over model steps per second (target: under 10).
    slowdown: f64,
}

/// A learned model inside SARSA: the one-time cost of tabulating it, the uncached cost of one
/// query, and whole paper runs with its table against the oracle's.
fn affordances(args: &BenchArgs) -> Result<()> {
    let path = args.model.as_ref().ok_or_else(|| {
        anyhow::anyhow!("bench affordances needs --model FILE (from `tabletop affordances train`)")
    })?;
    let started = Instant::now();
    let model = tabletop_runs::model_file::read_model(path)?;
    let load_seconds = started.elapsed().as_secs_f64();
    if model.kind() == tabletop_models::ModelKind::Cnn {
        return crate::cmd::bench_camera_model::run(
            path,
            &model,
            args.scene.as_deref(),
            args.seconds,
            args.json,
        );
    }
    let grid = model.grid();
    let size = format!("{}x{}", grid.width(), grid.height());
    let started = Instant::now();
    let table = model.tabulate()?;
    let tabulate_seconds = started.elapsed().as_secs_f64();
    let states: Vec<_> = grid.reachable_states().map(|s| grid.encode(&s)).collect();
    let sample: Vec<_> = states.iter().step_by((states.len() / 200).max(1)).collect();
    let started = Instant::now();
    for &&state in &sample {
        let pairs: Vec<_> = grid.actions().iter().map(|&a| (state, a)).collect();
        std::hint::black_box(model.predict_unsafe(&pairs)?);
    }
    let uncached = started.elapsed().as_secs_f64() / sample.len() as f64;
    let learned = Method {
        affordances: tabletop_learn::AffordanceSpec::Model {
            path: path.display().to_string(),
            kind: model.kind().name().to_string(),
            online: false,
            online_every: 0,
            table: Some(std::sync::Arc::new(table)),
        },
        mode: Mode::Explore,
        techniques: Default::default(),
    };
    let cases = vec![
        sarsa_case(&size, args.seconds)?,
        sarsa_case_with(&size, learned, args.seconds)?,
    ];
    let report = AffordancesReport {
        benchmark: "affordances".into(),
        model: path.display().to_string(),
        kind: model.kind().name().into(),
        load_seconds,
        tabulate_seconds,
        states: states.len() as u64,
        uncached_query_microseconds: uncached * 1e6,
        slowdown: cases[0].steps_per_second / cases[1].steps_per_second,
        cases,
    };
    if args.json {
        outln!("{}", serde_json::to_string_pretty(&report)?);
        return Ok(());
    }
    outln!(
        "{} model {} on {size}: read in {:.3} s, tabulated for {} states in {:.2} s; an uncached query (one state, all actions) takes {:.0} µs",
        report.kind,
        report.model,
        report.load_seconds,
        report.states,
        report.tabulate_seconds,
        report.uncached_query_microseconds
    );
    for c in &report.cases {
        outln!(
            "{} {}: {:.1} M steps/s, median over {} runs of 1000 episodes",
            c.scene,
            c.method,
            c.steps_per_second / 1e6,
            c.runs
        );
    }
    outln!(
        "the model's table makes SARSA {:.2}x slower than the oracle",
        report.slowdown
    );
    Ok(())
}
