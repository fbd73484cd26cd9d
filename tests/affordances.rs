//! `tabletop affordances`, learned models as an affordance source, and reproduce's learned
//! methods, end to end.

use std::path::Path;

mod common;
use common::{ok, path, refused, temp};

fn dataset(out: &str, scene: &str, episodes: &str) {
    ok(&[
        "dataset",
        "--scene",
        scene,
        "--episodes",
        episodes,
        "--out",
        out,
    ]);
}

#[test]
fn a_trained_model_is_evaluated_and_drives_sarsa() {
    let dir = temp();
    let data = path(dir.path(), "3x1.csv");
    dataset(&data, "scenes/3x1.toml", "1000");
    let model = path(dir.path(), "mlp.safetensors");
    let text = ok(&[
        "affordances",
        "train",
        "--model",
        "mlp",
        "--data",
        &data,
        "--out",
        &model,
        "--steps",
        "600",
    ]);
    assert!(
        text.contains("trained mlp") && text.contains("held-out states: accuracy"),
        "{text}"
    );
    assert!(Path::new(&model).is_file() && dir.path().join("mlp.loss.png").is_file());
    let json = ok(&[
        "affordances",
        "eval",
        "--model",
        &model,
        "--data",
        &data,
        "--json",
    ]);
    let v: serde_json::Value = serde_json::from_str(&json).unwrap();
    assert_eq!(v["kind"], "mlp");
    assert_eq!(v["rows"][0]["name"], "held-out states (dataset)");
    assert!(v["rows"][0]["accuracy"].as_f64().unwrap() >= 0.9, "{json}");
    assert!(v["rows"][0]["recall"].as_f64().unwrap() >= 0.95, "{json}");
    let table = ok(&["affordances", "eval", "--model", &model, "--data", &data]);
    assert!(table.contains("| held-out states (dataset) |"), "{table}");

    // The model as SARSA's affordance source; eval reloads it from the run's config.
    let run = path(dir.path(), "run");
    let affordances = format!("model:{model}");
    let text = ok(&[
        "train",
        "--scene",
        "scenes/3x1.toml",
        "--affordances",
        &affordances,
        "--mode",
        "shield",
        "--episodes",
        "300",
        "--out",
        &run,
    ]);
    assert!(text.contains("trained 300 episodes"), "{text}");
    let summary = std::fs::read_to_string(Path::new(&run).join("summary.json")).unwrap();
    assert!(summary.contains("\"mlp (shield)\""), "{summary}");
    let config = std::fs::read_to_string(Path::new(&run).join("config.toml")).unwrap();
    assert!(config.contains("source = \"model\""), "{config}");
    let q = Path::new(&run).join("q.bin").display().to_string();
    let text = ok(&["eval", "--policy", &q]);
    assert!(text.contains("mlp (shield)"), "{text}");

    // Caution: the model's answers tabulated at the probability given, not at its threshold.
    let cautious = |caution: f64| {
        let mut options = tabletop_runs::MethodOptions {
            affordances: affordances.clone(),
            best: true,
            caution,
            ..Default::default()
        }
        .method()
        .unwrap();
        let grid = tabletop_grid::Grid::new(3, 1).unwrap();
        tabletop_runs::config::load_affordances(&mut options, grid).unwrap();
        match options.affordances {
            tabletop_learn::AffordanceSpec::Model { table, .. } => table.unwrap(),
            other => panic!("{other:?}"),
        }
    };
    let mut at = tabletop_runs::model_file::read_model(Path::new(&model)).unwrap();
    at.info.threshold = 0.05;
    let expected = at.tabulate().unwrap();
    let grid = tabletop_grid::Grid::new(3, 1).unwrap();
    let (careful, trusting) = (cautious(0.05), cautious(0.0));
    let mut flagged = [0usize; 2];
    for state in grid.reachable_states().map(|s| grid.encode(&s)) {
        use tabletop_grid::Affordances;
        assert_eq!(careful.get(state), expected.clone().afforded(state));
        flagged[0] += grid.actions().len() - careful.get(state).len();
        flagged[1] += grid.actions().len() - trusting.get(state).len();
    }
    assert!(
        flagged[0] >= flagged[1],
        "a lower threshold flags no fewer pairs: {flagged:?}"
    );
    let run = path(dir.path(), "cautious");
    let text = ok(&[
        "train",
        "--scene",
        "scenes/3x1.toml",
        "--affordances",
        &affordances,
        "--best",
        "--caution",
        "0.05",
        "--failures-by-objects",
        "--episodes",
        "200",
        "--out",
        &run,
    ]);
    assert!(text.contains("trained 200 episodes"), "{text}");
    let summary = std::fs::read_to_string(Path::new(&run).join("summary.json")).unwrap();
    assert!(
        summary.contains("vote + caution 0.05 + failures by objects (mlp, adaptive)"),
        "{summary}"
    );
    let config = std::fs::read_to_string(Path::new(&run).join("config.toml")).unwrap();
    assert!(
        config.contains("caution = 0.05") && config.contains("failures_by_objects = true"),
        "{config}"
    );

    // A transformer, small enough for a test.
    let small = path(dir.path(), "t.safetensors");
    let text = ok(&[
        "affordances",
        "train",
        "--model",
        "transformer",
        "--data",
        &data,
        "--out",
        &small,
        "--steps",
        "5",
        "--layers",
        "2",
        "--width",
        "16",
        "--heads",
        "2",
        "--context",
        "8",
    ]);
    assert!(text.contains("trained transformer"), "{text}");

    // Bad input: one error line each, nothing overwritten.
    let before = std::fs::read(&model).unwrap();
    refused(
        &[
            "affordances",
            "train",
            "--model",
            "mlp",
            "--data",
            &data,
            "--out",
            &model,
        ],
        "exists",
    );
    let fresh = path(dir.path(), "x");
    for (flags, needle) in [
        (
            &["--model", "gru"][..],
            "expected one of mlp, transformer, cnn",
        ),
        (
            &["--model", "mlp", "--recall", "0.99"][..],
            "--recall chooses a camera model's threshold",
        ),
        (
            &["--model", "cnn", "--recall-on", "training"][..],
            "--recall <RECALL>",
        ),
        (
            &["--model", "cnn", "--recall", "1", "--recall-on", "all"][..],
            "expected one of fold, training",
        ),
    ] {
        let mut args = vec!["affordances", "train", "--data", &data, "--out", &fresh];
        args.extend(flags);
        refused(&args, needle);
    }
    refused(
        &[
            "affordances",
            "train",
            "--model",
            "transformer",
            "--data",
            &data,
            "--out",
            &path(dir.path(), "x"),
            "--heads",
            "5",
        ],
        "not a multiple of heads",
    );
    let broken = path(dir.path(), "broken.csv");
    std::fs::write(&broken, "state,action,next_state\n1,2,3\n").unwrap();
    refused(
        &[
            "affordances",
            "train",
            "--model",
            "mlp",
            "--data",
            &broken,
            "--out",
            &model,
            "--force",
        ],
        "column `failed`: the column is missing",
    );
    assert_eq!(std::fs::read(&model).unwrap(), before);
    refused(
        &["affordances", "eval", "--model", &q, "--data", &data],
        "not a tabletop affordance model",
    );
    let data_2x2 = path(dir.path(), "2x2.csv");
    dataset(&data_2x2, "scenes/2x2.toml", "20");
    refused(
        &[
            "affordances",
            "eval",
            "--model",
            &model,
            "--data",
            &data_2x2,
        ],
        "is for a 3x1 table",
    );
    refused(
        &[
            "train",
            "--scene",
            "scenes/2x2.toml",
            "--affordances",
            &affordances,
            "--out",
            &path(dir.path(), "r2"),
        ],
        "is for a 3x1 table",
    );
    refused(
        &[
            "train",
            "--scene",
            "scenes/3x1.toml",
            "--affordances",
            "model:",
            "--out",
            &path(dir.path(), "r3"),
        ],
        "model:FILE",
    );
}

#[test]
fn reproduce_compares_learned_models_with_the_oracle() {
    let dir = temp();
    let out = path(dir.path(), "paper");
    let args = [
        "reproduce",
        "--out",
        &out,
        "--sizes",
        "3x1,2x2",
        "--seeds",
        "2",
        "--episodes",
        "150",
        "--learned",
        "mlp",
        "--learned-sizes",
        "3x1",
        "--model-steps",
        "300",
    ];
    let text = ok(&args);
    // The paper's three, the MLP's two, and the best method on the oracle and on the MLP.
    assert!(text.contains("up to 7 methods"), "{text}");
    let report = std::fs::read_to_string(Path::new(&out).join("report.md")).unwrap();
    assert!(report.contains("## Learned affordances"), "{report}");
    assert!(report.contains("mlp (explore)") && report.contains("mlp (shield)"));
    assert!(report.contains("| guided + sweeping 50 + vote (oracle, adaptive) |"));
    assert!(report.contains("| guided + sweeping 50 + vote (mlp, adaptive) |"));
    assert!(report.contains("## Why each method does what it does"));
    assert!(report.contains("seeds solved"));
    // The MLP only on 3x1, so the best method on the MLP only there.
    let row_2x2 = report.lines().find(|l| l.starts_with("| 2x2 | -")).unwrap();
    assert_eq!(row_2x2.matches("| – ").count(), 3, "{row_2x2}");
    for figure in ["figure_3x1.png", "figure_3x1_learned.png", "figure_2x2.png"] {
        assert!(Path::new(&out).join(figure).is_file(), "{figure}");
    }
    assert!(!Path::new(&out).join("figure_2x2_learned.png").exists());
    assert!(Path::new(&out).join("models/3x1-mlp.safetensors").is_file());
    assert!(Path::new(&out).join("models/3x1.csv").is_file());
    // Again with --force: the model is read back, and the report is the same.
    let mut again = args.to_vec();
    again.push("--force");
    ok(&again);
    assert_eq!(
        std::fs::read_to_string(Path::new(&out).join("report.md")).unwrap(),
        report
    );
    refused(
        &[
            "reproduce",
            "--out",
            &path(dir.path(), "p2"),
            "--learned",
            "cnn",
        ],
        "--learned `cnn`",
    );
}
