//! The paper's affordance dataset as SARSA runs: one row per step.

use tabletop_grid::{Action, Grid, StateCode, Step};
use tabletop_learn::{EpisodeRecord, Observer};
use tabletop_models::{Dataset, Row};

/// Called after each episode of a dataset run.
pub type EpisodeHook = Box<dyn FnMut(&EpisodeRecord)>;

/// Where a dataset's next row sits: its episode and its step in it, and who hears of each
/// finished episode (a progress bar, say).
pub struct RowPlace {
    pub episode: u32,
    pub step: u32,
    on_episode: Option<EpisodeHook>,
}

impl RowPlace {
    pub fn new(episode: u32, on_episode: Option<EpisodeHook>) -> RowPlace {
        RowPlace {
            episode,
            step: 0,
            on_episode,
        }
    }

    /// The row of a step, the place moved on past it.
    pub fn row(&mut self, state: StateCode, action: Action, step: &Step) -> Row {
        let row = Row::of_step(state, action, step, self.episode, self.step);
        self.step += 1;
        row
    }

    pub fn end_episode(&mut self, record: &EpisodeRecord) {
        if let Some(on_episode) = &mut self.on_episode {
            on_episode(record);
        }
        self.episode += 1;
        self.step = 0;
    }
}

/// Collects the dataset as SARSA runs: each step a row, and the CSV text.
pub struct Rows {
    grid: Grid,
    pub csv: String,
    pub rows: Vec<Row>,
    place: RowPlace,
    pub failed: u64,
}

impl Rows {
    pub fn new(grid: Grid, on_episode: Option<EpisodeHook>) -> Rows {
        Rows {
            grid,
            csv: format!("{}\n", Dataset::header()),
            rows: Vec::new(),
            place: RowPlace::new(0, on_episode),
            failed: 0,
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
        let row = self.place.row(state, action, step);
        self.failed += row.failed as u64;
        self.csv += &row.csv_line(&self.grid, &step.info.effect.name());
        self.csv.push('\n');
        self.rows.push(row);
    }

    fn on_episode(&mut self, record: &EpisodeRecord) {
        self.place.end_episode(record);
    }
}
