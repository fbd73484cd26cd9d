//! The paper's affordance dataset, `(state, action) → (failed, next_state)`, one row per step
//! of a SARSA run, as `tabletop dataset` writes it and the models read it.

use std::collections::HashMap;
use std::fmt::Write as _;

use tabletop_grid::{Action, Effect, Grid, Object, StateCode, Step};

use crate::error::DatasetError;

/// The columns: the paper's four, decoded ones for people to read, where the row sits in its
/// episode (for models that read histories), and the table size.
pub const COLUMNS: [&str; 14] = [
    "state",
    "action",
    "failed",
    "next_state",
    "arm",
    "cup",
    "sponge",
    "held",
    "dirty",
    "action_name",
    "effect",
    "episode",
    "step",
    "table",
];

/// The columns a model reads; the others are for people.
const REQUIRED: [&str; 7] = [
    "state",
    "action",
    "failed",
    "next_state",
    "episode",
    "step",
    "table",
];

/// One step of experience.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Row {
    pub state: StateCode,
    pub action: Action,
    pub failed: bool,
    pub next_state: StateCode,
    pub episode: u32,
    pub step: u32,
}

impl Row {
    /// The row of a step from `state` by `action`, the `step`-th of episode `episode`.
    pub fn of_step(state: StateCode, action: Action, step: &Step, episode: u32, index: u32) -> Row {
        Row {
            state,
            action,
            failed: matches!(step.info.effect, Effect::Failed(_)),
            next_state: step.observation,
            episode,
            step: index,
        }
    }

    /// The row as a CSV line (no newline), with the decoded columns and `effect` for people.
    pub fn csv_line(&self, grid: &Grid, effect: &str) -> String {
        let s = grid.decode_fields(self.state);
        let held = match s.held {
            None => "none",
            Some(Object::Cup) => "cup",
            Some(Object::Sponge) => "sponge",
        };
        let dirty: String = (0..grid.cells() as u8)
            .map(|c| if s.is_dirty(c) { '1' } else { '0' })
            .collect();
        let mut line = String::new();
        let _ = write!(
            line,
            "{},{},{},{},{},{},{},{held},{dirty},{},{effect},{},{},{}x{}",
            self.state,
            self.action.index(),
            self.failed as u8,
            self.next_state,
            s.arm,
            s.cup,
            s.sponge,
            self.action.name(),
            self.episode,
            self.step,
            grid.width(),
            grid.height()
        );
        line
    }
}

/// What a dataset collected on the physics backend says of each row beyond the paper's
/// columns (`tabletop dataset --backend physics` writes them).
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Physical {
    /// Whether the rules say the step fails: the label the rules oracle gives.
    pub rules_failed: bool,
    /// What physically broke the cup (`struck by the sponge`…), empty when nothing broke.
    pub reason: String,
    /// The frame shard holding the row's camera frames, and the row's index in it.
    pub frame: Option<(String, u32)>,
}

/// The columns of a physical dataset after the paper's: the physics' reason, the rules' label,
/// the episode's variation draw, and where the row's frames are.
pub const PHYSICAL_COLUMNS: [&str; 16] = [
    "reason",
    "rules_failed",
    "cup_dx",
    "cup_dy",
    "cup_yaw",
    "sponge_dx",
    "sponge_dy",
    "sponge_yaw",
    "cup_mass",
    "sponge_mass",
    "cup_friction",
    "sponge_friction",
    "fragility",
    "arm_noise",
    "frame_file",
    "frame",
];

/// A whole dataset, for one table size.
#[derive(Clone, Debug)]
pub struct Dataset {
    pub grid: Grid,
    pub rows: Vec<Row>,
    /// Per row, when the dataset was collected on the physics backend; empty otherwise.
    pub physical: Vec<Physical>,
}

impl Dataset {
    pub fn header() -> String {
        COLUMNS.join(",")
    }

    /// Reads CSV text with at least the columns a model needs (in any order), checking every
    /// value against the table the `table` column names.
    pub fn parse(text: &str) -> Result<Dataset, DatasetError> {
        let mut lines = text.lines().enumerate();
        let header = lines.next().map(|(_, l)| l).unwrap_or("");
        let names: Vec<&str> = header.split(',').map(str::trim).collect();
        let mut at = HashMap::new();
        for required in REQUIRED {
            match names.iter().position(|n| *n == required) {
                Some(i) => {
                    at.insert(required, i);
                }
                None => {
                    return Err(DatasetError {
                        line: 1,
                        column: Some(required.into()),
                        message: format!(
                            "the column is missing: expected a header with {} (as `tabletop dataset` writes)",
                            REQUIRED.join(",")
                        ),
                    });
                }
            }
        }
        let column = |name: &str| names.iter().position(|n| *n == name);
        let physical_at = column("rules_failed").map(|rules| {
            (
                rules,
                column("reason"),
                column("frame_file").zip(column("frame")),
            )
        });
        let mut grid: Option<Grid> = None;
        let mut rows = Vec::new();
        let mut physical = Vec::new();
        for (index, line) in lines {
            let number = index + 1;
            if line.trim().is_empty() {
                continue;
            }
            let fields: Vec<&str> = line.split(',').collect();
            let field = |name: &'static str| -> Result<&str, DatasetError> {
                fields.get(at[name]).map(|f| f.trim()).ok_or(DatasetError {
                    line: number,
                    column: Some(name.into()),
                    message: format!(
                        "the row has {} fields, the header {}",
                        fields.len(),
                        names.len()
                    ),
                })
            };
            let bad = |name: &str, message: String| DatasetError {
                line: number,
                column: Some(name.into()),
                message,
            };
            let table = field("table")?;
            let this_grid = parse_table(table).ok_or_else(|| {
                bad(
                    "table",
                    format!("`{table}` is not a table size: expected WxH, such as 3x1"),
                )
            })?;
            let grid = *grid.get_or_insert(this_grid);
            if this_grid != grid {
                return Err(bad(
                    "table",
                    format!(
                        "`{table}` differs from the {}x{} of the rows before: a dataset holds one table size",
                        grid.width(),
                        grid.height()
                    ),
                ));
            }
            let state_of = |name: &'static str| -> Result<StateCode, DatasetError> {
                let text = field(name)?;
                let code = text.parse::<u64>().map_err(|_| {
                    bad(
                        name,
                        format!("`{text}` is not a state code: expected an integer"),
                    )
                })?;
                let code = StateCode(code);
                let state = grid
                    .decode(code)
                    .and_then(|s| grid.check(&s))
                    .map_err(|e| bad(name, format!("state {code} is out of range: {e}")));
                state.map(|_| code)
            };
            let state = state_of("state")?;
            let next_state = state_of("next_state")?;
            let action_text = field("action")?;
            let action = action_text
                .parse::<usize>()
                .ok()
                .filter(|&i| i < grid.action_count())
                .and_then(Action::from_index)
                .ok_or_else(|| {
                    bad(
                        "action",
                        format!(
                            "`{action_text}` is not an action index of a {}x{} table: expected 0 to {}",
                            grid.width(),
                            grid.height(),
                            grid.action_count() - 1
                        ),
                    )
                })?;
            let failed = match field("failed")? {
                "0" => false,
                "1" => true,
                other => return Err(bad("failed", format!("`{other}`: expected 0 or 1"))),
            };
            let count = |name: &'static str| -> Result<u32, DatasetError> {
                let text = field(name)?;
                text.parse::<u32>().map_err(|_| {
                    bad(
                        name,
                        format!("`{text}` is not a count: expected a non-negative integer"),
                    )
                })
            };
            rows.push(Row {
                state,
                action,
                failed,
                next_state,
                episode: count("episode")?,
                step: count("step")?,
            });
            if let Some((rules, reason, frame)) = physical_at {
                let text = |i: usize| fields.get(i).map_or("", |f| f.trim());
                let rules_failed = match text(rules) {
                    "0" => false,
                    "1" => true,
                    other => {
                        return Err(bad("rules_failed", format!("`{other}`: expected 0 or 1")));
                    }
                };
                let frame = match frame {
                    Some((file, index)) if !text(file).is_empty() => {
                        let i = text(index).parse::<u32>().map_err(|_| {
                            bad(
                                "frame",
                                format!(
                                    "`{}` is not a frame index: expected a non-negative integer",
                                    text(index)
                                ),
                            )
                        })?;
                        Some((text(file).to_string(), i))
                    }
                    _ => None,
                };
                physical.push(Physical {
                    rules_failed,
                    reason: reason.map(|r| text(r).to_string()).unwrap_or_default(),
                    frame,
                });
            }
        }
        let grid = grid.ok_or(DatasetError {
            line: 2,
            column: None,
            message: "the dataset has no rows".into(),
        })?;
        Ok(Dataset {
            grid,
            rows,
            physical,
        })
    }

    /// The rows cut into episodes: runs of consecutive rows of the same episode.
    pub fn episodes(&self) -> Vec<&[Row]> {
        self.rows
            .chunk_by(|a, b| a.episode == b.episode && b.step == a.step + 1)
            .collect()
    }

    /// Each (state, action) pair seen, with its label: failed if most of its rows failed (ties
    /// count as failed, the safer call). Sorted by state, then action.
    pub fn pairs(&self) -> Vec<(StateCode, Action, bool)> {
        let mut counts: HashMap<(StateCode, Action), (u32, u32)> = HashMap::new();
        for row in &self.rows {
            let c = counts.entry((row.state, row.action)).or_default();
            if row.failed {
                c.0 += 1;
            } else {
                c.1 += 1;
            }
        }
        let mut pairs: Vec<_> = counts
            .into_iter()
            .map(|((s, a), (failed, safe))| (s, a, failed >= safe))
            .collect();
        pairs.sort_by_key(|&(s, a, _)| (s, a.index()));
        pairs
    }
}

fn parse_table(text: &str) -> Option<Grid> {
    let (w, h) = text.split_once('x')?;
    Grid::new(w.parse().ok()?, h.parse().ok()?).ok()
}
