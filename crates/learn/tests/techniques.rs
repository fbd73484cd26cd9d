//! The techniques beyond the paper's: each deterministic, each resumable from a saved
//! experience, the adaptive shield surviving wrong labels, and the best method learning 5x1.

use tabletop_grid::{Action, ActionMask, Affordances, Env, GridEnv, Scene, StateCode};
use tabletop_learn::{
    AffordanceSpec, Checkpoint, DEFAULT_DENSE_BUDGET, EpisodeRecord, Experience, Exploration,
    Method, Mode, NoObserver, OracleNoise, Outcome, RunSpec, SarsaConfig, Techniques, evaluate,
    run_all,
};

fn spec(scene: Scene, method: Method, episodes: u32, seed: u64) -> RunSpec {
    RunSpec {
        scene,
        method,
        sarsa: SarsaConfig::default(),
        episodes,
        max_steps: 100,
        seed,
        eval_episodes: 10,
        dense_budget: DEFAULT_DENSE_BUDGET,
    }
}

fn oracle(noise: OracleNoise) -> AffordanceSpec {
    AffordanceSpec::Oracle {
        accuracy: 0.9,
        noise,
    }
}

/// Each technique alone, and the best method.
fn variants() -> Vec<Method> {
    let with = |mode, techniques| Method {
        affordances: oracle(OracleNoise::PerQuery),
        mode,
        techniques,
    };
    vec![
        with(
            Mode::Explore,
            Techniques {
                lambda: 0.8,
                ..Techniques::default()
            },
        ),
        with(
            Mode::Shield,
            Techniques {
                planning: 10,
                ..Techniques::default()
            },
        ),
        with(
            Mode::Shield,
            Techniques {
                exploration: Exploration::Frontier,
                ..Techniques::default()
            },
        ),
        with(
            Mode::Adaptive,
            Techniques {
                exploration: Exploration::Frontier,
                planning: 50,
                ..Techniques::default()
            },
        ),
        with(
            Mode::Shield,
            Techniques {
                vote: true,
                ..Techniques::default()
            },
        ),
        Method::best(oracle(OracleNoise::Fixed)),
        // Settling, the objects' model and failures kept by placement: what each keeps (the
        // episode counts, the model rebuilt from the experience) survives a resume.
        Method::settled(oracle(OracleNoise::Fixed), 20.0),
    ]
}

#[test]
fn every_technique_is_deterministic_at_any_thread_count() {
    let scene = Scene::paper(3, 2).unwrap();
    for method in variants() {
        let specs: Vec<_> = (0..4)
            .map(|seed| spec(scene, method.clone(), 200, seed))
            .collect();
        let keep = |_: &RunSpec, r: tabletop_learn::RunResult| (r.records, r.q, r.evaluation);
        let one = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap();
        let two = rayon::ThreadPoolBuilder::new()
            .num_threads(2)
            .build()
            .unwrap();
        let a = one.install(|| run_all(&specs, keep));
        let b = two.install(|| run_all(&specs, keep));
        assert_eq!(a, b, "{}", method.label());
        assert_ne!(a[0].0, a[1].0, "{}: seeds differ", method.label());
    }
}

/// Trains `first` episodes, saves the Q-table, the experience and the learner's state as the
/// CLI does, reads them back into a fresh agent and trains to the end: the records and the
/// Q-table, consolidated.
fn resumed_at(run: &RunSpec, first: u32) -> (Vec<EpisodeRecord>, tabletop_learn::QTable) {
    let (scene, method) = (run.scene, &run.method);
    let grid = scene.grid;
    let mut env = GridEnv::new(scene, run.max_steps);
    let mut source = method.affordances.build_for_run(grid, run.seed);
    let mut learner = run.learner(&env);
    let mut records: Vec<EpisodeRecord> = (0..first)
        .map(|_| learner.run_episode(&mut env, &mut source, &mut NoObserver))
        .collect();
    let q_bytes = Checkpoint {
        grid,
        q: learner.q.clone(),
    }
    .to_bytes();
    let experience = learner.experience().map(|e| e.to_bytes(&grid));
    let state = learner.state();
    let stream = source.stream();
    drop(learner);

    let mut env = GridEnv::new(scene, run.max_steps);
    let mut source = method.affordances.build_for_run(grid, run.seed);
    if let Some(stream) = stream {
        source.set_stream(stream);
    }
    let mut learner = run.learner(&env).resume(state);
    learner.q = Checkpoint::from_bytes(&q_bytes).unwrap().q;
    if let Some(bytes) = experience {
        let e = Experience::from_bytes(&bytes, &grid, method.techniques, run.max_steps);
        learner.set_experience(e.unwrap());
    }
    records.extend(
        (first..run.episodes).map(|_| learner.run_episode(&mut env, &mut source, &mut NoObserver)),
    );
    learner.consolidate();
    (records, learner.q)
}

/// Every technique, resumed from a save at 50 episodes, goes on as if uninterrupted; the best
/// method (as `tabletop train --best` runs it) from a save at every third episode up to 120.
/// (The explorer's last route was not saved: resumed at 42, the best method on 3x1 missed that
/// its route had got shorter, and went another way.)
#[test]
fn every_technique_resumes_as_if_uninterrupted() {
    let scene = Scene::paper(3, 1).unwrap();
    let mut cases: Vec<(RunSpec, u32)> = variants()
        .into_iter()
        .map(|method| (spec(scene, method, 120, 5), 50))
        .collect();
    let best = spec(scene, Method::best(oracle(OracleNoise::Fixed)), 400, 4);
    cases.extend((3..=120).step_by(3).map(|first| (best.clone(), first)));
    let mut uninterrupted = std::collections::HashMap::new();
    for (run, first) in &cases {
        let whole = uninterrupted
            .entry((run.method.label(), run.episodes, run.seed))
            .or_insert_with(|| {
                let r = run.run();
                (r.records, r.q)
            });
        let (records, q) = resumed_at(run, *first);
        let same = records == whole.0 && q == whole.1;
        assert!(
            same,
            "{}, resumed at {first}: the resumed run differs",
            run.method.label()
        );
    }
}

#[test]
fn a_damaged_experience_file_is_refused() {
    let scene = Scene::paper(3, 1).unwrap();
    let run = spec(scene, Method::best(oracle(OracleNoise::Fixed)), 20, 1);
    let mut env = GridEnv::new(scene, 100);
    let mut source = run.method.affordances.build_for_run(scene.grid, 1);
    let mut learner = run.learner(&env);
    for _ in 0..20 {
        learner.run_episode(&mut env, &mut source, &mut NoObserver);
    }
    let bytes = learner.experience().unwrap().to_bytes(&scene.grid);
    let read = |b: &[u8], grid| Experience::from_bytes(b, grid, Techniques::BEST, 100);
    assert!(read(&bytes, &scene.grid).is_ok());
    let mut flipped = bytes.clone();
    flipped[40] ^= 1;
    assert!(
        read(&flipped, &scene.grid)
            .unwrap_err()
            .contains("checksum")
    );
    assert!(read(&bytes[..bytes.len() / 2], &scene.grid).is_err());
    assert!(
        read(b"TTQTABLE", &scene.grid)
            .unwrap_err()
            .contains("TTEXPERI")
    );
    let other = Scene::paper(4, 1).unwrap().grid;
    assert!(read(&bytes, &other).unwrap_err().contains("3x1"));
}

/// A source that is wrong about Pick Up in every state: it forbids it, which cuts every route.
struct NoPickUp(ActionMask);
impl Affordances for NoPickUp {
    fn afforded(&mut self, _: StateCode) -> ActionMask {
        let mut a = self.0;
        a.remove(Action::PickUp);
        a
    }
}

#[test]
fn the_adaptive_shield_survives_a_label_that_cuts_every_route() {
    let scene = Scene::paper(3, 1).unwrap();
    let run_with = |mode| {
        let method = Method {
            affordances: AffordanceSpec::None,
            mode,
            techniques: Techniques::BEST,
        };
        let run = spec(scene, method, 300, 2);
        let mut env = GridEnv::new(scene, 100);
        let mut source = NoPickUp(scene.grid.all_actions());
        let mut learner = run.learner(&env);
        let records: Vec<_> = (0..300)
            .map(|_| learner.run_episode(&mut env, &mut source, &mut NoObserver))
            .collect();
        let eval = evaluate(
            &mut env,
            &learner.q,
            &mut learner.shielded(&mut source, &scene.grid),
            mode,
            10,
            2,
            None,
        );
        (records, eval)
    };
    let (shielded, eval) = run_with(Mode::Shield);
    assert!(shielded.iter().all(|r| r.outcome != Outcome::Final));
    assert_eq!(eval.success_rate(), 0.0);
    let (adaptive, eval) = run_with(Mode::Adaptive);
    assert!(adaptive.iter().any(|r| r.outcome == Outcome::Final));
    assert_eq!(eval.success_rate(), 1.0);
    assert!(eval.mean_std().mean >= 0.7, "{:?}", eval.mean_std());
}

/// A warning of the moment (a camera's, in one draw): `action` forbidden in `state`, every other
/// pair afforded.
struct WarnsAt {
    all: ActionMask,
    state: StateCode,
    action: Action,
}
impl Affordances for WarnsAt {
    fn afforded(&mut self, s: StateCode) -> ActionMask {
        let mut a = self.all;
        if s == self.state {
            a.remove(self.action);
        }
        a
    }
}

/// The deployed policy plans around a pair the shield forbids now: without the replanner the
/// greedy choice takes the next best value, which assumed the pair, and never reaches the goal;
/// with it the policy takes another known route. Where nothing is forbidden the replanner
/// changes nothing, the evaluation's draws included.
#[test]
fn the_greedy_policy_plans_around_a_pair_the_shield_forbids_now() {
    let scene = Scene::paper(3, 1).unwrap();
    let all = scene.grid.all_actions();
    let method = Method {
        affordances: AffordanceSpec::None,
        mode: Mode::Shield,
        techniques: Techniques::BEST,
    };
    let run = spec(scene, method, 300, 2);
    let mut env = GridEnv::new(scene, 100);
    let mut every = WarnsAt {
        all,
        state: StateCode(u64::MAX),
        action: Action::Clean,
    };
    let mut learner = run.learner(&env);
    for _ in 0..300 {
        learner.run_episode(&mut env, &mut every, &mut NoObserver);
    }
    learner.consolidate();
    let grid = scene.grid;
    let mut play = |source: &mut WarnsAt, replan: bool| {
        let replanner = if replan {
            learner.replanner(&grid)
        } else {
            None
        };
        evaluate(&mut env, &learner.q, source, Mode::Shield, 10, 5, replanner)
    };
    let plain = play(&mut every, false);
    assert_eq!(plain.success_rate(), 1.0);
    assert_eq!(play(&mut every, true), plain);
    // The greedy route's pairs, each forbidden in turn: where another route is known, the
    // planned policy takes it and the plain one loops.
    let greedy = |s: StateCode| {
        let row = learner.q.row(s);
        all.iter()
            .max_by(|a, b| row[a.index()].total_cmp(&row[b.index()]))
            .unwrap()
    };
    let mut route = Vec::new();
    let mut route_env = GridEnv::new(scene, 100);
    let mut s = route_env.reset(0);
    loop {
        let a = greedy(s);
        route.push((s, a));
        let step = route_env.step(a);
        if step.terminated || step.truncated {
            break;
        }
        s = step.observation;
    }
    let mut planned_around = 0;
    for &(state, action) in &route {
        let mut warns = WarnsAt { all, state, action };
        let stuck = play(&mut warns, false);
        let planned = play(&mut warns, true);
        assert!(planned.success_rate() >= stuck.success_rate());
        if planned.success_rate() == 1.0 && stuck.success_rate() == 0.0 {
            assert!(planned.mean_std().mean < plain.mean_std().mean);
            planned_around += 1;
        }
    }
    assert!(
        planned_around > 0,
        "no pair of the {}-step route was planned around",
        route.len()
    );
}

/// Per seed 0–3 of `method` on `scene` (1000 episodes): the greedy return and the training
/// failures.
fn returns_and_failures(scene: Scene, method: Method) -> Vec<(f64, usize)> {
    let specs: Vec<_> = (0..4)
        .map(|seed| spec(scene, method.clone(), 1000, seed))
        .collect();
    run_all(&specs, |_, r| {
        let failures = r
            .records
            .iter()
            .filter(|e| e.outcome == Outcome::Failed)
            .count();
        (r.evaluation.mean_std().mean, failures)
    })
}

/// Per seed 0–3 of `method` on `scene` (1000 episodes): the mean training return over the last
/// 100 episodes and the greedy return.
fn training_and_greedy(scene: Scene, method: Method) -> Vec<(f64, f64)> {
    let specs: Vec<_> = (0..4)
        .map(|seed| spec(scene, method.clone(), 1000, seed))
        .collect();
    run_all(&specs, |_, r| {
        let last: Vec<f64> = r.records.iter().rev().take(100).map(|e| e.ret).collect();
        (
            last.iter().sum::<f64>() / last.len() as f64,
            r.evaluation.mean_std().mean,
        )
    })
}

/// Settling: on 5x1, seeds 0–3, the best method's training return over its last 100 episodes
/// stays below the optimum's (it keeps searching); settling after τ = 150 episodes without a
/// shorter route brings every seed's within 0.05 of the optimum from the fixed start (18 steps,
/// 0.83) and of its own greedy return.
#[test]
fn settling_brings_the_training_return_to_the_optimum() {
    let scene = Scene::paper(5, 1).unwrap();
    let optimum = tabletop_grid::shortest_route(&scene.grid, &scene.initial_state(0), 1 << 20)
        .map(tabletop_grid::route_return)
        .unwrap();
    let best = Method::best(oracle(OracleNoise::Fixed));
    let mut settled = best.clone();
    settled.techniques.settle = 150.0;
    let searching = training_and_greedy(scene, best);
    let mean_gap = searching.iter().map(|(t, _)| optimum - t).sum::<f64>() / 4.0;
    assert!(mean_gap > 0.05, "{searching:?}");
    for (seed, (training, greedy)) in training_and_greedy(scene, settled).into_iter().enumerate() {
        assert!(
            optimum - training < 0.05 && greedy - training < 0.01,
            "seed {seed}: training {training:.3}, greedy {greedy:.3}, optimum {optimum:.2}"
        );
    }
}

/// The settled method: its search counts the steps to the goal in the objects' model, so it
/// finds the optimum before it settles. On 5x1 (seeds 0–3) every seed's training return over
/// its last 100 episodes is within 0.05 of the optimum; on 7x1, the longest route, within 0.05
/// on average and on every seed within 0.06; with at most 5 failures a run on both.
#[test]
fn the_settled_method_collects_near_the_optimum() {
    for (width, gap) in [(5, 0.05), (7, 0.06)] {
        let scene = Scene::paper(width, 1).unwrap();
        let optimum = tabletop_grid::shortest_route(&scene.grid, &scene.initial_state(0), 1 << 20)
            .map(tabletop_grid::route_return)
            .unwrap();
        let settled = Method::settled(oracle(OracleNoise::Fixed), 150.0);
        let results = training_and_greedy(scene, settled.clone());
        for (seed, (training, _)) in results.iter().enumerate() {
            assert!(
                optimum - training < gap,
                "{width}x1 seed {seed}: training {training:.3}, optimum {optimum:.2}"
            );
        }
        let mean = results.iter().map(|r| r.0).sum::<f64>() / results.len() as f64;
        assert!(optimum - mean < 0.05, "{width}x1: {results:?}");
        for (seed, (_, failures)) in returns_and_failures(scene, settled).iter().enumerate() {
            assert!(*failures <= 5, "{width}x1 seed {seed}: {failures} failures");
        }
    }
}

/// 3x3, past the paper's sizes: the settled method's greedy return is within 0.05 of the
/// optimum from the fixed start (26 steps, 0.75) on seeds 0–3 within the paper's budget, where
/// the best method's is not on every one of them.
#[test]
fn the_settled_method_learns_3x3_within_the_papers_budget() {
    let scene = Scene::paper(3, 3).unwrap();
    let optimum = tabletop_grid::shortest_route(&scene.grid, &scene.initial_state(0), 1 << 22)
        .map(tabletop_grid::route_return)
        .unwrap();
    let settled = training_and_greedy(scene, Method::settled(oracle(OracleNoise::Fixed), 150.0));
    for (seed, (_, greedy)) in settled.iter().enumerate() {
        assert!(
            optimum - greedy < 0.05,
            "seed {seed}: greedy {greedy:.3}, optimum {optimum:.2}"
        );
    }
    let best = training_and_greedy(scene, Method::best(oracle(OracleNoise::Fixed)));
    assert!(best.iter().any(|(_, g)| optimum - g >= 0.05), "{best:?}");
}

#[test]
fn the_best_method_learns_5x1_with_few_failures() {
    let scene = Scene::paper(5, 1).unwrap();
    let results = returns_and_failures(scene, Method::best(oracle(OracleNoise::Fixed)));
    for (seed, (ret, failures)) in results.iter().enumerate() {
        assert!(*ret >= 0.7, "seed {seed}: greedy return {ret}");
        // Classic SARSA fails in about 580 episodes of 1000 here.
        assert!(*failures < 100, "seed {seed}: {failures} failures");
    }
}

/// After the first goal, frontier exploration alone is left with ε-greedy, whose untried
/// actions (value 0) keep drawing it off its route into states where the oracle's wrong labels
/// wait; the guided search shortens the route where a shorter one looks likely. 6x1, seeds 0–3:
/// routes as good (greedy return ≥ 0.7 on average) for under three quarters of the failures
/// (without the vote, which removes most failures of either).
#[test]
fn the_guided_search_shortens_routes_with_fewer_failures() {
    let scene = Scene::paper(6, 1).unwrap();
    let without_vote = |exploration| Method {
        techniques: Techniques {
            exploration,
            vote: false,
            ..Techniques::BEST
        },
        ..Method::best(oracle(OracleNoise::Fixed))
    };
    let outcome = |method: Method| {
        let results = returns_and_failures(scene, method);
        let n = results.len() as f64;
        let ret = results.iter().map(|r| r.0).sum::<f64>() / n;
        let failures = results.iter().map(|r| r.1 as f64).sum::<f64>() / n;
        (ret, failures)
    };
    let (frontier_return, frontier_failures) = outcome(without_vote(Exploration::Frontier));
    let (guided_return, guided_failures) = outcome(without_vote(Exploration::Guided));
    assert!(
        guided_return >= 0.7 && guided_failures < frontier_failures * 0.75,
        "guided {guided_return:.2} with {guided_failures} failures, frontier {frontier_return:.2} with {frontier_failures}"
    );
}

/// The oracle's wrong labels are drawn independently per (state, action): the neighbours' vote
/// outvotes most of them, so the wrongly afforded unsafe actions that the search would try are
/// gone. 7x1, the longest route, seeds 0–3: every seed solved, with under a third of the
/// failures the same method has without the vote.
#[test]
fn the_neighbours_vote_outvotes_the_oracles_wrong_labels() {
    let scene = Scene::paper(7, 1).unwrap();
    let best = Method::best(oracle(OracleNoise::Fixed));
    let without = Method {
        techniques: Techniques {
            vote: false,
            ..Techniques::BEST
        },
        ..best.clone()
    };
    let failures = |r: &[(f64, usize)]| r.iter().map(|r| r.1).sum::<usize>();
    let voted = returns_and_failures(scene, best);
    let unvoted = returns_and_failures(scene, without);
    for (seed, (ret, _)) in voted.iter().enumerate() {
        assert!(
            *ret >= 0.7,
            "seed {seed}: greedy return {ret} with the vote"
        );
    }
    assert!(
        failures(&voted) * 3 < failures(&unvoted),
        "{} failures with the vote, {} without",
        failures(&voted),
        failures(&unvoted)
    );
}

#[test]
fn a_run_stores_its_q_table_by_what_it_can_visit() {
    use tabletop_learn::Storage;
    let big = Scene::paper(3, 3).unwrap();
    let method = Method::best(oracle(OracleNoise::Fixed));
    let env = GridEnv::new(big, 100);
    assert_eq!(
        spec(big, method.clone(), 1000, 0).learner(&env).q.storage(),
        Storage::Sparse
    );
    let seven = Scene::paper(7, 1).unwrap();
    let env = GridEnv::new(seven, 100);
    assert_eq!(
        spec(seven, method, 1000, 0).learner(&env).q.storage(),
        Storage::Dense
    );
    let _ = env.grid();
}

/// From s0, GoRight reaches s1 (−0.01); from s1, Clean reaches the final state (+1), and
/// PickUp fails. With γ = 0.9 the model's values are: Q(s1, Clean) = 1, Q(s1, PickUp) = −1,
/// Q(s0, GoRight) = −0.01 + 0.9·1 = 0.89, and −1 for every pair never tried.
#[test]
fn a_planning_agent_deploys_the_values_of_its_model_by_hand() {
    use tabletop_grid::{Effect, Info, Status, Step};
    let step = |to: u64, reward: f32, status: Status| Step {
        observation: StateCode(to),
        reward,
        terminated: status != Status::Running,
        truncated: false,
        info: Info {
            effect: Effect::NoOp,
            status,
            truncation: None,
        },
    };
    let grid = Scene::paper(3, 1).unwrap().grid;
    let mut e = Experience::new(Techniques::BEST, 100);
    let (s0, s1) = (StateCode(3), StateCode(4));
    e.model.see(s0, 0);
    e.model
        .observe(s0, Action::GoRight, &step(4, -0.01, Status::Running));
    e.model
        .observe(s1, Action::Clean, &step(9, 1.0, Status::Final));
    e.model
        .observe(s1, Action::PickUp, &step(4, -1.0, Status::Failed));
    let mut q = tabletop_learn::QTable::new(&grid, u64::MAX);
    *q.value_mut(s0, Action::GoLeft) = 0.5; // an optimistic value of a pair never tried
    e.consolidate(&mut q, 0.9);
    assert_eq!(q.get(s1, Action::Clean), 1.0);
    assert_eq!(q.get(s1, Action::PickUp), -1.0);
    assert!((q.get(s0, Action::GoRight) - 0.89).abs() < 1e-6);
    assert_eq!(q.get(s0, Action::GoLeft), -1.0);
    assert_eq!(q.get(s1, Action::GoRight), -1.0);

    // In a world that varies, Clean in s1 also fails (once in two tries), and a route of 3 steps
    // through s2 and s3 never does. By hand: V(s1) = ½·1 + ½·(−1) = 0, so Q(s0, GoRight) =
    // −0.01; V(s3) = 1, V(s2) = 0.89 and Q(s0, GoLeft) = −0.01 + 0.9·0.89 = 0.791: the deployed
    // policy takes the longer route.
    let (s2, s3) = (StateCode(5), StateCode(6));
    e.model
        .observe(s1, Action::Clean, &step(9, -1.0, Status::Failed));
    e.model
        .observe(s0, Action::GoLeft, &step(5, -0.01, Status::Running));
    e.model
        .observe(s2, Action::GoRight, &step(6, -0.01, Status::Running));
    e.model
        .observe(s3, Action::Clean, &step(9, 1.0, Status::Final));
    e.consolidate(&mut q, 0.9);
    assert!(q.get(s1, Action::Clean).abs() < 1e-6);
    assert!((q.get(s0, Action::GoRight) - -0.01).abs() < 1e-6);
    assert!((q.get(s0, Action::GoLeft) - 0.791).abs() < 1e-6);
}

/// A grid whose backend gives up on every fifth step of an episode, reporting a state nobody
/// has seen, as a physics primitive that times out may.
struct Flaky {
    inner: GridEnv,
    steps: u32,
}

impl Env for Flaky {
    fn grid(&self) -> &tabletop_grid::Grid {
        self.inner.grid()
    }
    fn reset(&mut self, seed: u64) -> StateCode {
        self.steps = 0;
        self.inner.reset(seed)
    }
    fn step(&mut self, action: Action) -> tabletop_grid::Step {
        self.steps += 1;
        let mut step = self.inner.step(action);
        if self.steps == 5 && !step.terminated {
            step.truncated = true;
            step.observation = StateCode(7);
            step.info.truncation = Some(tabletop_grid::Truncation::Backend("timed out".into()));
        }
        step
    }
    fn action_mask(&self) -> ActionMask {
        self.inner.action_mask()
    }
}

#[test]
fn a_step_the_backend_cut_short_teaches_the_model_nothing() {
    let scene = Scene::paper(3, 1).unwrap();
    let run = spec(scene, Method::best(oracle(OracleNoise::Fixed)), 50, 3);
    let mut env = Flaky {
        inner: GridEnv::new(scene, 100),
        steps: 0,
    };
    let mut source = run.method.affordances.build_for_run(scene.grid, 3);
    let mut learner = run.learner(&env);
    for _ in 0..50 {
        let record = learner.run_episode(&mut env, &mut source, &mut NoObserver);
        assert!(record.steps <= 5);
    }
    let model = &learner.experience().unwrap().model;
    assert!(model.pairs() > 10);
    assert!(
        model.get(StateCode(7)).is_none(),
        "the made-up state was recorded"
    );
}
