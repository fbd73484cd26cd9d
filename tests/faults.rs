//! Faults a long run meets: a replacement that fails part-way, a second run on the same
//! output, SIGKILL at any moment, a full disk, a read-only folder; and what each leaves behind.

mod common;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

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

/// A second run on an output a live run holds is refused with a message naming the first, and
/// writes nothing; the lock of a run that was killed (its process gone) does not stay in the
/// way, and is gone when the run ends. For every writer of results: `train` and `reproduce`
/// (`.tabletop.lock` in their folder), `affordances train`, `record` and `dataset`
/// (`.NAME.tabletop.lock` beside their file).
#[test]
fn a_second_run_on_a_held_output_is_refused_and_a_killed_runs_lock_is_not() {
    let dir = temp();
    let inputs = Inputs::make(dir.path());
    let at = |name: &str| dir.path().join(name);
    let out = |name: &str| path(dir.path(), name);
    // The command, its lock, and its last output.
    let cases = [
        (
            grid_train(&out("run"), 5),
            at("run/.tabletop.lock"),
            at("run/summary.json"),
        ),
        (
            sweep(&out("sweep"), "3x1", 1),
            at("sweep/.tabletop.lock"),
            at("sweep/report.json"),
        ),
        (
            inputs.affordances(&out("models/m.safetensors"), 0),
            at("models/.m.safetensors.tabletop.lock"),
            at("models/m.safetensors"),
        ),
        (
            inputs.record(&out("recordings/demo.rrd"), 0),
            at("recordings/.demo.rrd.tabletop.lock"),
            at("recordings/demo.rrd"),
        ),
        (
            strings(&[
                "dataset",
                "--scene",
                "scenes/3x1.toml",
                "--episodes",
                "5",
                "--force",
                "--out",
                &out("data/steps.csv"),
            ]),
            at("data/.steps.csv.tabletop.lock"),
            at("data/steps.csv"),
        ),
    ];
    // A holder that is gone: a child that has exited.
    let gone = {
        let mut child = Command::new("true").spawn().unwrap();
        let id = child.id();
        child.wait().unwrap();
        id
    };
    for (args, lock, last) in &cases {
        let folder = lock.parent().unwrap();
        std::fs::create_dir_all(folder).unwrap();
        // A live holder: this test's own process.
        std::fs::write(lock, std::process::id().to_string()).unwrap();
        let refused = run(args);
        let stderr = String::from_utf8_lossy(&refused.stderr);
        assert_eq!(refused.status.code(), Some(2), "{args:?}: {stderr}");
        assert!(
            stderr.contains(&format!("process {}", std::process::id())),
            "{args:?}: {stderr}"
        );
        assert_eq!(
            names(folder),
            [lock.file_name().unwrap().to_string_lossy()],
            "{args:?} wrote past a held lock"
        );
        std::fs::write(lock, gone.to_string()).unwrap();
        run_ok(args);
        assert_whole(last);
        assert!(!lock.exists(), "{args:?}: the lock outlives the run");
    }
    eprintln!(
        "locks: {} writers, each refused while held and run past a dead holder",
        cases.len()
    );
}

/// `train` killed with SIGKILL at many moments: every file in the folder reads whole (atomic
/// writes), and `--resume` either finishes the run with the very files of an uninterrupted one
/// or, killed before its first save, says there is nothing to resume in one line.
#[test]
fn a_train_killed_at_any_moment_resumes_to_the_uninterrupted_result() {
    let dir = temp();
    let args = |out: &str| {
        strings(&[
            "train",
            "--scene",
            "scenes/3x1.toml",
            "--affordances",
            "oracle",
            "--best",
            // Settling keeps its episode counts in the experience file: resumed, it settles
            // as the uninterrupted run does.
            "--settle",
            "20",
            // Failures kept by the objects' placement, and the objects' model, are rebuilt
            // from the experience file.
            "--failures-by-objects",
            "--objects-model",
            "--episodes",
            "400",
            "--checkpoint-every",
            "3",
            "--seed",
            "4",
            "--out",
            out,
        ])
    };
    let mut tally = Tally::default();
    kill_at_moments(
        dir.path(),
        24,
        args,
        |_| {},
        |point, out, whole| check_killed_train(point, out, whole, &mut tally),
    );
    eprintln!("train (grid) kill points: {tally}");
    assert!(
        tally.get("resumed") > 0,
        "no kill point fell inside the run"
    );
}

/// The same on the physics backend, a checkpoint after every episode: the best method keeps
/// its experience in each checkpoint too.
#[test]
fn a_physics_train_killed_at_any_moment_resumes_to_the_uninterrupted_result() {
    let dir = temp();
    let mut tally = Tally::default();
    kill_at_moments(
        dir.path(),
        10,
        physics_train,
        |_| {},
        |point, out, whole| check_killed_train(point, out, whole, &mut tally),
    );
    eprintln!("train (physics) kill points: {tally}");
    assert!(
        tally.get("resumed") > 0,
        "no kill point fell inside the run"
    );
}

/// A physics run whose camera model learns online, killed at any moment: the model's weights,
/// its optimiser's moments and its replay buffer are saved with each checkpoint, so the resumed
/// run learns, answers and ends as the uninterrupted one.
#[test]
fn an_online_learning_run_killed_at_any_moment_resumes_to_the_uninterrupted_result() {
    let dir = temp();
    let mut tally = Tally::default();
    let args = |out: &str| {
        strings(&[
            "train",
            "--backend",
            "physics",
            "--scene",
            "scenes/3x1-varied.toml",
            "--affordances",
            "online",
            "--best",
            "--episodes",
            "6",
            "--max-steps",
            "40",
            "--checkpoint-every",
            "1",
            "--eval-episodes",
            "1",
            "--seed",
            "3",
            "--out",
            out,
        ])
    };
    kill_at_moments(
        dir.path(),
        8,
        args,
        |_| {},
        |point, out, whole| check_killed_train(point, out, whole, &mut tally),
    );
    eprintln!("train (online camera model) kill points: {tally}");
    assert!(
        tally.get("resumed") > 0,
        "no kill point fell inside the run"
    );
}

/// A physical dataset with camera frames killed at any moment: every file reads whole, and
/// `dataset --resume` ends it with the uninterrupted dataset's very files (rows, frame shards,
/// the run that collected them).
#[test]
fn a_physical_dataset_killed_at_any_moment_resumes_to_the_uninterrupted_one() {
    let dir = temp();
    let args = |out: &str| {
        strings(&[
            "dataset",
            "--backend",
            "physics",
            "--scene",
            "scenes/3x1-varied.toml",
            "--episodes",
            "8",
            "--max-steps",
            "15",
            "--cameras",
            "front",
            "--camera-size",
            "24",
            "--checkpoint-every",
            "1",
            "--seed",
            "6",
            "--out",
            out,
        ])
    };
    let mut tally = Tally::default();
    kill_at_moments(
        dir.path(),
        10,
        args,
        |_| {},
        |point, out, whole| {
            let folder = Path::new(out);
            assert_whole(folder);
            let again = tabletop(&["dataset", "--resume", "--out", out]);
            let stderr = String::from_utf8_lossy(&again.stderr);
            if folder.join("dataset.json").exists() && !again.status.success() {
                assert!(
                    stderr.contains("nothing to resume"),
                    "kill point {point}: {stderr}"
                );
                tally.add("after the end");
            } else if !again.status.success() {
                assert_eq!(stderr.trim_end().lines().count(), 1, "{stderr}");
                tally.add("before the first save");
                return;
            } else {
                tally.add("resumed");
            }
            assert_same_files(point, whole, out);
        },
    );
    eprintln!("dataset (physics) kill points: {tally}");
    assert!(
        tally.get("resumed") > 0,
        "no kill point fell inside the run"
    );
}

/// `reproduce` killed with SIGKILL at many moments: every file it saved reads whole; run again,
/// it takes the runs it had saved and writes the very report of an uninterrupted sweep.
#[test]
fn a_reproduce_killed_at_any_moment_ends_with_the_uninterrupted_report() {
    let dir = temp();
    let mut tally = Tally::default();
    kill_at_moments(
        dir.path(),
        16,
        |out| sweep(out, "3x1,4x1,2x2", 6),
        |_| {},
        |point, out, whole| {
            assert_whole(Path::new(out));
            if Path::new(out).join("report.json").exists() {
                tally.add("after the report");
            } else {
                let saved = std::fs::read_dir(Path::new(out).join("runs")).map_or(0, |d| d.count());
                tally.add(if saved > 0 {
                    "with runs saved"
                } else {
                    "before any run"
                });
                run_ok(&sweep(out, "3x1,4x1,2x2", 6));
            }
            assert_same_files(point, whole, out);
        },
    );
    eprintln!("reproduce kill points: {tally}");
    assert!(
        tally.get("with runs saved") > 0,
        "no kill point fell inside the sweep"
    );
}

/// `affordances train --force` over an earlier model, killed with SIGKILL at many moments:
/// the model and its loss curve are each the earlier file or the new one, whole (a new model
/// always beside its own curve); run again, it writes the uninterrupted run's very bytes.
#[test]
fn an_affordances_train_killed_at_any_moment_leaves_the_old_model_or_the_new() {
    let dir = temp();
    let inputs = Inputs::make(dir.path());
    let earlier = dir.path().join("earlier");
    run_ok(&inputs.affordances(&path(&earlier, "m.safetensors"), 7));
    let model = |folder: &Path| folder.join("m.safetensors");
    let curve = |folder: &Path| folder.join("m.loss.png");
    let (old_model, old_curve) = (read(&model(&earlier)), read(&curve(&earlier)));
    let mut tally = Tally::default();
    kill_at_moments(
        dir.path(),
        10,
        |out| inputs.affordances(&path(Path::new(out), "m.safetensors"), 0),
        |out| copy_files(&earlier, out),
        |point, out, whole| {
            let (out, whole) = (Path::new(out), Path::new(whole));
            assert_whole(out);
            let (new_model, new_curve) = (read(&model(whole)), read(&curve(whole)));
            let (m, c) = (read(&model(out)), read(&curve(out)));
            assert!(
                m == old_model || m == new_model,
                "kill point {point}: another model"
            );
            assert!(
                c == old_curve || c == new_curve,
                "kill point {point}: another curve"
            );
            assert!(
                m == old_model || c == new_curve,
                "kill point {point}: a new model, the old curve"
            );
            tally.add(if m == new_model {
                "the new model"
            } else {
                "the old model"
            });
            run_ok(&inputs.affordances(&path(out, "m.safetensors"), 0));
            assert_same_files(
                point,
                &whole.display().to_string(),
                &out.display().to_string(),
            );
        },
    );
    eprintln!("affordances train kill points: {tally}");
    assert!(
        tally.get("the old model") > 0,
        "no kill point fell inside the training"
    );
}

/// `record --force` over an earlier recording, killed with SIGKILL at many moments: the file
/// is the earlier recording or a whole new one (rerun's decoder reads it through to its
/// footer); run again, it records what an uninterrupted run records.
#[test]
fn a_record_killed_at_any_moment_leaves_the_old_recording_or_a_whole_new_one() {
    let dir = temp();
    let inputs = Inputs::make(dir.path());
    let earlier = dir.path().join("earlier");
    run_ok(&inputs.record(&path(&earlier, "demo.rrd"), 7));
    let old = read(&earlier.join("demo.rrd"));
    // What a run records, as it says it (the file's bytes carry a fresh recording id).
    let record = |folder: &Path| {
        let file = path(folder, "demo.rrd");
        run_ok(&inputs.record(&file, 0)).replace(&file, "OUT")
    };
    let said = record(&dir.path().join("reference"));
    let mut tally = Tally::default();
    kill_at_moments(
        dir.path(),
        10,
        |out| inputs.record(&path(Path::new(out), "demo.rrd"), 0),
        |out| copy_files(&earlier, out),
        |point, out, _| {
            let out = Path::new(out);
            assert_whole(out);
            tally.add(if read(&out.join("demo.rrd")) == old {
                "the old recording"
            } else {
                "a new recording"
            });
            assert_eq!(record(out), said, "kill point {point}");
            assert_whole(out);
            let left = dotfiles(out);
            assert!(left.is_empty(), "kill point {point}: left {left:?}");
        },
    );
    eprintln!("record kill points: {tally}");
    assert!(
        tally.get("the old recording") > 0,
        "no kill point fell inside the recording"
    );
}

/// Every writer of results on a full file system (a small tmpfs, filled to a few bytes of
/// room): a clear error naming the file, exit status 2, nothing temporary or locked left, and
/// every earlier result byte for byte as it was; an unfinished run's checkpoint stays one that
/// `--resume` finishes, once there is room, with the uninterrupted run's files.
#[test]
fn a_full_disk_fails_each_writer_cleanly_and_keeps_earlier_results() {
    let dir = temp();
    let inputs = Inputs::make(dir.path());
    let Some(disk) = Tmpfs::mount(&dir.path().join("disk"), "8m") else {
        return;
    };
    let earlier = Earlier::make(disk.path(), &inputs);
    let whole = path(dir.path(), "whole");
    run_ok(&physics_train(&whole));
    let mut tried = 0;
    for free in [0u64, 8 << 10, 48 << 10] {
        let filler = disk.fill(free);
        for (what, args) in earlier.writers(&inputs, false) {
            let reason = "No space left on device";
            fails_leaving_intact(&disk, &earlier, (what, &args), reason, free > 0);
            tried += 1;
        }
        std::fs::remove_file(filler).unwrap();
    }
    // Room again: the unfinished run resumes to the uninterrupted run's files.
    let unfinished = earlier.unfinished.display().to_string();
    ok(&["train", "--resume", "--out", &unfinished]);
    assert_same_files(0, &whole, &unfinished);
    eprintln!("full disk: {tried} writer runs at 0, 8 and 48 KiB of room, each refused cleanly");
}

/// Every writer of results on a read-only folder (a tmpfs remounted read-only: root writes
/// through file permissions): a clear error, exit status 2, and every earlier result byte for
/// byte as it was (`--force` over a finished run included).
#[test]
fn a_read_only_folder_fails_each_writer_cleanly_and_keeps_earlier_results() {
    let dir = temp();
    let inputs = Inputs::make(dir.path());
    let Some(disk) = Tmpfs::mount(&dir.path().join("disk"), "8m") else {
        return;
    };
    let earlier = Earlier::make(disk.path(), &inputs);
    disk.remount_read_only();
    let writers = earlier.writers(&inputs, true);
    for (what, args) in &writers {
        let reason = "Read-only file system";
        fails_leaving_intact(&disk, &earlier, (what, args), reason, false);
    }
    eprintln!(
        "read-only folder: {} writers, each refused cleanly",
        writers.len()
    );
}

/// Results made before a fault, on the disk the fault is on: a finished run, an unfinished
/// one (stopped by Ctrl-C after a checkpoint), a model, a recording and a sweep.
struct Earlier {
    root: PathBuf,
    unfinished: PathBuf,
    snapshot: BTreeMap<PathBuf, Vec<u8>>,
}

impl Earlier {
    fn make(root: &Path, inputs: &Inputs) -> Earlier {
        let at = |name: &str| path(root, name);
        run_ok(&grid_train(&at("finished"), 20));
        run_ok(&inputs.affordances(&at("model.safetensors"), 0));
        run_ok(&inputs.record(&at("demo.rrd"), 0));
        run_ok(&sweep(&at("sweep"), "3x1", 1));
        let unfinished = root.join("unfinished");
        let mut child = Command::new(env!("CARGO_BIN_EXE_tabletop"))
            .args(physics_train(&at("unfinished")))
            .current_dir(env!("CARGO_MANIFEST_DIR"))
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        let started = Instant::now();
        while !unfinished.join("progress.json").exists() && started.elapsed().as_secs() < 60 {
            std::thread::sleep(Duration::from_millis(5));
        }
        Command::new("kill")
            .args(["-INT", &child.id().to_string()])
            .status()
            .unwrap();
        child.wait().unwrap();
        assert!(
            unfinished.join("progress.json").exists() && !unfinished.join("summary.json").exists(),
            "the run to resume finished before Ctrl-C"
        );
        let snapshot = files(root);
        Earlier {
            root: root.to_path_buf(),
            unfinished,
            snapshot,
        }
    }

    /// Every writer, onto the earlier results or beside them; with `force`, also those that
    /// replace a finished run or sweep (which, where they can write, remove its completion mark
    /// first by design).
    fn writers(&self, inputs: &Inputs, force: bool) -> Vec<(&'static str, Vec<String>)> {
        let at = |name: &str| path(&self.root, name);
        let mut writers = vec![
            ("train into a new folder", grid_train(&at("new"), 20)),
            (
                "train --resume",
                strings(&["train", "--resume", "--out", &at("unfinished")]),
            ),
            (
                "affordances train --force",
                inputs.affordances(&at("model.safetensors"), 3),
            ),
            ("record --force", inputs.record(&at("demo.rrd"), 3)),
            (
                "reproduce into a new folder",
                sweep(&at("new-sweep"), "3x1", 1),
            ),
        ];
        if force {
            let mut train = grid_train(&at("finished"), 20);
            train.push("--force".into());
            writers.push(("train --force over a finished run", train));
            let mut reproduce = sweep(&at("sweep"), "3x1", 1);
            reproduce.push("--force".into());
            writers.push(("reproduce --force over a finished sweep", reproduce));
        }
        writers
    }
}

/// Runs a writer that must fail with `reason`, and checks what it left on `disk`. Where there
/// is some room (`some_room`), a resume may have saved a newer checkpoint before the disk
/// filled: the unfinished run is then only checked to read whole.
fn fails_leaving_intact(
    disk: &Tmpfs,
    earlier: &Earlier,
    (what, args): (&str, &[String]),
    reason: &str,
    some_room: bool,
) {
    let out = run(args);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{what}: {stderr}");
    assert_eq!(stderr.trim_end().lines().count(), 1, "{what}: {stderr}");
    assert!(
        stderr.starts_with("error: ") && stderr.contains(reason),
        "{what}: {stderr}"
    );
    assert!(
        stderr.contains(&disk.path().display().to_string()),
        "{what}: names no file: {stderr}"
    );
    eprintln!("{what}: {}", stderr.trim_end());
    let left = dotfiles(disk.path());
    assert!(left.is_empty(), "{what} left {left:?}");
    let now = files(disk.path());
    for (name, bytes) in &earlier.snapshot {
        if some_room && name.starts_with("unfinished") {
            continue;
        }
        assert!(
            now.get(name) == Some(bytes),
            "{what}: {} changed",
            name.display()
        );
    }
    assert_whole(disk.path());
    for folder in ["new", "new-sweep"] {
        let done = ["summary.json", "report.json"].map(|f| disk.path().join(folder).join(f));
        assert!(
            done.iter().all(|f| !f.exists()),
            "{what}: {folder} reads as complete"
        );
    }
}

/// The dataset and the policy that `affordances train` and `record` read.
struct Inputs {
    data: String,
    policy: String,
}

impl Inputs {
    fn make(dir: &Path) -> Inputs {
        let data = path(dir, "inputs/data.csv");
        ok(&[
            "dataset",
            "--scene",
            "scenes/3x1.toml",
            "--episodes",
            "20",
            "--seed",
            "1",
            "--out",
            &data,
        ]);
        let policy = path(dir, "inputs/policy");
        run_ok(&grid_train(&policy, 20));
        Inputs {
            data,
            policy: path(Path::new(&policy), "q.bin"),
        }
    }

    /// A small feed-forward model trained into `out`, replacing what is there.
    fn affordances(&self, out: &str, seed: u64) -> Vec<String> {
        strings(&[
            "affordances",
            "train",
            "--model",
            "mlp",
            "--data",
            &self.data,
            "--steps",
            "600",
            "--seed",
            &seed.to_string(),
            "--force",
            "--out",
            out,
        ])
    }

    /// One episode of the policy recorded into `out`, replacing what is there.
    fn record(&self, out: &str, seed: u64) -> Vec<String> {
        strings(&[
            "record",
            "--scene",
            "scenes/3x1.toml",
            "--policy",
            &self.policy,
            "--episodes",
            "1",
            "--max-steps",
            "40",
            "--seed",
            &seed.to_string(),
            "--force",
            "--out",
            out,
        ])
    }
}

fn grid_train(out: &str, episodes: u32) -> Vec<String> {
    strings(&[
        "train",
        "--scene",
        "scenes/3x1.toml",
        "--episodes",
        &episodes.to_string(),
        "--out",
        out,
    ])
}

/// The best method on the physics backend, 3x1, a checkpoint after every episode.
fn physics_train(out: &str) -> Vec<String> {
    strings(&[
        "train",
        "--backend",
        "physics",
        "--scene",
        "scenes/3x1.toml",
        "--affordances",
        "oracle",
        "--best",
        "--episodes",
        "8",
        "--checkpoint-every",
        "1",
        "--eval-episodes",
        "1",
        "--seed",
        "5",
        "--out",
        out,
    ])
}

fn sweep(out: &str, sizes: &str, seeds: u32) -> Vec<String> {
    strings(&[
        "reproduce",
        "--sizes",
        sizes,
        "--seeds",
        &seeds.to_string(),
        "--learned",
        "none",
        "--threads",
        "1",
        "--out",
        out,
    ])
}

/// What a kill of `train` left, checked: every file reads whole; then `--resume` ends the run,
/// or says in one line that there is nothing to resume: killed before its first save, or after
/// its summary (then tidying the checkpoint a kill left before its removal). Unless killed
/// before its first save, the folder then holds the uninterrupted run's very files and nothing
/// of its checkpoints, lock or temporary files.
fn check_killed_train(point: u64, out: &str, whole: &str, tally: &mut Tally) {
    let folder = Path::new(out);
    assert_whole(folder);
    let finished = folder.join("summary.json").exists();
    let again = tabletop(&["train", "--resume", "--out", out]);
    let stderr = String::from_utf8_lossy(&again.stderr);
    if finished {
        assert!(
            stderr.contains("nothing to resume"),
            "kill point {point}: {stderr}"
        );
        tally.add("after the summary");
    } else if !again.status.success() {
        assert_eq!(stderr.trim_end().lines().count(), 1, "{stderr}");
        assert!(
            !folder.join("progress.json").exists(),
            "kill point {point}: a save it cannot resume: {stderr}"
        );
        tally.add("before the first save");
        return;
    } else {
        tally.add("resumed");
    }
    assert_same_files(point, whole, out);
}

/// `out` holds the files of `whole`, byte for byte, and nothing else (no checkpoint, lock or
/// temporary file).
fn assert_same_files(point: u64, whole: &str, out: &str) {
    let (expected, got) = (files(Path::new(whole)), files(Path::new(out)));
    let names = |m: &BTreeMap<PathBuf, Vec<u8>>| m.keys().cloned().collect::<Vec<_>>();
    assert_eq!(
        names(&got),
        names(&expected),
        "kill point {point}: other files"
    );
    for (name, bytes) in &expected {
        assert!(
            &got[name] == bytes,
            "kill point {point}: {} differs from the uninterrupted run's",
            name.display()
        );
    }
}

/// How far past an uninterrupted run's time the kill moments reach: about one in six falls after
/// the end, where the last writes and the clean-up are.
const SPAN: f64 = 1.2;

/// A command killed with SIGKILL at `points` moments spread over the life of an uninterrupted
/// run of it (timed here, into `dir/whole`): `points` equal slots over [`SPAN`] times that run
/// hold a moment each, at a pseudo-random place in the slot (a fixed sequence), so that kills
/// fall at start-up, mid-run, in the final writes and a few after the end. Each killed run
/// writes to its own `dir/killedK`, set up by `prepare` first (as the whole run's output is);
/// `check(K, out, whole)` then looks at what the kill left.
fn kill_at_moments(
    dir: &Path,
    points: u64,
    args: impl Fn(&str) -> Vec<String>,
    mut prepare: impl FnMut(&Path),
    mut check: impl FnMut(u64, &str, &str),
) {
    let whole = dir.join("whole");
    prepare(&whole);
    let started = Instant::now();
    run_ok(&args(&whole.display().to_string()));
    let took = started.elapsed();
    let mut x: u64 = 0x9e37_79b9_7f4a_7c15;
    for point in 0..points {
        x = x
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        let within = (x >> 11) as f64 / (1u64 << 53) as f64;
        let moment = took.mul_f64(SPAN * (point as f64 + within) / points as f64);
        let out = dir.join(format!("killed{point}"));
        prepare(&out);
        kill_after(&args(&out.display().to_string()), moment);
        check(
            point,
            &out.display().to_string(),
            &whole.display().to_string(),
        );
    }
    eprintln!(
        "uninterrupted run: {:.0} ms; {points} kill points over 0 to {:.0} ms",
        took.as_secs_f64() * 1e3,
        took.as_secs_f64() * SPAN * 1e3
    );
}

/// Runs `tabletop args`, and kills it with SIGKILL after `after`.
fn kill_after(args: &[String], after: Duration) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_tabletop"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    std::thread::sleep(after);
    child.kill().unwrap();
    child.wait().unwrap();
}

/// Counts of what the kill points met, by name.
#[derive(Default)]
struct Tally(BTreeMap<&'static str, u32>);

impl Tally {
    fn add(&mut self, what: &'static str) {
        *self.0.entry(what).or_default() += 1;
    }

    fn get(&self, what: &str) -> u32 {
        self.0.get(what).copied().unwrap_or(0)
    }
}

impl std::fmt::Display for Tally {
    fn fmt(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        let parts: Vec<String> = self
            .0
            .iter()
            .map(|(what, n)| format!("{n} {what}"))
            .collect();
        write!(f, "{}", parts.join(", "))
    }
}

/// Every file under `path` (or `path` itself, if there is one) reads whole, parsed as its kind;
/// the hidden files a killed process leaves (its lock, its temporary files) are not results and
/// are skipped, as is a mounted disk's filler.
fn assert_whole(path: &Path) {
    if !path.exists() {
        return;
    }
    if path.is_dir() {
        for entry in std::fs::read_dir(path).unwrap() {
            let entry = entry.unwrap();
            let name = entry.file_name().to_string_lossy().into_owned();
            if !name.starts_with('.') && name != FILLER {
                assert_whole(&entry.path());
            }
        }
        return;
    }
    if let Err(why) = parse_whole(path) {
        panic!("{} is not whole: {why}", path.display());
    }
}

fn parse_whole(path: &Path) -> Result<(), String> {
    let name = path.file_name().unwrap().to_string_lossy().into_owned();
    let bytes = read(path);
    let text = || String::from_utf8(bytes.clone()).map_err(|e| e.to_string());
    let ext = name.rsplit('.').next().unwrap_or("");
    match ext {
        _ if name == "progress.json" => {
            tabletop_runs::train::Progress::parse(&text()?, &name).map_err(|e| e.to_string())?;
        }
        _ if name == "config.toml" => {
            tabletop_runs::config::RunConfig::read(path).map_err(|e| e.to_string())?;
        }
        _ if name.ends_with("experience.bin") => {
            let config =
                tabletop_runs::config::RunConfig::read(&path.with_file_name("config.toml"))
                    .map_err(|e| e.to_string())?;
            let spec = config.spec(&config.loaded_scene().map_err(|e| e.to_string())?);
            tabletop_learn::Experience::from_bytes(
                &bytes,
                &spec.scene.grid,
                spec.method.techniques,
                spec.max_steps,
            )?;
        }
        _ if name.ends_with("affordances.bin") => {
            if bytes.len() < 8 {
                return Err("shorter than its length".into());
            }
        }
        _ if name.ends_with("q.bin") => {
            tabletop_learn::Checkpoint::from_bytes(&bytes).map_err(|e| e.to_string())?;
        }
        "json" => {
            serde_json::from_slice::<serde_json::Value>(&bytes).map_err(|e| e.to_string())?;
        }
        "csv" | "md" => {
            let text = text()?;
            if !text.ends_with('\n') {
                return Err("no final newline".into());
            }
            if ext == "csv" {
                let fields = |line: &str| line.split(',').count();
                let header = fields(text.lines().next().unwrap_or(""));
                if text.lines().any(|line| fields(line) != header) {
                    return Err("a row of another length".into());
                }
            }
        }
        "png" => {
            let iend = [0, 0, 0, 0, b'I', b'E', b'N', b'D', 0xae, 0x42, 0x60, 0x82];
            if !bytes.starts_with(b"\x89PNG\r\n\x1a\n") || !bytes.ends_with(&iend) {
                return Err("no PNG signature or no IEND chunk".into());
            }
        }
        "safetensors" if name.starts_with("frames-") => {
            tabletop_models::FrameShard::from_bytes(&bytes).map_err(|e| e.to_string())?;
        }
        "safetensors" => {
            tabletop_models::AffordanceModel::from_bytes(&bytes).map_err(|e| e.to_string())?;
        }
        "rrd" => {
            tabletop_record::read_recording(path).map_err(|e| e.to_string())?;
        }
        _ => return Err("a file of no known kind".into()),
    }
    Ok(())
}

/// Every file under `dir`, by its path inside it (a mounted disk's filler excluded).
fn files(dir: &Path) -> BTreeMap<PathBuf, Vec<u8>> {
    let mut found = BTreeMap::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(folder) = stack.pop() {
        for entry in std::fs::read_dir(&folder).unwrap() {
            let path = entry.unwrap().path();
            if path.is_dir() {
                stack.push(path);
            } else if path.file_name().unwrap() != FILLER {
                found.insert(path.strip_prefix(dir).unwrap().to_path_buf(), read(&path));
            }
        }
    }
    found
}

/// The hidden files under `dir` (locks, temporary files), by path inside it.
fn dotfiles(dir: &Path) -> Vec<PathBuf> {
    files(dir)
        .into_keys()
        .filter(|p| p.file_name().unwrap().to_string_lossy().starts_with('.'))
        .collect()
}

/// The names in `dir`.
fn names(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    names
}

/// Copies the files of `from` into `to` (made if missing).
fn copy_files(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for name in names(from) {
        std::fs::copy(from.join(&name), to.join(&name)).unwrap();
    }
}

fn read(path: &Path) -> Vec<u8> {
    std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

fn strings(args: &[&str]) -> Vec<String> {
    args.iter().map(|s| s.to_string()).collect()
}

fn run(args: &[String]) -> std::process::Output {
    tabletop(&args.iter().map(String::as_str).collect::<Vec<_>>())
}

fn run_ok(args: &[String]) -> String {
    ok(&args.iter().map(String::as_str).collect::<Vec<_>>())
}

/// The file that fills a mounted disk.
const FILLER: &str = "filler";

/// A tmpfs mounted on a test's folder, unmounted when dropped (a failed assertion included).
struct Tmpfs(PathBuf);

impl Tmpfs {
    /// A tmpfs of `size` (as `mount` takes it: `8m`) on `dir`. Mounting needs root: otherwise
    /// this says so and gives None, and the test checks nothing; as root it must mount.
    fn mount(dir: &Path, size: &str) -> Option<Tmpfs> {
        std::fs::create_dir_all(dir).unwrap();
        let mounted = Command::new("mount")
            .args(["-t", "tmpfs", "-o", &format!("size={size}"), "tmpfs"])
            .arg(dir)
            .stderr(Stdio::piped())
            .output();
        match mounted {
            Ok(out) if out.status.success() => Some(Tmpfs(dir.to_path_buf())),
            _ if !is_root() => {
                eprintln!(
                    "note: not root, so no tmpfs can be mounted: the full-disk and read-only checks are skipped (run the tests as root for them)"
                );
                None
            }
            Ok(out) => panic!(
                "as root, mount -t tmpfs failed: {}",
                String::from_utf8_lossy(&out.stderr)
            ),
            Err(e) => panic!("as root, mount cannot run: {e}"),
        }
    }

    fn path(&self) -> &Path {
        &self.0
    }

    fn remount_read_only(&self) {
        let status = Command::new("mount")
            .args(["-o", "remount,ro"])
            .arg(&self.0)
            .status()
            .unwrap();
        assert!(
            status.success(),
            "cannot remount {} read-only",
            self.0.display()
        );
    }

    /// Fills the disk but for about `free` bytes: zeros written until no more fit, then cut
    /// back. Returns the filler's path.
    fn fill(&self, free: u64) -> PathBuf {
        use std::io::Write;
        let path = self.0.join(FILLER);
        let mut file = std::fs::File::create(&path).unwrap();
        let block = vec![0u8; 64 << 10];
        let mut written = 0u64;
        loop {
            match file.write(&block) {
                Ok(0) => break,
                Ok(n) => written += n as u64,
                Err(e) if e.raw_os_error() == Some(28) => break,
                Err(e) => panic!("filling {}: {e}", path.display()),
            }
        }
        file.set_len(written.saturating_sub(free)).unwrap();
        path
    }
}

impl Drop for Tmpfs {
    fn drop(&mut self) {
        let unmounted = Command::new("umount").arg(&self.0).status();
        if !unmounted.is_ok_and(|s| s.success()) {
            // Busy: detach it now, the kernel frees it when the last user goes.
            let _ = Command::new("umount").arg("-l").arg(&self.0).status();
        }
    }
}

/// Whether this process runs as root (its effective user id, from `/proc/self/status`).
fn is_root() -> bool {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find_map(|l| l.strip_prefix("Uid:"))
                .and_then(|ids| ids.split_whitespace().nth(1).map(|e| e == "0"))
        })
        .unwrap_or(false)
}

/// `train --rerun FILE` writes its curves beside FILE under a temporary name and moves them into
/// place at the end: a run killed before that left the temporary file, which the next run with
/// the same FILE removes (a dead process's only; another file's stays).
#[test]
fn a_killed_runs_temporary_curves_are_removed_by_the_next_run() {
    let dir = temp();
    let dead = std::process::Command::new("true").spawn().unwrap();
    let pid = dead.id();
    let mut dead = dead;
    dead.wait().unwrap();
    let stale = dir.path().join(format!(".tmp-{pid}-curves.rrd"));
    let other = dir.path().join(format!(".tmp-{pid}-other.rrd"));
    std::fs::write(&stale, b"torn").unwrap();
    std::fs::write(&other, b"not ours").unwrap();
    let curves = path(dir.path(), "curves.rrd");
    let out = path(dir.path(), "run");
    ok(&[
        "train",
        "--scene",
        "scenes/3x1.toml",
        "--episodes",
        "5",
        "--rerun",
        &curves,
        "--out",
        &out,
    ]);
    assert!(!stale.exists(), "the stale curves are left");
    assert!(other.exists(), "another file's temporary was removed");
    assert!(dir.path().join("curves.rrd").exists());
}
