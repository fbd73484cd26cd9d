//! The `tabletop` command line, end to end.

use std::path::{Path, PathBuf};
use std::process::Command;

mod common;
use common::{ok, path, refused, tabletop, temp};

fn train(out: &str, seed: &str, extra: &[&str]) -> String {
    let mut args = vec![
        "train",
        "--scene",
        "scenes/3x1.toml",
        "--affordances",
        "oracle",
        "--episodes",
        "300",
        "--seed",
        seed,
        "--out",
        out,
    ];
    args.extend_from_slice(extra);
    ok(&args)
}

#[test]
fn states_prints_table_iii() {
    let text = ok(&["states"]);
    for row in [
        "| 3x1 | 1,536 | 7,680 |",
        "| 4x1 | 3,072 | 15,360 |",
        "| 5x1 | 49,152 | 245,760 |",
        "| 6x1 | 98,304 | 491,520 |",
        "| 7x1 | 196,608 | 983,040 |",
        "| 2x2 | 3,072 | 21,504 |",
        "| 3x2 | 98,304 | 688,128 |",
    ] {
        assert!(text.contains(row), "{row} missing from\n{text}");
    }
    let json: serde_json::Value =
        serde_json::from_str(&ok(&["states", "--json", "--sizes", "4x4"])).unwrap();
    assert_eq!(json[0]["states"], 805_306_368u64);
    refused(&["states", "--sizes", "0x3"], "width = 0");
}

#[test]
fn train_writes_a_complete_run_and_eval_replays_it() {
    let dir = temp();
    let out = path(dir.path(), "run");
    let text = train(&out, "7", &[]);
    assert!(text.contains("trained 300 episodes"), "{text}");
    for file in [
        "config.toml",
        "episodes.csv",
        "summary.json",
        "q.bin",
        "curve.png",
    ] {
        assert!(Path::new(&out).join(file).is_file(), "{file}");
    }
    let csv = std::fs::read_to_string(Path::new(&out).join("episodes.csv")).unwrap();
    assert_eq!(
        csv.lines().next(),
        Some("episode,return,steps,outcome,explorations,restricted")
    );
    assert_eq!(csv.lines().count(), 301);
    let summary: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(Path::new(&out).join("summary.json")).unwrap(),
    )
    .unwrap();
    assert_eq!(summary["training"]["episodes"], 300);
    assert_eq!(summary["method"], "affordances (explore)");
    let png = std::fs::read(Path::new(&out).join("curve.png")).unwrap();
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");

    let q = Path::new(&out).join("q.bin").display().to_string();
    let json: serde_json::Value =
        serde_json::from_str(&ok(&["eval", "--policy", &q, "--json"])).unwrap();
    assert_eq!(json["episodes"], 10);
    assert_eq!(
        json["returns"]["mean"],
        summary["evaluation"]["returns"]["mean"]
    );
    let text = ok(&[
        "eval",
        "--policy",
        &q,
        "--scene",
        "scenes/3x1.toml",
        "--episodes",
        "3",
    ]);
    assert!(text.contains("3 greedy episodes"), "{text}");
}

#[test]
fn same_seed_gives_byte_identical_outputs() {
    let dir = temp();
    let (a, b, c) = (
        path(dir.path(), "a"),
        path(dir.path(), "b"),
        path(dir.path(), "c"),
    );
    train(&a, "7", &[]);
    train(&b, "7", &[]);
    train(&c, "8", &[]);
    let read = |run: &str, file: &str| std::fs::read(Path::new(run).join(file)).unwrap();
    for file in ["episodes.csv", "summary.json", "q.bin", "config.toml"] {
        assert_eq!(read(&a, file), read(&b, file), "{file}");
    }
    assert_ne!(read(&a, "episodes.csv"), read(&c, "episodes.csv"));
}

#[test]
fn a_finished_run_is_never_replaced_by_accident() {
    let dir = temp();
    let out = path(dir.path(), "run");
    train(&out, "7", &[]);
    let before = std::fs::read(Path::new(&out).join("episodes.csv")).unwrap();
    refused(
        &[
            "train",
            "--scene",
            "scenes/3x1.toml",
            "--seed",
            "9",
            "--out",
            &out,
        ],
        "already holds a run",
    );
    assert_eq!(
        std::fs::read(Path::new(&out).join("episodes.csv")).unwrap(),
        before
    );
    // A failed run with --force leaves the old run as it was, too.
    refused(
        &[
            "train",
            "--scene",
            "scenes/3x1.toml",
            "--alpha",
            "2",
            "--force",
            "--out",
            &out,
        ],
        "alpha",
    );
    assert_eq!(
        std::fs::read(Path::new(&out).join("episodes.csv")).unwrap(),
        before
    );
    train(&out, "9", &["--force"]);
    assert_ne!(
        std::fs::read(Path::new(&out).join("episodes.csv")).unwrap(),
        before
    );
}

#[test]
fn bad_input_gets_one_clear_error_and_writes_nothing() {
    let dir = temp();
    let out = path(dir.path(), "never");
    let scene = |name: &str, text: &str| {
        let p = dir.path().join(name);
        std::fs::write(&p, text).unwrap();
        p.display().to_string()
    };
    let zero = scene("zero.toml", "[table]\nwidth = 0\nheight = 1\n");
    let big = scene("big.toml", "[table]\nwidth = 3\nheight = 40\n");
    let unknown = scene(
        "unknown.toml",
        "[table]\nwidth = 3\nheight = 1\ncolour = \"red\"\n",
    );
    let malformed = scene("malformed.toml", "[table\nwidth = 3\n");
    let same_cell = scene(
        "same.toml",
        "[table]\nwidth = 3\nheight = 1\n[start]\ncup = 0\n",
    );
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (vec!["--scene", &zero], "table.width = 0"),
        (vec!["--scene", &big], "table.height = 40"),
        (vec!["--scene", &unknown], "unknown field `colour`"),
        (vec!["--scene", &malformed], "malformed.toml, line 1"),
        (vec!["--scene", &same_cell], "start.cup"),
        (vec!["--scene", "scenes/none.toml"], "scenes/none.toml"),
        (
            vec![
                "--scene",
                "scenes/3x1.toml",
                "--affordances",
                "oracle",
                "--accuracy",
                "1.5",
            ],
            "--accuracy 1.5",
        ),
        (
            vec!["--scene", "scenes/3x1.toml", "--accuracy", "-0.1"],
            "[0, 1]",
        ),
        (
            vec!["--scene", "scenes/3x1.toml", "--mode", "sometimes"],
            "expected explore, shield or adaptive",
        ),
        (
            vec!["--scene", "scenes/3x1.toml", "--lambda", "1.5"],
            "--lambda 1.5 is out of range: expected a number in [0, 1]",
        ),
        (
            vec!["--scene", "scenes/3x1.toml", "--planning", "-3"],
            "expected a whole number of backups ≥ 0",
        ),
        (
            vec![
                "--scene",
                "scenes/3x1.toml",
                "--best",
                "--affordances",
                "oracle",
                "--settle",
                "-1",
            ],
            "--settle -1 is out of range: expected a number of episodes ≥ 0",
        ),
        (
            vec!["--scene", "scenes/3x1.toml", "--settle", "10"],
            "it needs exploration = guided",
        ),
        (
            vec![
                "--scene",
                "scenes/3x1.toml",
                "--best",
                "--affordances",
                "oracle",
                "--caution",
                "1.5",
            ],
            "--caution 1.5 is out of range: expected a failure probability in (0, 1) (0: off)",
        ),
        (
            vec![
                "--scene",
                "scenes/3x1.toml",
                "--best",
                "--affordances",
                "oracle",
                "--caution",
                "0.05",
            ],
            "caution sets how sure a learned model must be: it needs affordances = model:FILE",
        ),
        (
            vec![
                "--scene",
                "scenes/3x1.toml",
                "--affordances",
                "oracle",
                "--mode",
                "shield",
                "--failures-by-objects",
            ],
            "failures_by_objects is what the adaptive shield remembers of a failure: it needs mode = adaptive",
        ),
        (
            vec![
                "--scene",
                "scenes/3x1.toml",
                "--exploration",
                "frontier",
                "--objects-model",
            ],
            "objects_model estimates the steps to the goal for the guided search: it needs exploration = guided",
        ),
        (
            vec!["--scene", "scenes/3x1.toml", "--exploration", "curious"],
            "expected epsilon-greedy, frontier or guided",
        ),
        (
            vec![
                "--scene",
                "scenes/3x1.toml",
                "--affordances",
                "oracle",
                "--mode",
                "adaptive",
            ],
            "it needs the frontier or the guided exploration",
        ),
        (
            vec!["--scene", "scenes/3x1.toml", "--best"],
            "but affordances = none",
        ),
        (
            vec!["--scene", "scenes/3x1.toml", "--best", "--mode", "shield"],
            "cannot be used with",
        ),
        (
            vec!["--scene", "scenes/3x1.toml", "--affordances", "psychic"],
            "expected none, oracle or model:FILE",
        ),
        (
            vec!["--scene", "scenes/3x1.toml", "--oracle-noise", "loud"],
            "expected fixed or per-query",
        ),
        (
            vec!["--scene", "scenes/3x1.toml", "--episodes", "0"],
            "--episodes",
        ),
        (
            vec!["--scene", "scenes/3x1.toml", "--epsilon", "2"],
            "epsilon",
        ),
    ];
    for (args, needle) in cases {
        let mut full = vec!["train"];
        full.extend(args);
        full.extend(["--out", out.as_str()]);
        refused(&full, needle);
        assert!(!Path::new(&out).exists(), "{full:?} created {out}");
    }
}

#[test]
fn eval_refuses_checkpoints_of_another_size_or_corrupt_ones() {
    let dir = temp();
    let out = path(dir.path(), "run");
    train(&out, "7", &[]);
    let q = Path::new(&out).join("q.bin");
    let qs = q.display().to_string();
    refused(
        &["eval", "--policy", &qs, "--scene", "scenes/2x2.toml"],
        "is for a 3x1 table",
    );
    let mut bytes = std::fs::read(&q).unwrap();
    bytes[200] ^= 0x40;
    let corrupt = dir.path().join("corrupt.bin");
    std::fs::write(&corrupt, &bytes).unwrap();
    let cs = corrupt.display().to_string();
    refused(
        &["eval", "--policy", &cs, "--scene", "scenes/3x1.toml"],
        "corrupt",
    );
    let short = dir.path().join("short.bin");
    std::fs::write(&short, &bytes[..bytes.len() - 100]).unwrap();
    let ss = short.display().to_string();
    refused(
        &["eval", "--policy", &ss, "--scene", "scenes/3x1.toml"],
        "truncated",
    );
    let csv = Path::new(&out).join("episodes.csv").display().to_string();
    refused(
        &["eval", "--policy", &csv, "--scene", "scenes/3x1.toml"],
        "not a tabletop Q-table checkpoint",
    );
    refused(&["eval", "--policy", &cs], "corrupt");
}

#[test]
fn dataset_writes_one_row_per_step() {
    let dir = temp();
    let out = path(dir.path(), "data.csv");
    let text = ok(&[
        "dataset",
        "--scene",
        "scenes/2x2.toml",
        "--episodes",
        "40",
        "--out",
        &out,
    ]);
    assert!(text.contains("rows from 40 episodes"), "{text}");
    let csv = std::fs::read_to_string(&out).unwrap();
    let mut lines = csv.lines();
    assert_eq!(
        lines.next(),
        Some(
            "state,action,failed,next_state,arm,cup,sponge,held,dirty,action_name,effect,episode,step,table"
        )
    );
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    let failed: Vec<_> = rows.iter().filter(|r| r[2] == "1").collect();
    assert!(!failed.is_empty());
    for r in &failed {
        assert_eq!(r[0], r[3], "a failed step leaves the state as it was");
        assert!(r[10].starts_with("failed:"));
    }
    assert!(rows.iter().all(|r| r[8].len() == 4 && !r[7].is_empty()));
    // Episodes are numbered in order and each starts at step 0.
    assert_eq!(rows[0][11..], ["0", "0", "2x2"]);
    assert_eq!(rows.last().unwrap()[11], "39");
    refused(
        &["dataset", "--scene", "scenes/2x2.toml", "--out", &out],
        "exists",
    );
}

#[test]
fn reproduce_writes_a_deterministic_report() {
    let dir = temp();
    let (a, b) = (path(dir.path(), "a"), path(dir.path(), "b"));
    let args = |out: &str| {
        vec![
            "reproduce".to_string(),
            "--out".into(),
            out.into(),
            "--seeds".into(),
            "2".into(),
            "--episodes".into(),
            "60".into(),
            "--sizes".into(),
            "3x1,2x2".into(),
            // The learned methods have their own test (tests/affordances.rs).
            "--learned".into(),
            "none".into(),
        ]
    };
    let run = |out: &str| {
        let a: Vec<String> = args(out);
        ok(&a.iter().map(String::as_str).collect::<Vec<_>>())
    };
    let text = run(&a);
    assert!(
        text.contains("16 runs (2 sizes × up to 4 methods × 2 seeds)"),
        "{text}"
    );
    run(&b);
    let read = |run: &str, file: &str| std::fs::read(PathBuf::from(run).join(file)).unwrap();
    for file in ["report.md", "report.json"] {
        assert_eq!(read(&a, file), read(&b, file), "{file}");
    }
    let md = String::from_utf8(read(&a, "report.md")).unwrap();
    for needle in [
        "## Table III",
        "| 3x1 | 1,536 | 7,680 |",
        "0.57 ± 0.69",
        "figure_2x2.png",
        "affordances (shield)",
        "guided + sweeping 50 + vote (oracle, adaptive)",
    ] {
        assert!(md.contains(needle), "{needle}");
    }
    for size in ["3x1", "2x2"] {
        assert_eq!(&read(&a, &format!("figure_{size}.png"))[..4], b"\x89PNG");
    }
    let json: serde_json::Value = serde_json::from_slice(&read(&a, "report.json")).unwrap();
    assert_eq!(
        json["sizes"][0]["methods"][0]["curve_mean"]
            .as_array()
            .unwrap()
            .len(),
        60
    );
    refused(
        &["reproduce", "--out", &a, "--sizes", "3x1"],
        "already holds a run",
    );
    refused(
        &[
            "reproduce",
            "--out",
            &path(dir.path(), "c"),
            "--sizes",
            "9x9",
        ],
        "unknown table size `9x9`",
    );
}

#[test]
fn reproduce_goes_beyond_the_paper_sizes() {
    let dir = temp();
    let out = path(dir.path(), "large");
    let text = ok(&[
        "reproduce",
        "--out",
        &out,
        "--sizes",
        "3x3,4x4",
        "--seeds",
        "1",
        "--episodes",
        "30",
        "--learned",
        "none",
    ]);
    assert!(text.contains("| 4x4 |"), "{text}");
    let md = std::fs::read_to_string(Path::new(&out).join("report.md")).unwrap();
    assert!(md.contains("| 3x3 | 6,291,456 |"), "{md}");
}

#[test]
fn bench_reports_steps_per_second() {
    let json: serde_json::Value =
        serde_json::from_str(&ok(&["bench", "--json", "--seconds", "0.05"])).unwrap();
    let cases = json["cases"].as_array().unwrap();
    // The paper's three methods and the best on 3x1 and 6x1, then each exploration and
    // technique on 6x1.
    assert_eq!(cases.len(), 13);
    assert!(
        cases
            .iter()
            .any(|c| c["method"] == "guided + sweeping 50 + vote (oracle, adaptive)")
    );
    for case in cases {
        assert!(case["steps_per_second"].as_f64().unwrap() > 0.0);
        assert!(case["steps"].as_u64().unwrap() > 0);
    }
    assert_eq!(json["threads"], 1);
}

#[test]
fn bench_physics_reports_steps_per_second_at_rest_and_moving() {
    let json: serde_json::Value =
        serde_json::from_str(&ok(&["bench", "physics", "--json", "--seconds", "0.05"])).unwrap();
    let cases = json["cases"].as_array().unwrap();
    let names: Vec<_> = cases.iter().map(|c| c["case"].as_str().unwrap()).collect();
    assert_eq!(names, ["at rest", "arm moving"]);
    assert!(
        cases
            .iter()
            .all(|c| c["steps_per_second"].as_f64().unwrap() > 0.0)
    );
}

#[test]
fn bad_physics_in_a_scene_is_refused_naming_the_file_and_the_field() {
    let dir = temp();
    let scene = |name: &str, physics: &str| {
        let p = dir.path().join(name);
        std::fs::write(&p, format!("[table]\nwidth = 3\nheight = 1\n{physics}")).unwrap();
        p.display().to_string()
    };
    let cases = [
        (
            scene(
                "missing.toml",
                "[physics.arm]\nurdf = \"no_such_arm.urdf\"\n",
            ),
            "physics.arm.urdf",
        ),
        (
            scene("tool.toml", "[physics.arm]\ntool_link = \"gripper\"\n"),
            "no link `gripper` (physics.arm.tool_link)",
        ),
        (
            scene("far.toml", "[physics.table]\ngrid_center = [1.5, 0.0]\n"),
            // The error names a centre found by search from which every cell is reachable.
            "physics.table.grid_center = [0.775, 0.000] reaches every cell",
        ),
        (
            scene("unknown.toml", "[physics.cup]\ncolour = \"red\"\n"),
            "unknown field `colour`",
        ),
        (
            scene("range.toml", "[physics]\ntime_step = -1.0\n"),
            "physics.time_step",
        ),
        (
            scene("long_step.toml", "[physics]\ntime_step = 10.0\n"),
            "physics.time_step = 10: expected seconds in [1e-4, 0.05]",
        ),
        (
            scene("heavy.toml", "[physics.cup]\nmass = 1e9\n"),
            "physics.cup.mass = 1000000000: expected kg in [1e-3, 100]",
        ),
        (
            scene("robot.toml", "[robot]\nhover_height = 0\n"),
            "robot.hover_height",
        ),
        (
            scene("coriolis.toml", "[physics]\ncoriolis = \"implicit\"\n"),
            "unknown variant `implicit`, expected `semi-implicit` or `explicit`",
        ),
    ];
    for (path, needle) in &cases {
        refused(
            &["bench", "physics", "--scene", path, "--seconds", "0.01"],
            needle,
        );
        let out = tabletop(&["bench", "physics", "--scene", path, "--seconds", "0.01"]);
        assert!(
            String::from_utf8_lossy(&out.stderr).contains(path.as_str()),
            "{path}"
        );
    }
}

#[test]
fn check_compares_physics_with_the_rules_action_by_action() {
    let json: serde_json::Value = serde_json::from_str(&ok(&[
        "check",
        "--scene",
        "scenes/3x1.toml",
        "--samples",
        "12",
        "--seed",
        "3",
        "--json",
    ]))
    .unwrap();
    assert_eq!(json["states"], 12);
    let total = &json["agreement"]["total"];
    assert_eq!(total["trials"], 60);
    assert_eq!(total["agree"], 60, "{}", json["disagreements"]);
    assert_eq!(json["agreement"]["by_action"].as_object().unwrap().len(), 5);
    let text = ok(&["check", "--scene", "scenes/3x1.toml", "--samples", "4"]);
    assert!(
        text.contains("| pick_up |") && text.contains("| outcome (by the rules) |"),
        "{text}"
    );
}

#[test]
fn bench_primitives_reports_actions_per_second() {
    let json: serde_json::Value =
        serde_json::from_str(&ok(&["bench", "primitives", "--json", "--seconds", "0.2"])).unwrap();
    assert!(json["actions"].as_u64().unwrap() > 0);
    assert!(json["actions_per_second"].as_f64().unwrap() > 0.0);
    assert!(!json["per_action"].as_array().unwrap().is_empty());
}

fn physics_train(out: &str, extra: &[&str]) -> Vec<String> {
    let mut args: Vec<String> = [
        "train",
        "--backend",
        "physics",
        "--scene",
        "scenes/3x1.toml",
        "--affordances",
        "oracle",
        "--oracle-noise",
        "per-query",
        "--episodes",
        "12",
        "--checkpoint-every",
        "4",
        "--seed",
        "5",
        "--eval-episodes",
        "2",
        "--out",
        out,
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    args.extend(extra.iter().map(|s| s.to_string()));
    args
}

fn read(run: &str, file: &str) -> Vec<u8> {
    std::fs::read(Path::new(run).join(file)).unwrap_or_else(|e| panic!("{run}/{file}: {e}"))
}

#[test]
fn physics_training_resumes_after_ctrl_c_or_kill_as_if_never_stopped() {
    let dir = temp();
    let whole = path(dir.path(), "whole");
    let args = physics_train(&whole, &[]);
    let text = ok(&args.iter().map(String::as_str).collect::<Vec<_>>());
    assert!(text.contains("on the physics backend"), "{text}");
    let summary: serde_json::Value = serde_json::from_slice(&read(&whole, "summary.json")).unwrap();
    assert_eq!(summary["backend"], "physics");
    assert!(!Path::new(&whole).join("progress.json").exists());

    // The best method keeps a model of what it saw: it resumes from it too.
    let best = path(dir.path(), "best");
    let args = physics_train(&best, &["--best"]);
    ok(&args.iter().map(String::as_str).collect::<Vec<_>>());
    for (signal, extra, whole) in [
        ("-INT", &[][..], &whole),
        ("-KILL", &[][..], &whole),
        ("-KILL", &["--best"][..], &best),
    ] {
        let cut = path(dir.path(), &format!("cut{signal}{}", extra.len()));
        let mut child = Command::new(env!("CARGO_BIN_EXE_tabletop"))
            .args(physics_train(&cut, extra))
            .current_dir(env!("CARGO_MANIFEST_DIR"))
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::null())
            .spawn()
            .unwrap();
        // Stop it once its first checkpoint is on disk.
        let progress = Path::new(&cut).join("progress.json");
        let started = std::time::Instant::now();
        while !progress.exists() && started.elapsed().as_secs() < 120 {
            std::thread::sleep(std::time::Duration::from_millis(20));
        }
        let finished_first = child.try_wait().unwrap().is_some();
        Command::new("kill")
            .arg(signal)
            .arg(child.id().to_string())
            .status()
            .unwrap();
        child.wait().unwrap();
        if !finished_first && !Path::new(&cut).join("summary.json").exists() {
            let text = ok(&["train", "--resume", "--out", &cut]);
            assert!(text.contains("trained 12 episodes"), "{text}");
        }
        for file in ["episodes.csv", "q.bin"] {
            assert_eq!(
                read(whole, file),
                read(&cut, file),
                "{signal} {extra:?}: {file}"
            );
        }
        if !extra.is_empty() {
            assert_eq!(read(whole, "experience.bin"), read(&cut, "experience.bin"));
        }
    }
    refused(&["train", "--resume", "--out", &whole], "nothing to resume");
}

#[test]
fn a_grid_policy_plays_in_physics() {
    let dir = temp();
    let out = path(dir.path(), "run");
    train(&out, "7", &[]);
    let q = Path::new(&out).join("q.bin").display().to_string();
    let json: serde_json::Value = serde_json::from_str(&ok(&[
        "eval",
        "--policy",
        &q,
        "--backend",
        "physics",
        "--episodes",
        "2",
        "--json",
    ]))
    .unwrap();
    assert_eq!(json["backend"], "physics");
    let grid: serde_json::Value =
        serde_json::from_str(&ok(&["eval", "--policy", &q, "--episodes", "2", "--json"])).unwrap();
    // The physics carries the policy out exactly as the rules would.
    assert_eq!(json["per_episode"], grid["per_episode"]);
}

#[test]
fn the_dataset_of_a_physics_run_matches_the_grid_one() {
    let dir = temp();
    let (grid, physics) = (path(dir.path(), "grid.csv"), path(dir.path(), "physics"));
    let args = [
        "dataset",
        "--scene",
        "scenes/3x1.toml",
        "--episodes",
        "6",
        "--max-steps",
        "30",
        "--seed",
        "2",
    ];
    ok(&[&args[..], &["--out", &grid]].concat());
    ok(&[&args[..], &["--backend", "physics", "--out", &physics]].concat());
    // The physics' folder holds the grid's columns first, then its own.
    let index = std::fs::read_to_string(Path::new(&physics).join("index.csv")).unwrap();
    let paper: Vec<String> = index
        .lines()
        .map(|l| l.split(',').take(14).collect::<Vec<_>>().join(","))
        .collect();
    let grid = std::fs::read_to_string(&grid).unwrap();
    assert_eq!(paper, grid.lines().collect::<Vec<_>>());
}

#[test]
fn record_writes_a_recording_and_train_adds_curves() {
    let dir = temp();
    let run = path(dir.path(), "run");
    train(&run, "7", &["--rerun", &path(dir.path(), "train.rrd")]);
    assert!(dir.path().join("train.rrd").metadata().unwrap().len() > 0);
    let q = Path::new(&run).join("q.bin").display().to_string();
    let rrd = path(dir.path(), "demo.rrd");
    let text = ok(&[
        "record",
        "--scene",
        "scenes/3x1.toml",
        "--policy",
        &q,
        "--episodes",
        "1",
        "--out",
        &rrd,
    ]);
    assert!(
        text.contains("recorded 1 episodes") && text.contains("Final after 15 steps"),
        "{text}"
    );
    let bytes = std::fs::read(&rrd).unwrap();
    assert!(bytes.len() > 10_000);
    // Rerun's files start with its magic.
    assert_eq!(&bytes[..4], b"RRF2");
    // The best method's policy keeps to its adaptive shield and vote, as `eval` plays it (it
    // looped to the step limit before: its shield's corrections were left out).
    let best = path(dir.path(), "best");
    ok(&[
        "train",
        "--scene",
        "scenes/3x1.toml",
        "--affordances",
        "oracle",
        "--best",
        "--out",
        &best,
    ]);
    let best_q = Path::new(&best).join("q.bin").display().to_string();
    let text = ok(&[
        "record",
        "--scene",
        "scenes/3x1.toml",
        "--policy",
        &best_q,
        "--episodes",
        "1",
        "--out",
        &path(dir.path(), "best.rrd"),
    ]);
    assert!(text.contains("Final after 15 steps"), "{text}");
    refused(
        &[
            "record",
            "--scene",
            "scenes/3x1.toml",
            "--policy",
            &q,
            "--out",
            &rrd,
        ],
        "exists",
    );
    refused(
        &[
            "record",
            "--scene",
            "scenes/2x2.toml",
            "--policy",
            &q,
            "--out",
            &path(dir.path(), "x.rrd"),
        ],
        "is for a 3x1 table",
    );
    refused(
        &[
            "record",
            "--scene",
            "scenes/3x1.toml",
            "--policy",
            &q,
            "--rate",
            "0",
            "--out",
            &path(dir.path(), "y.rrd"),
        ],
        "--rate",
    );
}
