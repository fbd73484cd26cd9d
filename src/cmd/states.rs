//! `tabletop states`: the paper's Table III.

use anyhow::Result;
use clap::Args;
use serde::Serialize;
use tabletop_report::{Table, thousands};

use super::parse_size;
use crate::scene_file::PAPER_SCENES;

#[derive(Args)]
pub struct StatesArgs {
    /// Table sizes as WxH, comma separated; the paper's seven by default.
    #[arg(long, value_delimiter = ',')]
    sizes: Option<Vec<String>>,
    /// Print JSON instead of a table.
    #[arg(long)]
    json: bool,
}

#[derive(Serialize)]
struct Row {
    size: String,
    width: u32,
    height: u32,
    cells: u32,
    actions: usize,
    states: u64,
    pairs: u64,
}

pub fn run(args: StatesArgs) -> Result<()> {
    let sizes = args
        .sizes
        .unwrap_or_else(|| PAPER_SCENES.iter().map(|(n, _)| n.to_string()).collect());
    let rows = sizes
        .iter()
        .map(|s| {
            let grid = parse_size(s)?;
            Ok(Row {
                size: s.clone(),
                width: grid.width(),
                height: grid.height(),
                cells: grid.cells(),
                actions: grid.action_count(),
                states: grid.state_count(),
                pairs: grid.pair_count(),
            })
        })
        .collect::<Result<Vec<_>>>()?;
    if args.json {
        outln!("{}", serde_json::to_string_pretty(&rows)?);
    } else {
        let mut t = Table::new(["Dimensions", "Total states", "Total (state, action) pairs"]);
        for r in &rows {
            t.row([r.size.clone(), thousands(r.states), thousands(r.pairs)]);
        }
        outln!("{}", t.render().trim_end());
    }
    Ok(())
}
