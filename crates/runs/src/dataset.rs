//! The paper's affordance dataset as SARSA runs: one row per step.

use tabletop_grid::{Action, Grid, StateCode, Step};
use tabletop_learn::{EpisodeRecord, Observer};
use tabletop_models::{Dataset, Row};

/// Called after each episode of a dataset run.
pub type EpisodeHook = Box<dyn FnMut(&EpisodeRecord)>;

/// Collects the dataset as SARSA runs: each step a row, and the CSV text.
pub struct Rows {
    grid: Grid,
    pub csv: String,
    pub rows: Vec<Row>,
    episode: u32,
    step: u32,
    pub failed: u64,
    /// Called after each episode (a progress bar, say).
    on_episode: Option<EpisodeHook>,
}

impl Rows {
    pub fn new(grid: Grid, on_episode: Option<EpisodeHook>) -> Rows {
        Rows {
            grid,
            csv: format!("{}\n", Dataset::header()),
            rows: Vec::new(),
            episode: 0,
            step: 0,
            failed: 0,
            on_episode,
        }
    }

    pub fn dataset(&self) -> Dataset {
        Dataset {
            grid: self.grid,
            rows: self.rows.clone(),
            physical: Vec::new(),
        }
    }
}

impl Observer for Rows {
    fn on_step(&mut self, state: StateCode, action: Action, step: &Step) {
        let row = Row::of_step(state, action, step, self.episode, self.step);
        self.failed += row.failed as u64;
        self.csv += &row.csv_line(&self.grid, &step.info.effect.name());
        self.csv.push('\n');
        self.rows.push(row);
        self.step += 1;
    }

    fn on_episode(&mut self, record: &EpisodeRecord) {
        if let Some(on_episode) = &mut self.on_episode {
            on_episode(record);
        }
        self.episode += 1;
        self.step = 0;
    }
}
