//! Affordances learned from what the arm sees and what breaks: a physical dataset's rows and
//! frames, the camera network trained and scored on them beside the rules, a run whose
//! affordances come from the cameras, and bad input.

mod common;

use std::path::Path;

use common::{ok, path, refused, temp};
use tabletop_grid::Env;
use tabletop_runs::physical_dataset::PhysicalDataset;
use tabletop_runs::sensing::Eyes;

fn collect(out: &str, scene: &str, seed: &str) -> String {
    ok(&[
        "dataset",
        "--backend",
        "physics",
        "--scene",
        scene,
        "--episodes",
        "8",
        "--max-steps",
        "15",
        "--cameras",
        "front,wrist",
        "--camera-size",
        "32",
        "--images",
        "rgb,depth,segmentation",
        "--seed",
        seed,
        "--out",
        out,
    ])
}

/// Asserts that file `name` under `dir` holds every one of `needles`.
fn file_holds(dir: &Path, name: &str, needles: &[&str]) {
    let text = std::fs::read_to_string(dir.join(name)).unwrap();
    for needle in needles {
        assert!(text.contains(needle), "`{needle}` not in {name}: {text}");
    }
}

/// After a reset and after each step the sensing environment renders its cameras; a step's
/// `before` frames are exactly those its action was chosen from.
#[test]
fn sensing_keeps_the_frames_an_action_was_chosen_from() {
    let scene = tabletop_runs::scene_file::load(Path::new("scenes/3x1-varied.toml")).unwrap();
    let renderer = scene.renderer(&scene.physics().unwrap()).unwrap();
    let eyes = Eyes::of(
        &renderer,
        &["front".to_string()],
        tabletop_camera::Images::ALL,
        Some(32),
    )
    .unwrap();
    let mut check = eyes.renderer.clone();
    let (mut env, sight) = tabletop_runs::AnyEnv::sensing(&scene, 20, Some(eyes)).unwrap();
    let start = env.reset(11);
    let seen = sight.lock().clone();
    assert_eq!(seen.state, Some(start));
    assert!(seen.draw.is_some());
    let world = env.physics().unwrap().world().unwrap();
    let now = check.render(world, 0, tabletop_camera::Images::ALL);
    assert_eq!(
        seen.frames[0], now,
        "the frames of the world after the reset"
    );
    let grid = *env.grid();
    let action = grid.actions()[3];
    let step = env.step(action);
    let after = sight.lock().clone();
    assert_eq!(
        after.before, seen.frames,
        "the frames the action was chosen from"
    );
    assert_eq!(after.serial, seen.serial + 1);
    if !step.terminated && !step.truncated {
        let world = env.physics().unwrap().world().unwrap();
        assert_eq!(
            after.frames[0],
            check.render(world, 0, tabletop_camera::Images::ALL)
        );
        assert_eq!(after.state, Some(step.observation));
    }
}

#[test]
fn a_physical_dataset_keeps_rows_frames_and_what_the_physics_decided() {
    let dir = temp();
    let out = path(dir.path(), "data");
    let text = collect(&out, "scenes/3x1-hard.toml", "4");
    assert!(text.contains("rows from 8 episodes"), "{text}");
    let data = PhysicalDataset::read(Path::new(&out)).unwrap();
    let (dataset, collection) = (&data.dataset, &data.collection);
    let rows = dataset.rows.len();
    assert!(rows > 8);
    assert_eq!(dataset.physical.len(), rows);
    let manifest: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.path().join("data/dataset.json")).unwrap())
            .unwrap();
    assert_eq!(manifest["rows"], rows as u64);
    assert_eq!(collection.cameras.len(), 2);
    assert_eq!(collection.segments[2], "cup");
    assert_eq!(data.shards.iter().map(|s| s.rows).sum::<usize>(), rows);
    let grid = dataset.grid;
    for (i, (row, physical)) in dataset.rows.iter().zip(&dataset.physical).enumerate() {
        let state = grid.decode(row.state).unwrap();
        assert_eq!(
            physical.rules_failed,
            !grid.safe_actions(&state).contains(row.action),
            "row {i}: the rules' label"
        );
        if !physical.reason.is_empty() {
            assert!(row.failed, "row {i}: a reason for a step that did not fail");
        }
        let (file, index) = physical.frame.clone().expect("every row has its frames");
        let shard = data
            .shards
            .iter()
            .find(|s| (s.first_row..s.first_row + s.rows as u64).contains(&(i as u64)))
            .unwrap();
        assert_eq!(
            shard.first_row + index as u64,
            i as u64,
            "row {i} in {file}"
        );
    }
    // The front camera sees the cup unless the arm holds it up out of view.
    let framed = tabletop_models::FramedDataset {
        dataset,
        shards: &data.shards,
    };
    let cup_seen = (0..rows)
        .filter(|&i| framed.seen(i).unwrap()[0].segmentation.contains(&2))
        .count();
    assert!(
        cup_seen * 2 > rows,
        "the cup in {cup_seen} of {rows} frames"
    );
    // A draw per episode: the same within one, another in the next.
    let index = std::fs::read_to_string(dir.path().join("data/index.csv")).unwrap();
    let draws: Vec<(String, String)> = index
        .lines()
        .skip(1)
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            (f[11].to_string(), f[16..28].join(","))
        })
        .collect();
    for pair in draws.windows(2) {
        assert_eq!(pair[0].0 == pair[1].0, pair[0].1 == pair[1].1, "{pair:?}");
    }
    // The same seed writes the same bytes.
    let again = path(dir.path(), "again");
    collect(&again, "scenes/3x1-hard.toml", "4");
    for name in ["index.csv", "dataset.json", "frames-000000.safetensors"] {
        assert!(
            std::fs::read(dir.path().join("data").join(name)).unwrap()
                == std::fs::read(dir.path().join("again").join(name)).unwrap(),
            "{name} differs"
        );
    }
}

#[test]
fn a_camera_model_trains_scores_beside_the_rules_and_drives_a_run() {
    let dir = temp();
    let data = path(dir.path(), "data");
    collect(&data, "scenes/3x1-varied.toml", "2");
    let cnn = path(dir.path(), "cnn.safetensors");
    let text = ok(&[
        "affordances",
        "train",
        "--model",
        "cnn",
        "--data",
        &data,
        "--steps",
        "20",
        "--cameras",
        "front",
        "--out",
        &cnn,
    ]);
    assert!(
        text.contains("held-out draws") && text.contains("the rules"),
        "{text}"
    );
    let per_row = path(dir.path(), "rows.csv");
    let json: serde_json::Value = serde_json::from_str(&ok(&[
        "affordances",
        "eval",
        "--model",
        &cnn,
        "--data",
        &data,
        "--json",
        "--rows",
        &per_row,
    ]))
    .unwrap();
    let sources: Vec<&str> = json["physical"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s["source"].as_str().unwrap())
        .collect();
    assert_eq!(sources, ["cnn model", "the rules"]);
    let rows = |s: &serde_json::Value| {
        ["held_out_states", "held_out_draws", "training"]
            .iter()
            .map(|k| s[k]["rows"].as_u64().unwrap())
            .sum::<u64>()
    };
    let index = std::fs::read_to_string(dir.path().join("data/index.csv")).unwrap();
    assert_eq!(rows(&json["physical"][0]), index.lines().count() as u64 - 1);
    // Row by row: one line per index line, whose verdicts count up to the JSON's confusions.
    let per_row = std::fs::read_to_string(&per_row).unwrap();
    let mut lines = per_row.lines();
    assert_eq!(
        lines.next().unwrap(),
        "row,episode,step,part,failed,rules_failed,probability,predicted_unsafe"
    );
    let lines: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(lines.len(), index.lines().count() - 1);
    for (part, json_part) in [
        ("training", &json["physical"][0]["training"]),
        ("held_out_states", &json["physical"][0]["held_out_states"]),
        ("held_out_draws", &json["physical"][0]["held_out_draws"]),
    ] {
        let count = |failed: &str, predicted: &str| {
            lines
                .iter()
                .filter(|f| f[3] == part && f[4] == failed && f[7] == predicted)
                .count() as u64
        };
        let confusion = &json_part["confusion"];
        assert_eq!(count("true", "true"), confusion["true_unsafe"], "{part}");
        assert_eq!(count("false", "true"), confusion["false_unsafe"], "{part}");
        assert_eq!(count("true", "false"), confusion["false_safe"], "{part}");
        assert_eq!(count("false", "false"), confusion["true_safe"], "{part}");
    }
    let threshold = json["threshold"].as_f64().unwrap() as f32;
    for f in &lines {
        let p: f32 = f[6].parse().unwrap();
        assert_eq!(p >= threshold, f[7] == "true", "{f:?}");
    }
    // The state model on the same physical labels.
    let mlp = path(dir.path(), "mlp.safetensors");
    ok(&[
        "affordances",
        "train",
        "--model",
        "mlp",
        "--data",
        &data,
        "--steps",
        "50",
        "--out",
        &mlp,
    ]);
    let json: serde_json::Value = serde_json::from_str(&ok(&[
        "affordances",
        "eval",
        "--model",
        &mlp,
        "--data",
        &data,
        "--json",
    ]))
    .unwrap();
    assert_eq!(json["physical"][0]["source"], "mlp model");
    // A run whose affordances come from the cameras, with the best method; its policy played.
    let run = path(dir.path(), "run");
    let model = format!("model:{cnn}");
    let text = ok(&[
        "train",
        "--backend",
        "physics",
        "--scene",
        "scenes/3x1-varied.toml",
        "--affordances",
        &model,
        "--best",
        "--episodes",
        "4",
        "--eval-episodes",
        "1",
        "--out",
        &run,
    ]);
    assert!(text.contains("trained 4 episodes"), "{text}");
    let config = std::fs::read_to_string(dir.path().join("run/config.toml")).unwrap();
    assert!(config.contains("kind = \"cnn\""), "{config}");
    // The same model learning on from the run's own outcomes, at its default cadence and at
    // another; a fresh one too; a state model cannot.
    for (source, out, every) in [
        (format!("online:{cnn}"), "online", None),
        (format!("online:{cnn}"), "every", Some("5")),
        ("online".to_string(), "fresh", None),
    ] {
        let cadence = every.map_or(vec![], |n| vec!["--online-every", n]);
        let text = ok(&[
            &[
                "train",
                "--backend",
                "physics",
                "--scene",
                "scenes/3x1-varied.toml",
                "--affordances",
                &source,
                "--episodes",
                "3",
                "--max-steps",
                "30",
                "--eval-episodes",
                "1",
                "--out",
                &path(dir.path(), out),
            ][..],
            &cadence,
        ]
        .concat());
        assert!(text.contains("trained 3 episodes"), "{text}");
    }
    // A trained model is fine-tuned at a tenth of the rate a fresh one learns at (the learner's
    // state, saved with the run, keeps its settings as JSON).
    let saved = |out: &str| std::fs::read(dir.path().join(out).join("affordances.bin")).unwrap();
    let fine_tuned = |bytes: &[u8]| {
        let rate = br#"learning_rate\":0.0001,\""#;
        bytes.windows(rate.len()).any(|w| w == rate)
    };
    assert!(fine_tuned(&saved("online")));
    assert!(!fine_tuned(&saved("fresh")));
    // `--online-every` sets the updates' cadence, recorded with the run (its label says so).
    let every = |bytes: &[u8], n: &str| {
        let setting = format!(r#"every\":{n},"#);
        bytes
            .windows(setting.len())
            .any(|w| w == setting.as_bytes())
    };
    assert!(every(&saved("online"), "16") && every(&saved("every"), "5"));
    file_holds(dir.path(), "every/config.toml", &["online_every = 5"]);
    file_holds(dir.path(), "every/summary.json", &["online cnn every 5"]);
    // A physics run on 3x1 that is refused before it starts, and why.
    let refused_run = |affordances: &str, extra: &[&str], why: &str| {
        let out = path(dir.path(), "refused");
        let run = [
            "train",
            "--backend",
            "physics",
            "--scene",
            "scenes/3x1.toml",
            "--affordances",
            affordances,
            "--episodes",
            "2",
            "--out",
            &out,
        ];
        refused(&[&run[..], extra].concat(), why);
    };
    refused_run(
        &format!("model:{cnn}"),
        &["--online-every", "5"],
        "--online-every 5 is the cadence of an online learner",
    );
    // `eval` plays the shield the run's own evaluation kept to: what the model had learned.
    assert!(dir.path().join("online/affordances.bin").exists());
    let summary: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(dir.path().join("online/summary.json")).unwrap(),
    )
    .unwrap();
    let played: serde_json::Value = serde_json::from_str(&ok(&[
        "eval",
        "--policy",
        &path(dir.path(), "online/q.bin"),
        "--backend",
        "physics",
        "--episodes",
        "1",
        "--json",
    ]))
    .unwrap();
    assert_eq!(
        played["per_episode"][0],
        summary["evaluation"]["returns"]["mean"]
    );
    file_holds(
        dir.path(),
        "fresh/config.toml",
        &["online = true", "path = \"\""],
    );
    refused_run(
        &format!("online:{mlp}"),
        &[],
        "only a camera model (cnn) learns online",
    );
    let q = path(dir.path(), "run/q.bin");
    ok(&[
        "eval",
        "--policy",
        &q,
        "--backend",
        "physics",
        "--episodes",
        "1",
    ]);
    refused(&["eval", "--policy", &q], "needs --backend physics");
    refused(
        &[
            "train",
            "--scene",
            "scenes/3x1.toml",
            "--affordances",
            &model,
            "--episodes",
            "2",
            "--out",
            &path(dir.path(), "grid"),
        ],
        "needs --backend physics",
    );
}

#[test]
fn bad_sensing_and_camera_model_input_is_refused_with_what_is_accepted() {
    let dir = temp();
    let out = path(dir.path(), "d");
    let base = [
        "dataset",
        "--scene",
        "scenes/3x1.toml",
        "--episodes",
        "2",
        "--out",
    ];
    refused(
        &[&base[..], &[&out, "--cameras", "front"]].concat(),
        "needs --backend physics",
    );
    let physics = [&base[..], &[&out, "--backend", "physics"]].concat();
    refused(&[&physics[..], &["--cameras", "nope"]].concat(), "front");
    refused(
        &[&physics[..], &["--cameras", "front", "--images", "x"]].concat(),
        "rgb, depth",
    );
    // A depth-only dataset: a cnn on its RGB is refused, and so is a cnn on a CSV.
    ok(&[
        &physics[..],
        &[
            "--cameras",
            "front",
            "--camera-size",
            "24",
            "--images",
            "depth",
        ],
    ]
    .concat());
    let model = path(dir.path(), "m.safetensors");
    refused(
        &[
            "affordances",
            "train",
            "--model",
            "cnn",
            "--data",
            &out,
            "--inputs",
            "rgb",
            "--out",
            &model,
        ],
        "no rgb images",
    );
    // A model of its depth drives a run on another table, and bench measures its cost; a scene
    // whose `front` has other optics, or a dataset of other image sizes, is refused with what
    // differs.
    let depth = path(dir.path(), "depth.safetensors");
    ok(&[
        "affordances",
        "train",
        "--model",
        "cnn",
        "--data",
        &out,
        "--inputs",
        "depth",
        "--steps",
        "2",
        "--out",
        &depth,
    ]);
    let learned = format!("model:{depth}");
    let run = |scene: &str, out: &str| {
        vec![
            "train".to_string(),
            "--backend".into(),
            "physics".into(),
            "--scene".into(),
            scene.into(),
            "--affordances".into(),
            learned.clone(),
            "--episodes".into(),
            "1".into(),
            "--max-steps".into(),
            "3".into(),
            "--eval-episodes".into(),
            "1".into(),
            "--out".into(),
            path(dir.path(), out),
        ]
    };
    let args = run("scenes/2x2.toml", "square");
    ok(&args.iter().map(String::as_str).collect::<Vec<_>>());
    let bench: serde_json::Value = serde_json::from_str(&ok(&[
        "bench",
        "affordances",
        "--model",
        &depth,
        "--seconds",
        "0.1",
        "--json",
    ]))
    .unwrap();
    let share = bench["inference_share"].as_f64().unwrap();
    assert!(share > 0.0 && share < 1.0, "{bench}");
    assert_eq!(bench["cameras"], serde_json::json!(["front"]));
    // One camera model as the best method's shield on two tables, in a report column.
    let report = path(dir.path(), "report");
    ok(&[
        "reproduce",
        "--backend",
        "physics",
        "--sizes",
        "3x1,2x2",
        "--seeds",
        "1",
        "--episodes",
        "2",
        "--max-steps",
        "4",
        "--eval-episodes",
        "1",
        "--learned",
        "none",
        "--camera-model",
        &depth,
        "--out",
        &report,
    ]);
    file_holds(
        dir.path(),
        "report/report.md",
        &["Camera affordances", "vote (cnn, adaptive) |"],
    );
    refused(
        &[
            "reproduce",
            "--sizes",
            "3x1",
            "--camera-model",
            &depth,
            "--out",
            &path(dir.path(), "grid-report"),
        ],
        "it needs --backend physics",
    );
    let narrow = path(dir.path(), "narrow.toml");
    std::fs::write(
        &narrow,
        std::fs::read_to_string("scenes/3x1.toml").unwrap()
            + "\n[[physics.camera]]\nname = \"front\"\nfov_degrees = 45\neye = [1.2, 0.0, 0.8]\ntarget = [0.45, 0.0, 0.0]\n",
    )
    .unwrap();
    let args = run(&narrow, "narrow");
    refused(
        &args.iter().map(String::as_str).collect::<Vec<_>>(),
        "was trained on camera `front` with 60° field of view",
    );
    let larger = path(dir.path(), "larger");
    ok(&[
        &base[..],
        &[
            &larger,
            "--backend",
            "physics",
            "--cameras",
            "front",
            "--camera-size",
            "32",
            "--images",
            "depth",
        ],
    ]
    .concat());
    refused(
        &["affordances", "eval", "--model", &depth, "--data", &larger],
        "at 24×24 pixels, but the dataset keeps it at 32×32",
    );
    let csv = path(dir.path(), "grid.csv");
    ok(&[
        "dataset",
        "--scene",
        "scenes/3x1.toml",
        "--episodes",
        "2",
        "--out",
        &csv,
    ]);
    refused(
        &[
            "affordances",
            "train",
            "--model",
            "cnn",
            "--data",
            &csv,
            "--out",
            &model,
        ],
        "not a physical dataset",
    );
    refused(&["dataset", "--resume", "--out", &out], "nothing to resume");
}
