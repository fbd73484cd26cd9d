//! `reproduce --shard I/N` and `--merge`: every split of a small sweep merges to the report an
//! unsharded `reproduce` writes, byte for byte; a sweep re-run skips the runs already there.

mod common;

use std::path::Path;

use common::{ok, path, refused, temp};

const SWEEP: [&str; 6] = ["--sizes", "3x1,2x2", "--seeds", "2", "--episodes", "150"];

/// The small sweep into `out`, with `extra`; no learned models unless `extra` asks for them.
fn reproduce(out: &str, extra: &[&str]) -> String {
    let mut args = vec!["reproduce", "--out", out];
    args.extend(SWEEP);
    if !extra.contains(&"--learned") {
        args.extend(["--learned", "none"]);
    }
    args.extend(extra);
    ok(&args)
}

fn report(dir: &str) -> (Vec<u8>, Vec<u8>) {
    let read = |name: &str| std::fs::read(Path::new(dir).join(name)).unwrap();
    (read("report.md"), read("report.json"))
}

#[test]
fn every_split_into_one_to_five_shards_merges_to_the_unsharded_report() {
    let dir = temp();
    let full = path(dir.path(), "full");
    reproduce(&full, &[]);
    let expected = report(&full);
    for n in 1..=5 {
        let shards: Vec<String> = (1..=n)
            .map(|i| {
                let out = path(dir.path(), &format!("{n}-{i}"));
                reproduce(&out, &["--shard", &format!("{i}/{n}")]);
                out
            })
            .collect();
        let merged = path(dir.path(), &format!("{n}-merged"));
        reproduce(&merged, &["--merge", &shards.join(",")]);
        assert_eq!(report(&merged), expected, "{n} shards");
    }
}

#[test]
fn shipped_models_serve_every_shard() {
    let dir = temp();
    let learned = [
        "--learned",
        "mlp",
        "--learned-sizes",
        "3x1",
        "--model-steps",
        "40",
    ];
    let full = path(dir.path(), "full");
    reproduce(&full, &learned);
    // The models are trained once, before the fan-out.
    let prepared = path(dir.path(), "prepared");
    let mut only = learned.to_vec();
    only.push("--only-models");
    assert!(reproduce(&prepared, &only).contains("1 learned models"));
    assert!(!Path::new(&prepared).join("report.json").exists());
    let models = path(Path::new(&prepared), "models");
    let shards: Vec<String> = (1..=2)
        .map(|i| {
            let out = path(dir.path(), &format!("s{i}"));
            let mut args = learned.to_vec();
            let shard = format!("{i}/2");
            args.extend(["--models", models.as_str(), "--shard", shard.as_str()]);
            reproduce(&out, &args);
            // The models were read from the sweep's folder, not trained again here.
            assert!(!Path::new(&out).join("models").exists());
            out
        })
        .collect();
    let merged = path(dir.path(), "merged");
    let mut args = learned.to_vec();
    let joined = shards.join(",");
    args.extend(["--models", models.as_str(), "--merge", joined.as_str()]);
    reproduce(&merged, &args);
    assert_eq!(report(&merged), report(&full));
}

#[test]
fn a_sweep_run_again_skips_the_runs_already_there() {
    let dir = temp();
    let out = path(dir.path(), "shard");
    let first = reproduce(&out, &["--shard", "1/2"]);
    let runs = Path::new(&out).join("runs");
    let files: Vec<_> = std::fs::read_dir(&runs)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    assert!(first.contains(&format!(
        "{} runs ({} of them now)",
        files.len(),
        files.len()
    )));
    // As if killed after all but two runs: only those two run again.
    let kept = std::fs::read(&files[0]).unwrap();
    std::fs::remove_file(&files[1]).unwrap();
    std::fs::remove_file(&files[2]).unwrap();
    let again = reproduce(&out, &["--shard", "1/2"]);
    assert!(
        again.contains(&format!("{} runs (2 of them now)", files.len())),
        "{again}"
    );
    assert_eq!(std::fs::read(&files[0]).unwrap(), kept);
}

#[test]
fn bad_shards_and_incomplete_merges_are_one_clear_error() {
    let dir = temp();
    let out = path(dir.path(), "never");
    for bad in ["0/3", "4/3", "two", "1/"] {
        let mut args = vec!["reproduce", "--out", out.as_str(), "--shard", bad];
        args.extend(SWEEP);
        args.extend(["--learned", "none"]);
        refused(&args, "expected I/N with 1 ≤ I ≤ N");
    }
    let half = path(dir.path(), "half");
    reproduce(&half, &["--shard", "1/2"]);
    let mut args = vec!["reproduce", "--out", out.as_str(), "--merge", half.as_str()];
    args.extend(SWEEP);
    args.extend(["--learned", "none"]);
    refused(&args, "runs are in none of");
    // A sweep with other options does not take these runs for its own.
    let other = path(dir.path(), "other");
    let mut args = vec![
        "reproduce",
        "--out",
        other.as_str(),
        "--merge",
        half.as_str(),
        "--seeds",
        "3",
    ];
    args.extend(&SWEEP[..2]);
    args.extend(["--episodes", "150", "--learned", "none"]);
    refused(&args, "runs are in none of");
}

#[test]
fn a_physics_sweep_merges_to_the_same_report_too() {
    let dir = temp();
    let sweep = [
        "--sizes",
        "3x1",
        "--seeds",
        "1",
        "--episodes",
        "8",
        "--backend",
        "physics",
        "--learned",
        "none",
    ];
    let run = |out: &str, extra: &[&str]| {
        let mut args = vec!["reproduce", "--out", out];
        args.extend(sweep);
        args.extend(extra);
        ok(&args)
    };
    let full = path(dir.path(), "full");
    run(&full, &[]);
    let shards: Vec<String> = (1..=3)
        .map(|i| {
            let out = path(dir.path(), &format!("s{i}"));
            run(&out, &["--shard", &format!("{i}/3")]);
            out
        })
        .collect();
    let merged = path(dir.path(), "merged");
    run(&merged, &["--merge", &shards.join(",")]);
    assert_eq!(report(&merged), report(&full));
}
