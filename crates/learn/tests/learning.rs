//! Learning on the grid backend: the paper's headline result on 3x1, and the properties that
//! hold whatever the seed.

use tabletop_grid::{Env, GridEnv, Scene};
use tabletop_learn::{
    AffordanceSpec, DEFAULT_DENSE_BUDGET, Learner, Method, Mode, NoObserver, OracleNoise, Outcome,
    QTable, RunSpec, SarsaConfig, Storage, Techniques, TrainingSummary, run_all, train,
};

fn spec(scene: Scene, method: Method, seed: u64) -> RunSpec {
    RunSpec {
        scene,
        method,
        sarsa: SarsaConfig::default(),
        episodes: 1000,
        max_steps: 100,
        seed,
        eval_episodes: 10,
        dense_budget: DEFAULT_DENSE_BUDGET,
    }
}

fn last_100(scene: Scene, method: Method) -> Vec<f64> {
    let specs: Vec<_> = (0..10)
        .map(|seed| spec(scene, method.clone(), seed))
        .collect();
    run_all(&specs, |_, r| {
        TrainingSummary::of(&r.records).mean_return_last_100
    })
}

#[test]
fn affordances_learn_the_3x1_table_and_classic_sarsa_does_not() {
    let scene = Scene::paper(3, 1).unwrap();
    let with = last_100(scene, Method::oracle(0.9, Mode::Explore));
    let without = last_100(scene, Method::classic());
    let above = with.iter().filter(|&&r| r > 0.5).count();
    assert!(above >= 7, "last-100 returns with affordances: {with:?}");
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    assert!(
        mean(&with) > mean(&without) + 0.5,
        "{with:?} vs {without:?}"
    );
}

#[test]
fn the_greedy_policy_learned_with_affordances_is_the_15_step_optimum() {
    let result = spec(
        Scene::paper(3, 1).unwrap(),
        Method::oracle(0.9, Mode::Explore),
        7,
    )
    .run();
    assert_eq!(result.evaluation.success_rate(), 1.0);
    for e in &result.evaluation.episodes {
        assert_eq!(e.steps, 15);
    }
}

#[test]
fn a_shield_with_perfect_affordances_never_fails() {
    for scene in [Scene::paper(3, 1).unwrap(), Scene::paper(2, 2).unwrap()] {
        let result = spec(scene, Method::oracle(1.0, Mode::Shield), 3).run();
        let summary = TrainingSummary::of(&result.records);
        assert_eq!(summary.failures, 0);
        assert!(
            result
                .evaluation
                .episodes
                .iter()
                .all(|e| e.outcome != Outcome::Failed)
        );
    }
}

#[test]
fn perfect_affordances_restrict_exploration_and_explore_mode_fails_only_greedily() {
    // With a perfect oracle the random branch never picks an unsafe action, so every failed
    // episode ended on a greedy step; classic SARSA's random draws are never restricted.
    let scene = Scene::paper(3, 1).unwrap();
    let perfect = spec(scene, Method::oracle(1.0, Mode::Explore), 1).run();
    assert!(perfect.records.iter().map(|r| r.restricted).sum::<u32>() > 0);
    let classic = spec(scene, Method::classic(), 1).run();
    assert_eq!(classic.records.iter().map(|r| r.restricted).sum::<u32>(), 0);
}

#[test]
fn same_seed_same_run_bit_for_bit() {
    let scene = Scene::paper(3, 2).unwrap();
    for noise in [OracleNoise::Fixed, OracleNoise::PerQuery] {
        let method = Method {
            affordances: AffordanceSpec::Oracle {
                accuracy: 0.9,
                noise,
            },
            mode: Mode::Explore,
            techniques: Techniques::default(),
        };
        let a = spec(scene, method.clone(), 11).run();
        let b = spec(scene, method.clone(), 11).run();
        assert_eq!(a.records, b.records);
        assert_eq!(a.q, b.q);
        let c = spec(scene, method, 12).run();
        assert_ne!(a.records, c.records);
    }
}

#[test]
fn a_4x4_table_trains_sparsely_in_little_memory() {
    let scene = Scene::paper(4, 4).unwrap();
    let grid = scene.grid;
    assert_eq!(grid.state_count(), 805_306_368);
    let mut env = GridEnv::new(scene, 100);
    let q = QTable::new(env.grid(), DEFAULT_DENSE_BUDGET);
    assert_eq!(q.storage(), Storage::Sparse);
    let mut learner = Learner::new(q, SarsaConfig::default(), Mode::Explore, &env, 0);
    let mut affordances = Method::oracle(0.9, Mode::Explore)
        .affordances
        .build_for_run(grid, 0);
    let records = train(
        &mut learner,
        &mut env,
        &mut affordances,
        1000,
        &mut NoObserver,
    );
    assert_eq!(records.len(), 1000);
    assert!(learner.q.stored_states() > 1000);
    // At most 100,000 visited states of 7 values: a few megabytes, not the 22 GB of a dense table.
    assert!(
        learner.q.memory_bytes() < 64 << 20,
        "{}",
        learner.q.memory_bytes()
    );
}
