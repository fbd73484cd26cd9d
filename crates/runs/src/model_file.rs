//! Learned affordance model files (`.safetensors`), read with the file named in any error.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, anyhow};
use tabletop_models::{AffordanceModel, TrainReport};
use tabletop_report::{Curve, Figure, Stroke};

use crate::output::{write_atomic, write_atomic_with};

pub fn read_model(path: &Path) -> Result<AffordanceModel> {
    let name = path.display();
    let bytes = std::fs::read(path).with_context(|| format!("model {name}: cannot read it"))?;
    AffordanceModel::from_bytes(&bytes).map_err(|e| anyhow!("model {name}: {e}"))
}

/// The loss curve's file beside the model: `model.safetensors` → `model.loss.png`.
pub fn loss_curve_path(model: &Path) -> PathBuf {
    model.with_extension("loss.png")
}

/// Writes a model file and its loss curve beside it.
pub fn save_model(model: &AffordanceModel, out: &Path) -> Result<()> {
    write_atomic(out, &model.to_bytes()?)?;
    let report: TrainReport = serde_json::from_value(model.info.training.clone())?;
    let figure = Figure {
        title: format!(
            "{} on a {}x{} table: training loss",
            model.kind().name(),
            model.info.width,
            model.info.height
        ),
        x_label: format!("step / {}", report.loss_every),
        y_label: "loss".into(),
        curves: vec![Curve::line(
            "loss",
            0,
            Stroke::Solid,
            report.losses.iter().map(|&l| l as f64).collect(),
        )],
        y_range: None,
    };
    let curve = loss_curve_path(out);
    write_atomic_with(&curve, |temp| {
        figure
            .save_png(temp, 900, 500)
            .map_err(|e| anyhow!("cannot draw {}: {e}", curve.display()))
    })
}
