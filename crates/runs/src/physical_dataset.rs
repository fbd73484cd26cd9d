//! A physical dataset in its folder, collected as SARSA runs on the physics backend:
//! - `index.csv`: one row per step, the paper's columns, then what the physics decided (the
//!   breakage check's reason), the rules' label of the same step, the episode's variation draw,
//!   and where the row's camera frames are ([`PHYSICAL_COLUMNS`]);
//! - `frames-EEEEEE.safetensors`: the frames each row's action was chosen from, one shard per
//!   checkpoint, named by its first episode ([`FrameShard`] says the layout);
//! - `collection.json`: the cameras and images it keeps, and how often it saves;
//!   `dataset.json` once it is complete;
//! - `run/`: the SARSA run that collects it, from whose checkpoints it resumes.
//!
//! Each file is written atomically, shards and `index.csv` before the checkpoint that counts
//! them: a dataset killed at any moment resumes to the bytes of one never interrupted.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, anyhow, bail};
use serde::{Deserialize, Serialize};
use tabletop_grid::{Action, Grid, StateCode, Step};
use tabletop_learn::{EpisodeRecord, Observer};
use tabletop_models::{CameraSpec, Dataset, FrameShard, FramedDataset, PHYSICAL_COLUMNS};
use tabletop_physics::Draw;

use crate::dataset::{EpisodeHook, RowPlace};
use crate::output::write_atomic;
use crate::sensing::SharedSight;
use crate::train::RunObserver;

pub const INDEX_FILE: &str = "index.csv";
pub const COLLECTION_FILE: &str = "collection.json";
pub const MANIFEST_FILE: &str = "dataset.json";
pub const RUN_DIR: &str = "run";

/// `collection.json`: what the dataset senses with, and how often it saves (a resumed dataset
/// saves at the same episodes, so that its shards are the uninterrupted one's).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Collection {
    pub cameras: Vec<CameraSpec>,
    /// The name of each segmentation id.
    pub segments: Vec<String>,
    pub checkpoint_every: u32,
}

/// `dataset.json`: a complete dataset's figures.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    pub scene: String,
    pub size: String,
    pub episodes: u32,
    pub rows: u64,
    /// Rows whose step failed, by the physics.
    pub failed: u64,
    /// Rows where the physics and the rules disagree on failure.
    pub disagreements: u64,
    pub variation: String,
    pub cameras: Vec<CameraSpec>,
    pub shards: Vec<String>,
}

/// The shard file of the frames from `first_episode` on.
pub fn shard_name(first_episode: u32) -> String {
    format!("frames-{first_episode:06}.safetensors")
}

fn shard_episode(name: &str) -> Option<u32> {
    name.strip_prefix("frames-")?
        .strip_suffix(".safetensors")?
        .parse()
        .ok()
}

/// The header of `index.csv`.
pub fn index_header() -> String {
    format!("{},{}", Dataset::header(), PHYSICAL_COLUMNS.join(","))
}

/// Collects a physical dataset as SARSA runs.
pub struct PhysicalRows {
    dir: PathBuf,
    grid: Grid,
    sight: SharedSight,
    collection: Collection,
    /// `index.csv` so far, one line per row, with the row's episode.
    lines: Vec<(u32, String)>,
    /// Frames of the rows since the last checkpoint.
    shard: FrameShard,
    shard_first_episode: u32,
    /// The shards written, in order.
    shards: Vec<String>,
    place: RowPlace,
    pub failed: u64,
    pub disagreements: u64,
}

impl PhysicalRows {
    /// A dataset in `dir` from episode `done_before` on: the rows and shards of earlier
    /// episodes are kept from the folder, anything written past them removed.
    pub fn open(
        dir: &Path,
        grid: Grid,
        sight: SharedSight,
        collection: Collection,
        done_before: u32,
        on_episode: Option<EpisodeHook>,
    ) -> Result<PhysicalRows> {
        let mut lines = Vec::new();
        let (mut failed, mut disagreements) = (0, 0);
        let index = dir.join(INDEX_FILE);
        if done_before > 0 {
            let text = std::fs::read_to_string(&index).with_context(|| {
                format!("cannot read {}: the dataset's rows so far", index.display())
            })?;
            // The dataset's own reader checks every value; the lines are kept as written.
            let dataset =
                Dataset::parse(&text).map_err(|e| anyhow!("dataset {}: {e}", index.display()))?;
            let lines_of = text.lines().skip(1).filter(|l| !l.trim().is_empty());
            for ((row, physical), line) in dataset.rows.iter().zip(&dataset.physical).zip(lines_of)
            {
                if row.episode < done_before {
                    failed += row.failed as u64;
                    disagreements += (row.failed != physical.rules_failed) as u64;
                    lines.push((row.episode, line.to_string()));
                }
            }
        }
        let mut shards = Vec::new();
        let entries =
            std::fs::read_dir(dir).with_context(|| format!("cannot list {}", dir.display()))?;
        for entry in entries.flatten() {
            let name = entry.file_name().to_string_lossy().into_owned();
            match shard_episode(&name) {
                Some(e) if e < done_before => shards.push(name),
                Some(_) => std::fs::remove_file(entry.path())
                    .with_context(|| format!("cannot remove {}", entry.path().display()))?,
                None => {}
            }
        }
        shards.sort();
        let shard = FrameShard::new(
            lines.len() as u64,
            collection.cameras.clone(),
            collection.segments.clone(),
        );
        Ok(PhysicalRows {
            dir: dir.to_path_buf(),
            grid,
            sight,
            collection,
            lines,
            shard,
            shard_first_episode: done_before,
            shards,
            place: RowPlace::new(done_before, on_episode),
            failed,
            disagreements,
        })
    }

    pub fn rows(&self) -> u64 {
        self.lines.len() as u64
    }

    pub fn shards(&self) -> &[String] {
        &self.shards
    }

    /// Writes the frames since the last checkpoint as a shard, then `index.csv`.
    fn save(&mut self, episodes: u32) -> Result<()> {
        if !self.collection.cameras.is_empty() && self.shard.rows > 0 {
            let name = shard_name(self.shard_first_episode);
            write_atomic(&self.dir.join(&name), &self.shard.to_bytes()?)?;
            self.shards.push(name);
        }
        self.shard = FrameShard::new(
            self.lines.len() as u64,
            self.collection.cameras.clone(),
            self.collection.segments.clone(),
        );
        self.shard_first_episode = episodes;
        let mut text = index_header();
        text.push('\n');
        for (_, line) in &self.lines {
            text += line;
            text.push('\n');
        }
        write_atomic(&self.dir.join(INDEX_FILE), text.as_bytes())
    }

    /// The physical columns of a row: the reason, the rules' label, the draw, its frame.
    fn physical_fields(&self, rules_failed: bool, draw: Option<&Draw>, reason: &str) -> String {
        let draw = draw.cloned().unwrap_or_else(Draw::none);
        let noise = draw.arm_noise.iter().fold(0.0f32, |m, x| m.max(x.abs()));
        let frame = if self.collection.cameras.is_empty() {
            ",".to_string()
        } else {
            format!(
                "{},{}",
                shard_name(self.shard_first_episode),
                self.shard.rows
            )
        };
        format!(
            "{},{},{:.5},{:.5},{:.5},{:.5},{:.5},{:.5},{:.5},{:.5},{:.5},{:.5},{:.5},{:.5},{frame}",
            reason.replace(',', ";"),
            rules_failed as u8,
            draw.cup_offset[0],
            draw.cup_offset[1],
            draw.cup_yaw,
            draw.sponge_offset[0],
            draw.sponge_offset[1],
            draw.sponge_yaw,
            draw.cup_mass,
            draw.sponge_mass,
            draw.cup_friction,
            draw.sponge_friction,
            draw.fragility,
            noise,
        )
    }
}

impl Observer for PhysicalRows {
    fn on_step(&mut self, state: StateCode, action: Action, step: &Step) {
        let episode = self.place.episode;
        let row = self.place.row(state, action, step);
        let rules_failed = self
            .grid
            .decode(state)
            .map(|s| !self.grid.safe_actions(&s).contains(action))
            .unwrap_or(false);
        let sight = self.sight.clone();
        let sight = sight.lock();
        let reason = sight.breakage.clone().unwrap_or_default();
        let mut line = row.csv_line(&self.grid, &step.info.effect.name());
        line.push(',');
        line += &self.physical_fields(rules_failed, sight.draw.as_ref(), &reason);
        for (frames, frame) in self.shard.frames.iter_mut().zip(&sight.before) {
            frames.rgb.extend_from_slice(&frame.rgb);
            frames.depth.extend_from_slice(&frame.depth);
            frames.segmentation.extend_from_slice(&frame.segmentation);
        }
        if !self.collection.cameras.is_empty() {
            self.shard.rows += 1;
        }
        self.failed += row.failed as u64;
        self.disagreements += (row.failed != rules_failed) as u64;
        self.lines.push((episode, line));
    }

    fn on_episode(&mut self, record: &EpisodeRecord) {
        self.place.end_episode(record);
    }
}

impl RunObserver for PhysicalRows {
    fn before_checkpoint(&mut self, episodes: u32) -> Result<()> {
        self.save(episodes)
    }
}

/// Reads `collection.json` of the dataset in `dir`.
pub fn read_collection(dir: &Path) -> Result<Collection> {
    let path = dir.join(COLLECTION_FILE);
    let text = std::fs::read_to_string(&path)
        .with_context(|| format!("cannot read {}", path.display()))?;
    serde_json::from_str(&text).map_err(|e| anyhow!("{}: not valid: {e}", path.display()))
}

/// A physical dataset read back whole: its rows (with their physical columns) and its frames.
pub struct PhysicalDataset {
    pub dataset: Dataset,
    pub collection: Collection,
    pub shards: Vec<FrameShard>,
}

impl PhysicalDataset {
    /// Its rows with their frames, as the models read them.
    pub fn framed(&self) -> FramedDataset<'_> {
        FramedDataset {
            dataset: &self.dataset,
            shards: &self.shards,
        }
    }

    /// Reads the dataset in `dir` (its `index.csv` and every shard it names), naming the file
    /// in any error.
    pub fn read(dir: &Path) -> Result<PhysicalDataset> {
        let index = dir.join(INDEX_FILE);
        if !index.exists() {
            bail!(
                "{}: not a physical dataset (no {INDEX_FILE}): expected a folder written by `tabletop dataset --backend physics`",
                dir.display()
            );
        }
        let text = std::fs::read_to_string(&index)
            .with_context(|| format!("dataset {}: cannot read it", index.display()))?;
        let dataset =
            Dataset::parse(&text).map_err(|e| anyhow!("dataset {}: {e}", index.display()))?;
        let collection = read_collection(dir)?;
        let mut names: Vec<&str> = dataset
            .physical
            .iter()
            .filter_map(|p| p.frame.as_ref().map(|(f, _)| f.as_str()))
            .collect();
        names.dedup();
        let mut shards = Vec::with_capacity(names.len());
        for name in names {
            let path = dir.join(name);
            let bytes = std::fs::read(&path)
                .with_context(|| format!("dataset {}: cannot read {name}", dir.display()))?;
            let shard =
                FrameShard::from_bytes(&bytes).map_err(|e| anyhow!("{}: {e}", path.display()))?;
            if shard.cameras != collection.cameras {
                bail!(
                    "{}: its cameras differ from {COLLECTION_FILE}'s",
                    path.display()
                );
            }
            shards.push(shard);
        }
        Ok(PhysicalDataset {
            dataset,
            collection,
            shards,
        })
    }
}
