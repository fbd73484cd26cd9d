//! `tabletop check --figures`: the agreement of physics with the rules as the placement offset
//! and the cup's fragility grow, drawn so that a user sees where the primitives stop being
//! exact.

use std::path::Path;

use anyhow::Result;
use serde::Serialize;
use tabletop_grid::State;
use tabletop_report::{Curve, Figure, Stroke};
use tabletop_robot::{Agreement, Knob, WorldBuilder, sweep};

use crate::output::{write_atomic, write_png};

#[derive(Serialize)]
struct Point {
    value: f32,
    agreement: Agreement,
}

#[derive(Serialize)]
struct Sweeps {
    scene: String,
    states: usize,
    placement_m: Vec<Point>,
    fragility: Vec<Point>,
}

/// Sweeps both knobs over `states` and writes the two figures and their data into `dir`.
pub fn write(
    dir: &Path,
    builder: &WorldBuilder,
    states: &[State],
    seed: u64,
    scene: &str,
) -> Result<()> {
    std::fs::create_dir_all(dir)
        .map_err(|e| anyhow::anyhow!("cannot create {}: {e}", dir.display()))?;
    // From the cell's centre to just under half a cell (a centre must stay in its cell).
    let half = builder.physics.table.cell_size / 2.0;
    let placements: Vec<f32> = (0..=6)
        .map(|i| (half * i as f32 / 6.0).min(half - 1e-3))
        .collect();
    let fragilities = [0.0, 0.1, 0.2, 0.3, 0.4, 0.5];
    let by_placement = sweep(builder, states, seed, Knob::Placement, &placements);
    let by_fragility = sweep(builder, states, seed, Knob::Fragility, &fragilities);
    for (name, points, x_label, scale, title) in [
        (
            "placement",
            &by_placement,
            "largest placement offset (cm)",
            100.0,
            "agreement with the rules against placement",
        ),
        (
            "fragility",
            &by_fragility,
            "fragility range (± % of the breakage thresholds)",
            100.0,
            "agreement with the rules against fragility",
        ),
    ] {
        write_png(
            &dir.join(format!("agreement-{name}.png")),
            &figure(scene, title, x_label, scale, points),
            (900, 500),
        )?;
    }
    let data = Sweeps {
        scene: scene.to_string(),
        states: states.len(),
        placement_m: points(by_placement),
        fragility: points(by_fragility),
    };
    let json = serde_json::to_string_pretty(&data).expect("the sweep serializes");
    write_atomic(&dir.join("agreement-sweep.json"), json.as_bytes())
}

fn points(sweep: Vec<(f32, Agreement)>) -> Vec<Point> {
    sweep
        .into_iter()
        .map(|(value, agreement)| Point { value, agreement })
        .collect()
}

/// The agreement in all and per action, against the knob's value (times `scale`).
fn figure(
    scene: &str,
    title: &str,
    x_label: &str,
    scale: f64,
    points: &[(f32, Agreement)],
) -> Figure {
    let mut curves = vec![Curve {
        width: 3,
        ..Curve::line(
            "all actions",
            0,
            Stroke::Solid,
            points.iter().map(|(_, a)| 100.0 * a.total.rate()).collect(),
        )
    }];
    let actions: Vec<String> = points
        .first()
        .map(|(_, a)| a.by_action.keys().cloned().collect())
        .unwrap_or_default();
    for (i, action) in actions.iter().enumerate() {
        let values = points
            .iter()
            .map(|(_, a)| 100.0 * a.by_action[action].rate())
            .collect();
        curves.push(Curve::line(action.clone(), i + 1, Stroke::Dashed, values));
    }
    Figure {
        title: format!("{scene}: {title}"),
        x_label: x_label.into(),
        y_label: "agreement (%)".into(),
        curves,
        y_range: Some((0.0, 102.0)),
        x_values: Some(points.iter().map(|(v, _)| *v as f64 * scale).collect()),
    }
}
