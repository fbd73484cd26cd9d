//! What each fuzz target checks of one input: the reader never panics, and what it accepts
//! round-trips through the writer where one exists. Shared by the cargo-fuzz targets and by the
//! stable test that replays the saved crash inputs and the seed corpora (`tests/fuzz_replay.rs`).

#![allow(dead_code)]

use std::path::Path;

use tabletop_grid::{Grid, StateCode};
use tabletop_learn::{Checkpoint, Experience, Techniques};
use tabletop_models::{AffordanceModel, Dataset};
use tabletop_runs::RunConfig;
use tabletop_runs::train::Progress;

/// What a target checks of one input.
pub type Check = fn(&[u8]);

/// Every target, by name, as the fuzz binaries and the corpus folders are named.
pub const TARGETS: [(&str, Check); 10] = [
    ("scene_toml", scene_toml),
    ("urdf", urdf),
    ("checkpoint", checkpoint),
    ("experience", experience),
    ("model", model),
    ("dataset", dataset),
    ("progress", progress),
    ("config", config),
    ("state_code", state_code),
    ("run_file", run_file),
];

fn text(data: &[u8]) -> Option<&str> {
    std::str::from_utf8(data).ok()
}

/// A scene file, with its `[physics]` and `[robot]` tables: the world builder checks the arm
/// and the reach of every cell.
pub fn scene_toml(data: &[u8]) {
    let Some(text) = text(data) else { return };
    if let Ok(scene) = tabletop_runs::scene_file::parse("fuzz.toml", text) {
        let _ = scene.physics();
    }
}

/// A URDF through the arm loader: parsed, built into a rapier world, and its kinematic chain
/// to the tool point, as a scene's `[physics.arm] urdf` is.
pub fn urdf(data: &[u8]) {
    let Some(text) = text(data) else { return };
    let Ok(model) =
        tabletop_physics::ArmModel::from_str(text, "fuzz.urdf", Path::new("/nonexistent"))
    else {
        return;
    };
    let config = tabletop_physics::PhysicsConfig::default();
    if let Ok(world) = tabletop_physics::World::new(&config, 3, 1, &model, 1, 0) {
        let _ = tabletop_robot::ArmKinematics::new(&model, &config, &world);
    }
}

/// A Q-table checkpoint (`q.bin`): what is read is written back to the same table.
pub fn checkpoint(data: &[u8]) {
    let Ok(c) = Checkpoint::from_bytes(data) else {
        return;
    };
    let again = Checkpoint::from_bytes(&c.to_bytes()).expect("a written checkpoint reads back");
    assert_eq!(again.grid, c.grid);
    let bits = |c: &Checkpoint| -> Vec<(u64, Vec<u32>)> {
        c.q.rows()
            .into_iter()
            .map(|(s, row)| (s.0, row.iter().map(|v| v.to_bits()).collect()))
            .collect()
    };
    assert_eq!(bits(&again), bits(&c));
}

/// An experience file (`experience.bin`) for the table its header names: what is read is
/// written back byte for byte the second time.
pub fn experience(data: &[u8]) {
    let word = |i: usize| {
        data.get(i..i + 4)
            .map(|b| u32::from_le_bytes(b.try_into().unwrap()))
    };
    let (Some(w), Some(h)) = (word(12), word(16)) else {
        return;
    };
    let Ok(grid) = Grid::new(w, h) else { return };
    let Ok(e) = Experience::from_bytes(data, &grid, Techniques::BEST, 100) else {
        return;
    };
    let bytes = e.to_bytes(&grid);
    let again = Experience::from_bytes(&bytes, &grid, Techniques::BEST, 100)
        .expect("a written experience reads back");
    assert_eq!(again.to_bytes(&grid), bytes);
}

/// A learned model (`.safetensors`): read, asked about a few pairs, written back to the same
/// bytes once normalised.
pub fn model(data: &[u8]) {
    let Ok(m) = AffordanceModel::from_bytes(data) else {
        return;
    };
    let grid = m.grid();
    let pairs: Vec<_> = (0..grid.state_count().min(4))
        .map(|s| (StateCode(s), tabletop_grid::Action::GoLeft))
        .collect();
    let _ = m.predict_unsafe(&pairs);
    let Ok(bytes) = m.to_bytes() else { return };
    let again = AffordanceModel::from_bytes(&bytes).expect("a written model reads back");
    assert_eq!(again.to_bytes().expect("it writes again"), bytes);
}

/// A dataset (`tabletop dataset`'s CSV): what is read is written and read back to the same rows.
pub fn dataset(data: &[u8]) {
    let Some(text) = text(data) else { return };
    let Ok(d) = Dataset::parse(text) else { return };
    let mut csv = Dataset::header();
    for row in &d.rows {
        csv.push('\n');
        csv.push_str(&row.csv_line(&d.grid, "none"));
    }
    let again = Dataset::parse(&csv).expect("a written dataset reads back");
    assert_eq!(again.rows, d.rows);
    if !d.rows.is_empty() {
        assert_eq!(again.grid, d.grid);
    }
}

/// A resume state (`progress.json`): what is read is written back to the same state.
pub fn progress(data: &[u8]) {
    let Some(text) = text(data) else { return };
    let Ok(p) = Progress::parse(text, "progress.json") else {
        return;
    };
    let again = Progress::parse(&p.to_json(), "progress.json").expect("it reads back");
    assert_eq!(again, p);
}

/// A run's `config.toml` (the file `--resume` starts from): what is read is written back to
/// the same text the second time.
pub fn config(data: &[u8]) {
    let Some(text) = text(data) else { return };
    let Ok((c, _)) = RunConfig::parse(text, "config.toml") else {
        return;
    };
    let toml = c.to_toml();
    let (again, _) = RunConfig::parse(&toml, "config.toml").expect("a written config reads back");
    assert_eq!(again.to_toml(), toml);
}

/// The state decoder: a table size and a code; a code that decodes encodes back to itself.
pub fn state_code(data: &[u8]) {
    let (Some(&w), Some(&h), Some(code)) = (data.first(), data.get(1), data.get(2..10)) else {
        return;
    };
    let Ok(grid) = Grid::new(w as u32, h as u32) else {
        return;
    };
    let code = StateCode(u64::from_le_bytes(code.try_into().unwrap()));
    // Decoding checks the fields, not reachability (Table III counts every code).
    if let Ok(state) = grid.decode(code) {
        assert_eq!(grid.encode(&state), code);
        let _ = grid.check(&state);
    }
}

/// A shard's run file (`runs/NNNNN.json`): what is read is written back to the same digest.
pub fn run_file(data: &[u8]) {
    let Some(text) = text(data) else { return };
    let Some(key) = text
        .split("\"key\":\"")
        .nth(1)
        .and_then(|rest| rest.split('"').next())
    else {
        return;
    };
    let Some(digest) = tabletop_runs::sweep::parse_run(text, key) else {
        return;
    };
    let again = tabletop_runs::sweep::parse_run(&tabletop_runs::sweep::run_text(key, &digest), key);
    assert_eq!(again, Some(digest));
}
