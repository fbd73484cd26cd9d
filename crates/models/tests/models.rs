//! The learned-affordance models on real SARSA experience: datasets, the split, training,
//! files and their errors.

use tabletop_grid::{Action, Grid, GridEnv, Scene, StateCode, Step};
use tabletop_learn::{Method, Observer, RunSpec, SarsaConfig};
use tabletop_models::{
    AffordanceModel, Dataset, ModelKind, Row, StateSplit, TrainConfig, TransformerConfig, evaluate,
    train,
};

/// Rows of a classic SARSA run, as `tabletop dataset` collects them.
struct Collect {
    rows: Vec<Row>,
    episode: u32,
    step: u32,
}

impl Observer for Collect {
    fn on_step(&mut self, state: StateCode, action: Action, step: &Step) {
        self.rows
            .push(Row::of_step(state, action, step, self.episode, self.step));
        self.step += 1;
    }
    fn on_episode(&mut self, _: &tabletop_learn::EpisodeRecord) {
        self.episode += 1;
        self.step = 0;
    }
}

fn dataset(width: u32, height: u32, episodes: u32) -> Dataset {
    let scene = Scene::paper(width, height).unwrap();
    let spec = RunSpec {
        scene,
        method: Method::classic(),
        sarsa: SarsaConfig::default(),
        episodes,
        max_steps: 100,
        seed: 1000,
        eval_episodes: 1,
        dense_budget: 64 << 20,
    };
    let mut collect = Collect {
        rows: Vec::new(),
        episode: 0,
        step: 0,
    };
    spec.run_on(&mut GridEnv::new(scene, 100), &mut collect);
    Dataset {
        grid: scene.grid,
        rows: collect.rows,
        physical: Vec::new(),
    }
}

fn csv(dataset: &Dataset) -> String {
    let mut text = Dataset::header() + "\n";
    for row in &dataset.rows {
        text += &row.csv_line(&dataset.grid, "x");
        text.push('\n');
    }
    text
}

#[test]
fn the_feed_forward_model_learns_held_out_states_of_2x2() {
    let data = dataset(2, 2, 1000);
    let mut config = TrainConfig::default_for(ModelKind::Mlp);
    config.steps = 1500;
    let model = train(ModelKind::Mlp, &data, &config, &mut |_, _| {}).unwrap();
    let e = evaluate(&model, &data, config.split).unwrap();
    assert!(e.held_out_states > 50, "{}", e.held_out_states);
    let c = e.held_out;
    assert!(c.accuracy() >= 0.9 && c.recall() >= 0.95, "{c:?}");
    // No held-out state was among the training ones.
    assert!(e.training.total() > c.total());
}

#[test]
fn a_model_file_round_trips_and_training_is_repeatable() {
    let data = dataset(3, 1, 200);
    let mut config = TrainConfig::default_for(ModelKind::Mlp);
    config.steps = 200;
    let a = train(ModelKind::Mlp, &data, &config, &mut |_, _| {}).unwrap();
    let b = train(ModelKind::Mlp, &data, &config, &mut |_, _| {}).unwrap();
    let (bytes_a, bytes_b) = (a.to_bytes().unwrap(), b.to_bytes().unwrap());
    // Everything but the wall-clock time is the same.
    let weights = |m: &AffordanceModel| {
        let grid = m.grid();
        let pairs: Vec<_> = grid
            .reachable_states()
            .flat_map(|s| grid.actions().iter().map(move |&a| (grid.encode(&s), a)))
            .collect();
        m.failure_probabilities(&pairs).unwrap()
    };
    assert_eq!(weights(&a), weights(&b));
    let back = AffordanceModel::from_bytes(&bytes_a).unwrap();
    assert_eq!(weights(&back), weights(&a));
    assert_eq!(back.info, a.info);
    assert_eq!(back.tabulate().unwrap(), a.tabulate().unwrap());
    // The metadata is written in key order, so the same training writes the same bytes.
    assert!(bytes_a == bytes_b);
}

#[test]
fn a_small_transformer_trains_and_round_trips() {
    let data = dataset(3, 1, 100);
    let mut config = TrainConfig::default_for(ModelKind::Transformer);
    config.steps = 30;
    config.batch = 8;
    config.network = serde_json::to_value(TransformerConfig {
        layers: 2,
        width: 16,
        heads: 2,
        context: 8,
    })
    .unwrap();
    let mut losses = Vec::new();
    let model = train(ModelKind::Transformer, &data, &config, &mut |_, l| {
        losses.push(l)
    })
    .unwrap();
    assert_eq!(losses.len(), 30);
    assert!(losses.iter().all(|l| l.is_finite()));
    assert!(
        losses[25..].iter().sum::<f32>() < losses[..5].iter().sum::<f32>(),
        "{losses:?}"
    );
    let back = AffordanceModel::from_bytes(&model.to_bytes().unwrap()).unwrap();
    assert_eq!(back.kind(), ModelKind::Transformer);
    assert_eq!(back.tabulate().unwrap(), model.tabulate().unwrap());
    let again = train(ModelKind::Transformer, &data, &config, &mut |_, _| {}).unwrap();
    assert!(again.to_bytes().unwrap() == model.to_bytes().unwrap());
}

fn small_transformer(steps: usize) -> TrainConfig {
    let mut config = TrainConfig::default_for(ModelKind::Transformer);
    config.steps = steps;
    config.network = serde_json::to_value(TransformerConfig {
        layers: 2,
        width: 32,
        heads: 2,
        context: 5,
    })
    .unwrap();
    config
}

#[test]
fn the_transformer_learns_held_out_states_of_2x2() {
    let data = dataset(2, 2, 300);
    let config = small_transformer(600);
    let model = train(ModelKind::Transformer, &data, &config, &mut |_, _| {}).unwrap();
    let c = evaluate(&model, &data, config.split).unwrap().held_out;
    assert!(
        c.accuracy() >= 0.95 && c.precision() >= 0.9 && c.recall() >= 0.9,
        "{c:?}"
    );
}

#[test]
fn every_transformer_parameter_learns() {
    // candle's fused layer norm and softmax pass no gradient back: a model built on them
    // trains its output layer only.
    let data = dataset(3, 1, 50);
    let mut config = small_transformer(3);
    // Without weight decay, which would move even a weight that no gradient reaches.
    config.weight_decay = 0.0;
    let trained = train(ModelKind::Transformer, &data, &config, &mut |_, _| {}).unwrap();
    let fresh = AffordanceModel::fresh(
        ModelKind::Transformer,
        data.grid,
        config.network.clone(),
        config.seed,
    )
    .unwrap();
    let tensors = |m: &AffordanceModel| {
        candle_core::safetensors::load_buffer(&m.to_bytes().unwrap(), &candle_core::Device::Cpu)
            .unwrap()
    };
    let (before, after) = (tensors(&fresh), tensors(&trained));
    assert_eq!(before.len(), after.len());
    for (name, t) in &before {
        let change = (t - &after[name]).unwrap().abs().unwrap();
        // The query, key and value thirds of an attention's weight each (the softmax's gradient
        // reaches the first two only).
        let parts = if name.ends_with("qkv.weight") { 3 } else { 1 };
        for part in change.chunk(parts, 0).unwrap() {
            let sum = part.sum_all().unwrap().to_scalar::<f32>().unwrap();
            assert!(sum > 0.0, "`{name}` did not change in training");
        }
    }
}

#[test]
fn the_split_holds_out_about_the_fraction_asked_and_is_stable() {
    let split = StateSplit::default();
    let held = (0..10_000u64)
        .filter(|&s| split.is_test(StateCode(s)))
        .count();
    assert!((1800..2200).contains(&held), "{held}");
    let other = StateSplit { seed: 1, ..split };
    assert!((0..10_000u64).any(|s| split.is_test(StateCode(s)) != other.is_test(StateCode(s))));
}

#[test]
fn a_dataset_round_trips_through_csv() {
    let data = dataset(2, 2, 20);
    let back = Dataset::parse(&csv(&data)).unwrap();
    assert_eq!(back.grid, data.grid);
    assert_eq!(back.rows, data.rows);
    assert_eq!(back.episodes().len(), 20);
}

#[test]
fn bad_datasets_are_refused_with_line_and_column() {
    let data = dataset(3, 1, 5);
    let text = csv(&data);
    let err = |t: &str| Dataset::parse(t).unwrap_err().to_string();
    let no_failed = text.replacen("state,action,failed,", "state,action,fail,", 1);
    assert!(
        err(&no_failed).contains("column `failed`: the column is missing"),
        "{}",
        err(&no_failed)
    );
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    let mut fields: Vec<String> = lines[3].split(',').map(String::from).collect();
    fields[0] = "99999999".into();
    lines[3] = fields.join(",");
    let bad_state = lines.join("\n");
    let e = err(&bad_state);
    assert!(
        e.starts_with("line 4, column `state`: state 99999999 is out of range"),
        "{e}"
    );
    let other_size = text.replacen(",3x1\n", ",2x2\n", 1);
    assert!(err(&other_size).contains("a dataset holds one table size"));
    let bad_action = {
        let mut l: Vec<String> = text.lines().map(String::from).collect();
        let mut f: Vec<String> = l[1].split(',').map(String::from).collect();
        f[1] = "6".into();
        l[1] = f.join(",");
        l.join("\n")
    };
    assert!(
        err(&bad_action).contains("expected 0 to 4"),
        "{}",
        err(&bad_action)
    );
    assert!(err("state,action\n").contains("missing"));
    assert!(err(&(Dataset::header() + "\n")).contains("no rows"));
}

#[test]
fn files_that_are_not_models_are_refused() {
    let err = |b: &[u8]| match AffordanceModel::from_bytes(b) {
        Err(e) => e.to_string(),
        Ok(_) => panic!("accepted"),
    };
    assert!(err(b"not a model").contains("not a tabletop affordance model"));
    // A safetensors file of someone else's.
    let t =
        candle_core::Tensor::zeros(3, candle_core::DType::F32, &candle_core::Device::Cpu).unwrap();
    let bytes = safetensors::serialize([("x", &t)], None).unwrap();
    assert!(err(&bytes).contains("no `format` of ours"));
    // One of ours whose kind or shapes were changed.
    let data = dataset(3, 1, 20);
    let mut config = TrainConfig::default_for(ModelKind::Mlp);
    config.steps = 2;
    let model = train(ModelKind::Mlp, &data, &config, &mut |_, _| {}).unwrap();
    let bytes = model.to_bytes().unwrap();
    let text = unsafe { String::from_utf8_unchecked(bytes.clone()) };
    let gru = text.replacen("\\\"kind\\\":\\\"mlp\\\"", "\\\"kind\\\":\\\"gru\\\"", 1);
    assert_ne!(gru, text);
    assert!(
        err(gru.as_bytes()).contains("kind `gru` is not known"),
        "{}",
        err(gru.as_bytes())
    );
    let wide = text.replacen("\\\"width\\\":3", "\\\"width\\\":4", 1);
    assert!(
        err(wide.as_bytes()).contains("has shape"),
        "{}",
        err(wide.as_bytes())
    );
    let _ = Grid::new(3, 1);
    // A transformer of format version 1, from before its layers could learn.
    let model = train(
        ModelKind::Transformer,
        &data,
        &small_transformer(1),
        &mut |_, _| {},
    )
    .unwrap();
    let text = unsafe { String::from_utf8_unchecked(model.to_bytes().unwrap()) };
    let old = text.replacen("\"version\":\"2\"", "\"version\":\"1\"", 1);
    assert_ne!(old, text);
    assert!(
        err(old.as_bytes()).contains("transformer of model format version 1"),
        "{}",
        err(old.as_bytes())
    );
}
