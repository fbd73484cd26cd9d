//! The Slurm sweep script, run against a stand-in `sbatch` that runs each job at once (array
//! tasks one after another): its merged report is the unsharded one.

mod common;

use std::path::Path;
use std::process::Command;

use common::{ok, path, temp};

/// Runs `--wrap` commands and scripts now, each array task with its `SLURM_ARRAY_TASK_ID`.
const FAKE_SBATCH: &str = r#"#!/usr/bin/env bash
set -euo pipefail
wrap="" array="" script=""
for a in "$@"; do
  case "$a" in
    --wrap) wrap=next ;;
    --array=*) array=${a#--array=} ;;
    --*) ;;
    *) if [ "$wrap" = next ]; then wrap=$a; else script=$a; fi ;;
  esac
done
if [ -n "$wrap" ] && [ "$wrap" != next ]; then bash -c "$wrap" >&2; echo 1; exit; fi
first=${array%-*} last=${array#*-}
for i in $(seq "$first" "$last"); do SLURM_ARRAY_TASK_ID=$i SLURM_CPUS_PER_TASK=1 bash "$script" >&2; done
echo 2
"#;

#[test]
fn the_slurm_sweep_merges_to_the_unsharded_report() {
    let dir = temp();
    let bin = dir.path().join("bin");
    std::fs::create_dir_all(&bin).unwrap();
    let sbatch = bin.join("sbatch");
    std::fs::write(&sbatch, FAKE_SBATCH).unwrap();
    Command::new("chmod")
        .arg("+x")
        .arg(&sbatch)
        .status()
        .unwrap();
    let options = [
        "--sizes",
        "3x1,2x2",
        "--seeds",
        "2",
        "--episodes",
        "100",
        "--learned",
        "mlp",
        "--learned-sizes",
        "3x1",
        "--model-steps",
        "30",
    ];
    let sweep = path(dir.path(), "sweep");
    let status = Command::new("bash")
        .arg("scripts/slurm/sweep.sh")
        .arg(&sweep)
        .arg("3")
        .args(options)
        .env(
            "PATH",
            format!("{}:{}", bin.display(), std::env::var("PATH").unwrap()),
        )
        .env("TABLETOP", env!("CARGO_BIN_EXE_tabletop"))
        .status()
        .unwrap();
    assert!(status.success());
    let full = path(dir.path(), "full");
    let mut args = vec!["reproduce", "--out", full.as_str()];
    args.extend(options);
    ok(&args);
    for name in ["report.md", "report.json"] {
        assert_eq!(
            std::fs::read(Path::new(&sweep).join(name)).unwrap(),
            std::fs::read(Path::new(&full).join(name)).unwrap(),
            "{name}"
        );
    }
}
