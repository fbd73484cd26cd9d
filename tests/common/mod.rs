//! Helpers of the command-line tests.
#![allow(dead_code)]

use std::path::Path;
use std::process::{Command, Output};

pub fn tabletop(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_tabletop"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("tabletop runs")
}

pub fn ok(args: &[&str]) -> String {
    let out = tabletop(args);
    assert!(
        out.status.success(),
        "tabletop {args:?} failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).unwrap()
}

/// Runs a command that must fail on bad input: exit status 2 and one error line naming `needle`.
pub fn refused(args: &[&str], needle: &str) {
    let out = tabletop(args);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "tabletop {args:?}: {stderr}");
    assert_eq!(stderr.trim_end().lines().count(), 1, "one line: {stderr}");
    assert!(stderr.starts_with("error: "), "{stderr}");
    assert!(stderr.contains(needle), "`{needle}` not in: {stderr}");
}

pub fn temp() -> tempfile::TempDir {
    tempfile::tempdir().unwrap()
}

pub fn path(dir: &Path, name: &str) -> String {
    dir.join(name).display().to_string()
}
