//! The camera network on frames whose content alone decides the label: it must learn from the
//! pixels (the state says nothing of it), score on held-out states and draws, read its file
//! back, and train to the same bytes from the same seed.

use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64Mcg;
use tabletop_grid::{Action, Grid, StateCode};
use tabletop_models::{
    AffordanceModel, CameraSpec, CnnConfig, Dataset, FrameShard, FramedDataset, ModelKind,
    Physical, RecallRows, Row, RowPart, StateSplit, TrainConfig, predict_rows, row_probabilities,
    score_rows, train_cnn,
};

const SIDE: usize = 24;

/// Rows of random reachable states and actions, each with a frame of a "cup" (segment 2, 6×6
/// pixels) at a random place; a step fails when the cup stands in the image's left half and
/// the action's index is even.
fn framed(rows: usize, seed: u64) -> (Dataset, FrameShard) {
    framed_on(Grid::new(3, 1).unwrap(), rows, seed)
}

/// [`framed`] on `grid`'s table.
fn framed_on(grid: Grid, rows: usize, seed: u64) -> (Dataset, FrameShard) {
    let states: Vec<StateCode> = grid.reachable_states().map(|s| grid.encode(&s)).collect();
    let mut rng = Pcg64Mcg::seed_from_u64(seed);
    let camera = CameraSpec {
        name: "front".into(),
        width: SIDE,
        height: SIDE,
        images: vec!["depth".into(), "segmentation".into()],
        config: serde_json::json!({ "name": "front", "far": 2.0 }),
    };
    let mut shard = FrameShard::new(
        0,
        vec![camera],
        vec!["background".into(), "table".into(), "cup".into()],
    );
    let mut dataset = Dataset {
        grid,
        rows: Vec::new(),
        physical: Vec::new(),
    };
    for i in 0..rows {
        let state = states[rng.random_range(0..states.len())];
        let action = grid.actions()[rng.random_range(0..grid.action_count())];
        let (x, y) = (rng.random_range(0..SIDE - 6), rng.random_range(0..SIDE - 6));
        let frames = &mut shard.frames[0];
        for py in 0..SIDE {
            for px in 0..SIDE {
                let cup = (x..x + 6).contains(&px) && (y..y + 6).contains(&py);
                frames.depth.push(if cup { 0.8 } else { 1.0 });
                frames.segmentation.push(if cup { 2 } else { 1 });
            }
        }
        shard.rows += 1;
        let failed = x + 3 < SIDE / 2 && action.index().is_multiple_of(2);
        dataset.rows.push(Row {
            state,
            action,
            failed,
            next_state: state,
            episode: (i / 4) as u32,
            step: (i % 4) as u32,
        });
        dataset.physical.push(Physical {
            rules_failed: false,
            reason: String::new(),
            frame: Some(("frames-000000.safetensors".into(), i as u32)),
        });
    }
    (dataset, shard)
}

fn config(steps: usize) -> TrainConfig {
    TrainConfig {
        steps,
        batch: 32,
        learning_rate: 3e-3,
        ..TrainConfig::default_for(ModelKind::Cnn)
    }
}

fn network(shard: &FrameShard) -> CnnConfig {
    let mut c = CnnConfig::new(
        shard.cameras.clone(),
        vec!["depth".into(), "segmentation".into()],
    );
    c.channels = [8, 16, 16];
    c.hidden = 32;
    c
}

/// A camera model trained by `config` on a dataset whose failures only the pixels tell, with
/// the dataset and its frames.
fn trained_on_pixels(config: &TrainConfig) -> (Dataset, Vec<FrameShard>, AffordanceModel) {
    let (dataset, shard) = framed(1200, 1);
    let shards = vec![shard];
    let data = FramedDataset {
        dataset: &dataset,
        shards: &shards,
    };
    let model = train_cnn(
        std::slice::from_ref(&data),
        network(&shards[0]),
        config,
        &mut |_, _| {},
    )
    .unwrap();
    (dataset, shards, model)
}

/// A camera model trained for a recall of 1 on `recall_on`'s rows: it is fitted on the rows
/// `fitted` keeps, and its threshold lies a hair below the lowest probability of a failure of
/// the rows `chosen_on` keeps (these rows are scored in other batches than training scored
/// them in), so that every one of those is flagged.
fn check_recall_of_one(
    recall_on: RecallRows,
    fitted: &dyn Fn(&Row) -> bool,
    chosen_on: &dyn Fn(&Row) -> bool,
) {
    let (dataset, shards, model) = trained_on_pixels(&TrainConfig {
        recall: Some(1.0),
        recall_on,
        ..config(60)
    });
    let data = FramedDataset {
        dataset: &dataset,
        shards: &shards,
    };
    let report: tabletop_models::TrainReport =
        serde_json::from_value(model.info.training.clone()).unwrap();
    assert_eq!(
        report.examples,
        dataset.rows.iter().filter(|r| fitted(r)).count()
    );
    assert_eq!(
        (report.config.recall, report.config.recall_on),
        (Some(1.0), recall_on)
    );
    let p = row_probabilities(&model, &data).unwrap();
    let failures: Vec<f32> = dataset
        .rows
        .iter()
        .zip(&p)
        .filter(|(r, _)| chosen_on(r) && r.failed)
        .map(|(_, &p)| p)
        .collect();
    assert!(failures.len() > 5, "{} failures", failures.len());
    let lowest = failures.iter().copied().fold(f32::INFINITY, f32::min);
    let t = model.info.threshold;
    assert!(
        t <= lowest && t > lowest * (1.0 - 1e-4),
        "{t} against {lowest}"
    );
}

#[test]
fn a_recall_to_reach_chooses_the_threshold_on_a_validation_fold_kept_out_of_the_fit() {
    let split = StateSplit::default();
    let fold = split.validation();
    let training = |r: &Row| RowPart::of(split, r) == RowPart::Training;
    let in_fold = |r: &Row| training(r) && fold.is_test(r.state);
    check_recall_of_one(RecallRows::Fold, &|r| training(r) && !in_fold(r), &in_fold);
}

#[test]
fn a_recall_on_the_training_rows_fits_them_all_and_flags_every_failure_among_them() {
    let split = StateSplit::default();
    let training = |r: &Row| RowPart::of(split, r) == RowPart::Training;
    check_recall_of_one(RecallRows::Training, &training, &training);
}

#[test]
fn the_camera_network_learns_what_only_the_pixels_say() {
    let (dataset, shards, model) = trained_on_pixels(&config(400));
    let data = FramedDataset {
        dataset: &dataset,
        shards: &shards,
    };
    let split = StateSplit::default();
    let score = score_rows(&dataset, split, &predict_rows(&model, &data).unwrap());
    for (part, c) in [
        ("held-out states", score.held_out_states),
        ("held-out draws", score.held_out_draws),
    ] {
        assert!(c.total() > 50, "{part}: {} rows", c.total());
        assert!(
            c.accuracy() > 0.9,
            "{part}: accuracy {:.3} ({c:?})",
            c.accuracy()
        );
        assert!(c.recall() > 0.85, "{part}: recall {:.3}", c.recall());
    }
    // A model that reads the state alone cannot do it: the label is half of the even actions.
    let bytes = model.to_bytes().unwrap();
    let back = AffordanceModel::from_bytes(&bytes).unwrap();
    assert_eq!(back.kind(), ModelKind::Cnn);
    assert_eq!(back.cameras(), model.cameras());
    assert_eq!(
        predict_rows(&back, &data).unwrap(),
        predict_rows(&model, &data).unwrap()
    );
    let again = train_cnn(
        std::slice::from_ref(&data),
        network(&shards[0]),
        &config(400),
        &mut |_, _| {},
    )
    .unwrap();
    assert_eq!(
        again.to_bytes().unwrap(),
        bytes,
        "the same seed trains other weights"
    );
}

#[test]
fn one_moment_of_frames_gives_every_actions_probability() {
    let (dataset, shard) = framed(200, 2);
    let shards = [shard];
    let data = FramedDataset {
        dataset: &dataset,
        shards: &shards,
    };
    let model = train_cnn(
        std::slice::from_ref(&data),
        network(&shards[0]),
        &config(20),
        &mut |_, _| {},
    )
    .unwrap();
    let seen = data.seen(7).unwrap();
    let all = model.frame_failure_probabilities(&seen, None).unwrap();
    assert_eq!(all.len(), Action::ALL.len());
    let rows = tabletop_models::frame_failure_probabilities(&model, &data, &[7]).unwrap();
    let held = dataset.grid.decode_fields(dataset.rows[7].state).held;
    let for_held = model.frame_failure_probabilities(&seen, held).unwrap();
    assert_eq!(rows[0], for_held[dataset.rows[7].action.index()]);
    // The moment's pass without a graph gives the graph's probabilities, row after row.
    let mut moment = model.moment_network().unwrap();
    for row in [0, 7, 31, 150] {
        let seen = data.seen(row).unwrap();
        let held = dataset.grid.decode_fields(dataset.rows[row].state).held;
        let graph = model.frame_failure_probabilities(&seen, held).unwrap();
        let fast = moment.failure_probabilities(&seen, held);
        for (g, f) in graph.iter().zip(fast) {
            assert!((g - f).abs() < 1e-5, "row {row}: graph {g}, moment {f}");
        }
    }
    // A state model's question is refused with what a cnn needs.
    let e = model
        .failure_probabilities(&[(dataset.rows[0].state, Action::from_index(0).unwrap())])
        .unwrap_err()
        .to_string();
    assert!(e.contains("frames"), "{e}");
}

#[test]
fn a_network_that_cannot_read_the_dataset_is_refused_with_why() {
    let (_, shard) = framed(10, 3);
    let mut c = network(&shard);
    c.inputs = vec!["rgb".into()];
    let e = c.validate().unwrap_err();
    assert!(e.contains("no rgb images") && e.contains("--images"), "{e}");
    let mut c = network(&shard);
    c.pool = 4;
    let e = c.validate().unwrap_err();
    assert!(e.contains("too small"), "{e}");
}

/// Online, from a fresh network, one example at a time: it learns what the pixels say, and a
/// copy saved midway and restored goes on exactly as the original.
#[test]
fn an_online_model_learns_from_a_stream_and_resumes_exactly() {
    use tabletop_models::{OnlineConfig, OnlineModel};
    let (dataset, shard) = framed(1000, 4);
    let shards = [shard];
    let data = FramedDataset {
        dataset: &dataset,
        shards: &shards,
    };
    let fresh = AffordanceModel::fresh(
        ModelKind::Cnn,
        dataset.grid,
        serde_json::to_value(network(&shards[0])).unwrap(),
        5,
    )
    .unwrap();
    let config = OnlineConfig {
        every: 4,
        steps: 2,
        learning_rate: 3e-3,
        ..OnlineConfig::default()
    };
    let mut online = OnlineModel::new(fresh, config, 9).unwrap();
    let feed = |online: &mut OnlineModel, rows: std::ops::Range<usize>| {
        for i in rows {
            let row = &dataset.rows[i];
            let held = dataset.grid.decode_fields(row.state).held;
            online
                .add(&data.seen(i).unwrap(), held, row.action.index(), row.failed)
                .unwrap();
        }
    };
    feed(&mut online, 0..500);
    let midway = online.to_bytes().unwrap();
    feed(&mut online, 500..800);
    assert_eq!(online.updates(), 200);
    assert!(
        !online.moments_hold_graphs(),
        "memory would grow with every update"
    );
    let mut restored = OnlineModel::from_bytes(&midway).unwrap();
    feed(&mut restored, 500..800);
    assert_eq!(restored.to_bytes().unwrap(), online.to_bytes().unwrap());
    // Judged on the rows it has not seen.
    let predicted = predict_rows(online.model(), &data).unwrap();
    let mut c = tabletop_models::Confusion::default();
    for (p, row) in predicted.iter().zip(&dataset.rows).skip(800) {
        c.add(*p, row.failed);
    }
    assert!(c.accuracy() > 0.85, "accuracy {:.3} ({c:?})", c.accuracy());
}

/// A model reads its cameras by name wherever they stand among a dataset's, and is refused a
/// dataset that keeps them at another size or without its images; one model trains on the
/// datasets of two tables and learns both.
#[test]
fn a_camera_model_reads_its_cameras_by_name_and_trains_across_tables() {
    let (dataset, shard) = framed(300, 6);
    let front_only = [shard.clone()];
    // The same rows with a camera of noise kept before `front`.
    let mut rng = Pcg64Mcg::seed_from_u64(7);
    let mut noise = shard.cameras[0].clone();
    noise.name = "noise".into();
    let mut both = shard.clone();
    both.cameras.insert(0, noise);
    let mut frames = tabletop_models::CameraFrames::default();
    for _ in 0..shard.rows * SIDE * SIDE {
        frames.depth.push(rng.random_range(0.0..1.0));
        frames.segmentation.push(rng.random_range(0..4));
    }
    both.frames.insert(0, frames);
    let both = [both];
    let fresh = AffordanceModel::fresh(
        ModelKind::Cnn,
        dataset.grid,
        serde_json::to_value(network(&shard)).unwrap(),
        3,
    )
    .unwrap();
    let rows: Vec<usize> = (0..dataset.rows.len()).collect();
    let p = |shards: &[FrameShard]| {
        let data = FramedDataset {
            dataset: &dataset,
            shards,
        };
        tabletop_models::frame_failure_probabilities(&fresh, &data, &rows).unwrap()
    };
    assert_eq!(
        p(&both),
        p(&front_only),
        "the model read another camera's frames"
    );

    let net = network(&shard);
    let refused = |shards: &[FrameShard]| {
        FramedDataset {
            dataset: &dataset,
            shards,
        }
        .cameras_read(&net)
        .unwrap_err()
    };
    let mut small = shard.clone();
    small.cameras[0].width = 12;
    small.cameras[0].height = 12;
    let e = refused(&[small]);
    assert!(
        e.contains("at 24×24 pixels") && e.contains("--camera-size 24"),
        "{e}"
    );
    let mut renamed = shard.clone();
    renamed.cameras[0].name = "side".into();
    let e = refused(&[renamed]);
    assert!(e.contains("`front`") && e.contains("it keeps side"), "{e}");
    let mut depth_only = shard.clone();
    depth_only.cameras[0].images = vec!["depth".into()];
    let e = refused(&[depth_only]);
    assert!(
        e.contains("segmentation images") && e.contains("--images"),
        "{e}"
    );

    let (square, square_shard) = framed_on(Grid::new(2, 2).unwrap(), 800, 8);
    let (line, line_shard) = framed(800, 9);
    let (square_shards, line_shards) = ([square_shard], [line_shard]);
    let data = [
        FramedDataset {
            dataset: &line,
            shards: &line_shards,
        },
        FramedDataset {
            dataset: &square,
            shards: &square_shards,
        },
    ];
    let model = train_cnn(
        &data,
        network(&line_shards[0]),
        &config(400),
        &mut |_, _| {},
    )
    .unwrap();
    let report: tabletop_models::TrainReport =
        serde_json::from_value(model.info.training.clone()).unwrap();
    assert_eq!(report.tables, ["3x1", "2x2"]);
    assert_eq!(report.rows, 1600);
    for d in &data {
        let score = score_rows(
            d.dataset,
            StateSplit::default(),
            &predict_rows(&model, d).unwrap(),
        );
        let c = score.held_out_states;
        assert!(c.accuracy() > 0.85, "{}: {c:?}", d.dataset.grid.width());
    }
}
