//! A physical world that varies, from the command line: `check` says what decided each
//! disagreement, training on a varied scene records and replays its variation, and bad ranges
//! are refused.

mod common;

use std::path::Path;
use std::process::Command;

use common::{ok, path, refused, temp};

#[test]
fn check_on_a_varied_scene_names_what_decided_each_disagreement() {
    let json: serde_json::Value = serde_json::from_str(&ok(&[
        "check",
        "--scene",
        "scenes/3x1-hard.toml",
        "--samples",
        "120",
        "--seed",
        "3",
        "--json",
    ]))
    .unwrap();
    assert_eq!(json["variation"]["placement"], 0.03);
    let total = &json["agreement"]["total"];
    assert!(
        total["agree"].as_u64() < total["trials"].as_u64(),
        "something disagrees under variation"
    );
    let disagreements = json["disagreements"].as_array().unwrap();
    let by_reason = json["by_reason"].as_object().unwrap();
    let counted: u64 = by_reason.values().map(|v| v.as_u64().unwrap()).sum();
    assert_eq!(counted as usize, disagreements.len());
    for d in disagreements {
        assert!(!d["reason"].as_str().unwrap().is_empty(), "{d}");
    }
    // The same seed, the same trials, on any number of threads.
    let again = ok(&[
        "check",
        "--scene",
        "scenes/3x1-hard.toml",
        "--samples",
        "120",
        "--seed",
        "3",
        "--json",
    ]);
    assert_eq!(
        serde_json::from_str::<serde_json::Value>(&again).unwrap(),
        json
    );
    let text = ok(&[
        "check",
        "--scene",
        "scenes/3x1-varied.toml",
        "--samples",
        "20",
    ]);
    assert!(
        text.contains("the rules are not ground truth here"),
        "{text}"
    );
    let plain = ok(&["check", "--scene", "scenes/3x1.toml", "--samples", "20"]);
    assert!(
        !plain.contains("ground truth") && plain.contains("(100.0%)"),
        "{plain}"
    );
}

#[test]
fn check_draws_the_agreement_against_placement_and_fragility() {
    let dir = temp();
    let figures = dir.path().join("figures");
    ok(&[
        "check",
        "--scene",
        "scenes/3x1.toml",
        "--samples",
        "12",
        "--figures",
        figures.to_str().unwrap(),
    ]);
    for file in ["agreement-placement.png", "agreement-fragility.png"] {
        let bytes = std::fs::read(figures.join(file)).unwrap();
        assert_eq!(&bytes[1..4], b"PNG", "{file}");
    }
    let sweep: serde_json::Value =
        serde_json::from_slice(&std::fs::read(figures.join("agreement-sweep.json")).unwrap())
            .unwrap();
    let placements = sweep["placement_m"].as_array().unwrap();
    assert_eq!(placements.len(), 7);
    assert_eq!(placements[0]["value"], 0.0);
    // At the cells' centres the physics agrees with the rules on every trial.
    let first = &placements[0]["agreement"]["total"];
    assert_eq!(first["agree"], first["trials"]);
    assert!(placements[6]["value"].as_f64().unwrap() < 0.06);
}

fn varied_train(out: &str) -> Vec<String> {
    [
        "train",
        "--backend",
        "physics",
        "--scene",
        "scenes/3x1-hard.toml",
        "--affordances",
        "oracle",
        "--best",
        "--episodes",
        "8",
        "--checkpoint-every",
        "2",
        "--seed",
        "4",
        "--eval-episodes",
        "2",
        "--out",
        out,
    ]
    .iter()
    .map(|s| s.to_string())
    .collect()
}

#[test]
fn a_varied_run_records_its_variation_and_resumes_as_if_never_stopped() {
    let dir = temp();
    let whole = path(dir.path(), "whole");
    ok(&varied_train(&whole)
        .iter()
        .map(String::as_str)
        .collect::<Vec<_>>());
    let config = std::fs::read_to_string(Path::new(&whole).join("config.toml")).unwrap();
    assert!(
        config.contains("[scene.physics.variation]") && config.contains("fragility = 0.3"),
        "{config}"
    );
    // Killed after its first checkpoint and resumed: the very files of the uninterrupted run.
    let cut = path(dir.path(), "cut");
    let mut child = Command::new(env!("CARGO_BIN_EXE_tabletop"))
        .args(varied_train(&cut))
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let progress = Path::new(&cut).join("progress.json");
    let started = std::time::Instant::now();
    while !progress.exists() && started.elapsed().as_secs() < 120 {
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
    let _ = child.kill();
    child.wait().unwrap();
    if !Path::new(&cut).join("summary.json").exists() {
        ok(&["train", "--resume", "--out", &cut]);
    }
    for file in ["episodes.csv", "q.bin", "experience.bin", "config.toml"] {
        assert_eq!(
            std::fs::read(Path::new(&whole).join(file)).unwrap(),
            std::fs::read(Path::new(&cut).join(file)).unwrap(),
            "{file}"
        );
    }
    // A run without variation records none.
    let plain = path(dir.path(), "plain");
    ok(&[
        "train",
        "--scene",
        "scenes/3x1.toml",
        "--episodes",
        "5",
        "--out",
        &plain,
    ]);
    let config = std::fs::read_to_string(Path::new(&plain).join("config.toml")).unwrap();
    assert!(!config.contains("variation"), "{config}");
}

#[test]
fn reproduce_on_a_varied_world_states_it_and_its_agreement() {
    let dir = temp();
    let run = |out: &str, threads: &str| {
        ok(&[
            "reproduce",
            "--backend",
            "physics",
            "--sizes",
            "3x1",
            "--seeds",
            "1",
            "--episodes",
            "4",
            "--max-steps",
            "12",
            "--eval-episodes",
            "1",
            "--learned",
            "none",
            "--variation",
            "hard",
            "--threads",
            threads,
            "--out",
            out,
        ])
    };
    let (one, two) = (path(dir.path(), "one"), path(dir.path(), "two"));
    run(&one, "1");
    run(&two, "2");
    let report = std::fs::read_to_string(Path::new(&one).join("report.md")).unwrap();
    assert!(
        report.contains("The physical world varies from episode to episode: placements ±3.0 cm"),
        "{report}"
    );
    assert!(
        report.contains("fragility ±30 %") && report.contains("physics agreed with them on 3x1 "),
        "{report}"
    );
    for file in ["report.md", "report.json"] {
        assert_eq!(
            std::fs::read(Path::new(&one).join(file)).unwrap(),
            std::fs::read(Path::new(&two).join(file)).unwrap(),
            "{file} at 1 and 2 threads"
        );
    }
    let out = path(dir.path(), "bad");
    refused(
        &[
            "reproduce",
            "--sizes",
            "3x1",
            "--variation",
            "hard",
            "--out",
            &out,
        ],
        "--variation varies the physical world: it needs --backend physics",
    );
    refused(
        &[
            "reproduce",
            "--backend",
            "physics",
            "--sizes",
            "3x1",
            "--variation",
            "wild",
            "--out",
            &out,
        ],
        "--variation wild: expected robosuite, hard or a scene file",
    );
}

#[test]
fn bad_ranges_are_refused_naming_the_field() {
    let dir = temp();
    let scene = dir.path().join("scene.toml");
    for (variation, needle) in [
        (
            "placement = -0.01",
            "physics.variation.placement = -0.01: expected a range of at least 0",
        ),
        (
            "placement = 0.06",
            "physics.variation.placement = 0.06: expected metres below half a cell (0.06): a centre could leave its cell",
        ),
        (
            "mass = 1.0",
            "physics.variation.mass = 1: expected a range in [0, 1)",
        ),
        (
            "fragility = 1.2",
            "physics.variation.fragility = 1.2: expected a range in [0, 1)",
        ),
        ("friction = -0.5", "physics.variation.friction = -0.5"),
        (
            "yaw_degrees = 270",
            "physics.variation.yaw_degrees = 270: expected degrees in [0, 180]",
        ),
        ("colour = 1", "unknown field `colour`"),
    ] {
        std::fs::write(
            &scene,
            format!("[table]\nwidth = 3\nheight = 1\n[physics.variation]\n{variation}\n"),
        )
        .unwrap();
        refused(
            &[
                "check",
                "--scene",
                scene.to_str().unwrap(),
                "--samples",
                "1",
            ],
            needle,
        );
    }
    // A mass near its field's bound that the variation would carry past it.
    std::fs::write(&scene, "[table]\nwidth = 3\nheight = 1\n[physics.cup]\nmass = 90.0\n[physics.variation]\nmass = 0.2\n").unwrap();
    refused(
        &[
            "check",
            "--scene",
            scene.to_str().unwrap(),
            "--samples",
            "1",
        ],
        "physics.variation: at its upper end physics.cup.mass would be 108.000: expected kg in [1e-3, 100]",
    );
}
