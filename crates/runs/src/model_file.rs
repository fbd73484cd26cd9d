//! Learned affordance model files (`.safetensors`), read with the file named in any error.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, anyhow};
use tabletop_models::{AffordanceModel, TrainReport};
use tabletop_report::{Curve, Figure, Stroke};

use crate::output::{TempFile, draw_png};

pub fn read_model(path: &Path) -> Result<AffordanceModel> {
    let name = path.display();
    let bytes = std::fs::read(path).with_context(|| format!("model {name}: cannot read it"))?;
    AffordanceModel::from_bytes(&bytes).map_err(|e| anyhow!("model {name}: {e}"))
}

/// The model a run's method names: its file, with the method's caution (when set) as the
/// failure probability from which it calls a pair unsafe, in place of its own threshold.
pub fn read_method_model(path: &Path, caution: f64) -> Result<AffordanceModel> {
    let mut model = read_model(path)?;
    if caution > 0.0 {
        // Cautious: an answer of this much failure is not taken on trust.
        model.info.threshold = caution as f32;
    }
    Ok(model)
}

/// The loss curve's file beside the model: `model.safetensors` → `model.loss.png`.
pub fn loss_curve_path(model: &Path) -> PathBuf {
    model.with_extension("loss.png")
}

/// Writes a model file and its loss curve beside it: both under temporary names first, then
/// moved into place, the model last. A write that fails (a full disk) leaves both old files; a
/// kill leaves each file whole, and a new model always has its own curve beside it.
pub fn save_model(model: &AffordanceModel, out: &Path) -> Result<()> {
    let bytes = model.to_bytes()?;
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
        x_values: None,
    };
    let curve = loss_curve_path(out);
    let curve_file = TempFile::new(&curve);
    draw_png(&figure, curve_file.temp(), &curve, (900, 500))?;
    let model_file = TempFile::new(out);
    std::fs::write(model_file.temp(), &bytes)
        .with_context(|| format!("cannot write {}", out.display()))?;
    curve_file.commit()?;
    model_file.commit()
}
