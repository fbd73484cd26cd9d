pub mod affordances;
pub mod affordances_eval;
pub mod bench;
pub mod bench_camera;
pub mod bench_camera_model;
pub mod check;
pub mod check_sweep;
pub mod dataset;
pub mod docs;
pub mod eval;
pub mod record;
pub mod render;
pub mod reproduce;
pub mod states;
pub mod train;

use anyhow::{Result, anyhow};
use tabletop_grid::Grid;

/// Parses `WxH`, such as `3x1`.
pub fn parse_size(s: &str) -> Result<Grid> {
    let bad = || anyhow!("table size `{s}` is not WxH, such as 3x1 or 2x2");
    let (w, h) = s.split_once('x').ok_or_else(bad)?;
    let (w, h) = (w.parse().map_err(|_| bad())?, h.parse().map_err(|_| bad())?);
    Grid::new(w, h).map_err(|e| anyhow!("table size `{s}`: {e}"))
}
