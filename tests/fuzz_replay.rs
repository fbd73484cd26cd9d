//! Replays, on stable, every input the fuzz targets keep: the seed corpora (`fuzz/corpus/`) and
//! each crash found and fixed (`fuzz/regressions/`), through the same checks the targets run
//! (`fuzz/checks.rs`): no panic, and what a reader accepts round-trips.

#[path = "../fuzz/checks.rs"]
mod checks;

use std::path::Path;

#[test]
fn every_saved_fuzz_input_passes_its_target() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("fuzz");
    let mut replayed = 0;
    for (name, check) in checks::TARGETS {
        for kind in ["corpus", "regressions"] {
            let Ok(entries) = std::fs::read_dir(root.join(kind).join(name)) else {
                continue;
            };
            let mut paths: Vec<_> = entries.map(|e| e.unwrap().path()).collect();
            paths.sort();
            for path in paths {
                let data = std::fs::read(&path).unwrap();
                let outcome = std::panic::catch_unwind(|| check(&data));
                assert!(outcome.is_ok(), "{name}: {} fails", path.display());
                replayed += 1;
            }
        }
    }
    // Every target has a seed corpus.
    for (name, _) in checks::TARGETS {
        assert!(
            root.join("corpus").join(name).is_dir(),
            "no seed corpus for {name}"
        );
    }
    assert!(replayed >= checks::TARGETS.len());
}
