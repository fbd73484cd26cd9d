//! Faults a long run meets: a replacement that fails part-way, and what it leaves behind.

mod common;

use std::path::Path;

use common::{ok, path, tabletop, temp};

/// `train --force` over a finished run that then fails to write a file (here `curve.png`, made a
/// folder that a file cannot replace, as a full disk fails a write) exits non-zero and leaves no
/// `summary.json`: the folder reads as unfinished, not as the old run beside the new one's files.
#[test]
fn a_replacement_that_fails_part_way_leaves_no_completion_mark() {
    let dir = temp();
    let out = path(dir.path(), "run");
    ok(&[
        "train",
        "--scene",
        "scenes/3x1.toml",
        "--episodes",
        "20",
        "--out",
        &out,
    ]);
    let run = dir.path().join("run");
    assert!(run.join("summary.json").exists());
    std::fs::remove_file(run.join("curve.png")).unwrap();
    std::fs::create_dir_all(run.join("curve.png").join("blocker")).unwrap();
    let failed = tabletop(&[
        "train",
        "--scene",
        "scenes/3x1.toml",
        "--episodes",
        "20",
        "--seed",
        "3",
        "--force",
        "--out",
        &out,
    ]);
    assert!(!failed.status.success());
    let stderr = String::from_utf8_lossy(&failed.stderr);
    assert!(stderr.contains("curve.png"), "{stderr}");
    assert!(
        !run.join("summary.json").exists(),
        "the old run's mark is left"
    );
}

/// A second run on a folder a live run holds is refused with a message naming the first; the
/// lock of a run that was killed (its process gone) does not stay in the way.
#[test]
fn a_second_run_on_a_held_folder_is_refused_and_a_killed_runs_lock_is_not() {
    let dir = temp();
    let out = path(dir.path(), "run");
    std::fs::create_dir_all(dir.path().join("run")).unwrap();
    let lock = dir.path().join("run").join(".tabletop.lock");
    // A live holder: this test's own process.
    std::fs::write(&lock, std::process::id().to_string()).unwrap();
    let refused = tabletop(&[
        "train",
        "--scene",
        "scenes/3x1.toml",
        "--episodes",
        "5",
        "--out",
        &out,
    ]);
    assert_eq!(refused.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&refused.stderr);
    assert!(
        stderr.contains(&format!("process {}", std::process::id())),
        "{stderr}"
    );
    assert!(
        !dir.path().join("run").join("config.toml").exists(),
        "it wrote into a held folder"
    );
    // A holder that is gone: a child that has exited.
    let mut child = std::process::Command::new("true").spawn().unwrap();
    let gone = child.id();
    child.wait().unwrap();
    std::fs::write(&lock, gone.to_string()).unwrap();
    ok(&[
        "train",
        "--scene",
        "scenes/3x1.toml",
        "--episodes",
        "5",
        "--out",
        &out,
    ]);
    assert!(dir.path().join("run").join("summary.json").exists());
    assert!(!lock.exists(), "the lock outlives the run");
    // The same for reproduce.
    let sweep = path(dir.path(), "sweep");
    std::fs::create_dir_all(dir.path().join("sweep")).unwrap();
    std::fs::write(
        dir.path().join("sweep").join(".tabletop.lock"),
        std::process::id().to_string(),
    )
    .unwrap();
    let refused = tabletop(&[
        "reproduce",
        "--sizes",
        "3x1",
        "--seeds",
        "1",
        "--episodes",
        "5",
        "--learned",
        "none",
        "--out",
        &sweep,
    ]);
    assert_eq!(refused.status.code(), Some(2));
}

/// `train` killed with SIGKILL at many moments: every file in the folder reads whole (atomic
/// writes), and `--resume` either finishes the run with the very files of an uninterrupted one
/// or, killed before its first save, says there is nothing to resume in one line.
#[test]
fn a_train_killed_at_any_moment_resumes_to_the_uninterrupted_result() {
    let dir = temp();
    let args = |out: &str| -> Vec<String> {
        [
            "train",
            "--scene",
            "scenes/3x1.toml",
            "--affordances",
            "oracle",
            "--best",
            "--episodes",
            "400",
            "--checkpoint-every",
            "3",
            "--seed",
            "4",
            "--out",
            out,
        ]
        .map(String::from)
        .to_vec()
    };
    let whole = path(dir.path(), "whole");
    ok(&args(&whole).iter().map(String::as_str).collect::<Vec<_>>());
    let expected_csv = std::fs::read(dir.path().join("whole/episodes.csv")).unwrap();
    let expected_q = std::fs::read(dir.path().join("whole/q.bin")).unwrap();
    let (mut resumed, mut nothing_saved, mut finished) = (0, 0, 0);
    for point in 0..24u64 {
        let out = path(dir.path(), &format!("killed{point}"));
        // Kill points spread over the run's life (start-up, checkpoints, the final writes).
        kill_after(&args(&out), 500 + point * 1700 % 40_000);
        let folder = dir.path().join(format!("killed{point}"));
        if folder.join("summary.json").exists() {
            finished += 1;
        } else {
            let again = tabletop(&["train", "--resume", "--out", &out]);
            if !again.status.success() {
                let stderr = String::from_utf8_lossy(&again.stderr);
                assert_eq!(stderr.trim_end().lines().count(), 1, "{stderr}");
                assert!(
                    !folder.join("progress.json").exists(),
                    "a save it cannot resume: {stderr}"
                );
                nothing_saved += 1;
                continue;
            }
            resumed += 1;
        }
        let same = std::fs::read(folder.join("episodes.csv")).unwrap() == expected_csv
            && std::fs::read(folder.join("q.bin")).unwrap() == expected_q;
        assert!(
            same,
            "kill point {point}: the resumed run's files differ from the uninterrupted run's"
        );
        let left: Vec<_> = std::fs::read_dir(&folder)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .filter(|n| n.starts_with("progress") || n.ends_with(".tmp") || n.starts_with('.'))
            .collect();
        assert!(left.is_empty(), "kill point {point}: left behind {left:?}");
    }
    eprintln!(
        "kill points: {resumed} resumed, {nothing_saved} before the first save, {finished} after the end"
    );
    assert!(
        resumed > 0,
        "no kill point fell inside the run ({nothing_saved} before, {finished} after)"
    );
}

/// `reproduce` killed with SIGKILL at many moments: run again, it takes the runs it had saved
/// (each whole) and writes the very report of an uninterrupted sweep.
#[test]
fn a_reproduce_killed_at_any_moment_ends_with_the_uninterrupted_report() {
    let dir = temp();
    let args = |out: &str| -> Vec<String> {
        [
            "reproduce",
            "--sizes",
            "3x1,4x1,2x2",
            "--seeds",
            "6",
            "--learned",
            "none",
            "--threads",
            "1",
            "--out",
            out,
        ]
        .map(String::from)
        .to_vec()
    };
    let whole = path(dir.path(), "whole");
    ok(&args(&whole).iter().map(String::as_str).collect::<Vec<_>>());
    let read = |out: &str, name: &str| std::fs::read(Path::new(out).join(name)).unwrap();
    let (expected_md, expected_json) = (read(&whole, "report.md"), read(&whole, "report.json"));
    let (mut partial, mut finished) = (0, 0);
    for point in 0..16u64 {
        let out = path(dir.path(), &format!("killed{point}"));
        kill_after(&args(&out), 2_000 + point * 23_000 % 380_000);
        if Path::new(&out).join("report.json").exists() {
            finished += 1;
        } else {
            let saved = std::fs::read_dir(Path::new(&out).join("runs")).map_or(0, |d| d.count());
            partial += usize::from(saved > 0);
            ok(&args(&out).iter().map(String::as_str).collect::<Vec<_>>());
        }
        let same =
            read(&out, "report.md") == expected_md && read(&out, "report.json") == expected_json;
        assert!(
            same,
            "kill point {point}: the report differs from the uninterrupted sweep's"
        );
    }
    eprintln!("reproduce kill points: {partial} with runs saved, {finished} after the report");
    assert!(partial > 0, "no kill point fell inside the sweep");
}

/// Runs `tabletop args`, and kills it with SIGKILL after `micros` microseconds.
fn kill_after(args: &[String], micros: u64) {
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_tabletop"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    std::thread::sleep(std::time::Duration::from_micros(micros));
    child.kill().unwrap();
    child.wait().unwrap();
}
