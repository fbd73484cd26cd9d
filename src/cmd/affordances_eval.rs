//! `tabletop affordances eval`: a model's scores on a dataset, against the rules' labels and,
//! on a physical dataset, against the physics' row by row.

use std::fmt::Write as _;
use std::path::PathBuf;

use anyhow::{Result, anyhow, bail};
use clap::Args;
use serde::Serialize;
use tabletop_models::{
    AffordanceModel, Confusion, Evaluation, ModelKind, PhysicalScore, RowPart, StateSplit,
    TrainReport, evaluate, row_probabilities, rules_rows, score_rows, unsafe_from,
};
use tabletop_report::Table;
use tabletop_runs::output::write_atomic;
use tabletop_runs::physical_dataset::PhysicalDataset;

use super::affordances::{read_dataset, read_model, threshold_ok};

#[derive(Args)]
pub struct EvalArgs {
    /// A model file written by `tabletop affordances train`.
    #[arg(long)]
    model: PathBuf,
    /// A dataset of the model's table size; its held-out states are the model's (the split
    /// saved in the model), unless --test-fraction or --split-seed say otherwise.
    #[arg(long)]
    data: PathBuf,
    #[arg(long)]
    test_fraction: Option<f64>,
    #[arg(long)]
    split_seed: Option<u64>,
    /// Override the model's threshold.
    #[arg(long)]
    threshold: Option<f32>,
    #[arg(long)]
    json: bool,
    /// Also write each row's probability of failing, its part of the split and its labels to
    /// this CSV (rows in the dataset's order: `row` is the line of its index, from 0).
    #[arg(long)]
    rows: Option<PathBuf>,
}

/// The model's and the rules' scores against a physical dataset's labels.
pub fn physical_scores(
    model: &AffordanceModel,
    data: &PhysicalDataset,
    split: StateSplit,
    predicted_unsafe: &[bool],
) -> Vec<(String, PhysicalScore)> {
    let mut scores = vec![(
        format!("{} model", model.kind().name()),
        score_rows(&data.dataset, split, predicted_unsafe),
    )];
    if let Some(rules) = rules_rows(&data.dataset) {
        scores.push(("the rules".into(), score_rows(&data.dataset, split, &rules)));
    }
    scores
}

/// One line per row: its part of the split, the physics' and the rules' labels, the model's
/// probability and verdict.
fn row_table(
    data: &PhysicalDataset,
    split: StateSplit,
    probabilities: &[f32],
    predicted_unsafe: &[bool],
) -> String {
    let mut out =
        String::from("row,episode,step,part,failed,rules_failed,probability,predicted_unsafe\n");
    let rows = data
        .dataset
        .rows
        .iter()
        .zip(probabilities)
        .zip(predicted_unsafe);
    for (i, ((row, &p), predicted)) in rows.enumerate() {
        let rules = data.dataset.physical.get(i).map(|ph| ph.rules_failed);
        let _ = writeln!(
            out,
            "{i},{},{},{},{},{},{p},{}",
            row.episode,
            row.step,
            RowPart::of(split, row).name(),
            row.failed,
            rules.map(|r| r.to_string()).unwrap_or_default(),
            predicted
        );
    }
    out
}

/// Rows of each source's score: held-out states, held-out draws, training, and the rows where
/// the rules are wrong.
pub fn physical_table(scores: &[(String, PhysicalScore)]) -> Table {
    let mut table = Table::new([
        "source",
        "rows of",
        "rows",
        "accuracy",
        "precision (unsafe)",
        "recall (unsafe)",
    ]);
    for (name, s) in scores {
        for (part, c) in [
            ("held-out states", s.held_out_states),
            ("held-out draws", s.held_out_draws),
            ("training", s.training),
            ("the rules wrong", s.rules_wrong),
            ("the rules wrong, held out", s.rules_wrong_held_out),
        ] {
            table.row([
                name.clone(),
                part.to_string(),
                c.total().to_string(),
                format!("{:.1}%", 100.0 * c.accuracy()),
                format!("{:.1}%", 100.0 * c.precision()),
                format!("{:.1}%", 100.0 * c.recall()),
            ]);
        }
    }
    table
}

#[derive(Serialize)]
struct EvalJson<'a> {
    model: String,
    kind: &'static str,
    /// What the model reads: the state, or its cameras and their images.
    reads: String,
    table: String,
    data: String,
    threshold: f32,
    split: StateSplit,
    held_out_states: Option<usize>,
    training_states: Option<usize>,
    rows: Vec<RowJson<'a>>,
    /// On a physical dataset: each source against the physics' labels, row by row.
    #[serde(skip_serializing_if = "Option::is_none")]
    physical: Option<Vec<PhysicalJson>>,
}

#[derive(Serialize)]
struct PhysicalJson {
    source: String,
    held_out_states: RowsJson,
    held_out_draws: RowsJson,
    training: RowsJson,
    all_rows: RowsJson,
    /// Rows where the rules and the physics disagree (and those of them held out).
    rules_wrong: RowsJson,
    rules_wrong_held_out: RowsJson,
}

#[derive(Serialize)]
struct RowsJson {
    rows: u64,
    accuracy: f64,
    precision: f64,
    recall: f64,
    confusion: Confusion,
}

impl RowsJson {
    fn of(c: Confusion) -> RowsJson {
        RowsJson {
            rows: c.total(),
            accuracy: c.accuracy(),
            precision: c.precision(),
            recall: c.recall(),
            confusion: c,
        }
    }
}

#[derive(Serialize)]
struct RowJson<'a> {
    name: &'a str,
    pairs: u64,
    accuracy: f64,
    precision: f64,
    recall: f64,
    confusion: Confusion,
}

/// The rows of an evaluation: held-out, training and all states.
pub fn evaluation_rows(e: &Evaluation) -> Vec<(&'static str, Confusion)> {
    vec![
        ("held-out states (dataset)", e.held_out),
        ("training states (dataset)", e.training),
        ("every reachable state (rules)", e.all_states),
    ]
}

pub fn run_eval(args: EvalArgs) -> Result<()> {
    let mut model = read_model(&args.model)?;
    let dataset = read_dataset(&args.data)?;
    // A camera model reads frames, which any table gives; a state model reads its table's codes.
    let grid = dataset.grid;
    if model.kind() != ModelKind::Cnn && model.grid() != grid {
        bail!(
            "model {} is for a {}x{} table, but dataset {} is {}x{}: pass a dataset of the same size",
            args.model.display(),
            model.grid().width(),
            model.grid().height(),
            args.data.display(),
            grid.width(),
            grid.height()
        );
    }
    if let Some(t) = args.threshold {
        threshold_ok(t)?;
        model.info.threshold = t;
    }
    let trained: Option<TrainReport> = serde_json::from_value(model.info.training.clone()).ok();
    let mut split = trained.map(|r| r.config.split).unwrap_or_default();
    if let Some(f) = args.test_fraction {
        split.test_fraction = f;
    }
    if let Some(s) = args.split_seed {
        split.seed = s;
    }
    if !(split.test_fraction > 0.0 && split.test_fraction < 1.0) {
        bail!(
            "--test-fraction {} is out of range: expected a number in (0, 1)",
            split.test_fraction
        );
    }
    let physical = if dataset.physical.is_empty() {
        None
    } else {
        let data = if let Some(network) = model.cnn_config() {
            let data = PhysicalDataset::read(&args.data)?;
            data.framed().cameras_read(network).map_err(|e| {
                anyhow!(
                    "model {} on dataset {}: {e}",
                    args.model.display(),
                    args.data.display()
                )
            })?;
            data
        } else {
            // A state model needs no frames.
            PhysicalDataset {
                dataset: dataset.clone(),
                collection: Default::default(),
                shards: Vec::new(),
            }
        };
        let probabilities = row_probabilities(&model, &data.framed())?;
        let predicted = unsafe_from(&model, &probabilities);
        if let Some(path) = &args.rows {
            let table = row_table(&data, split, &probabilities, &predicted);
            write_atomic(path, table.as_bytes())?;
        }
        Some(physical_scores(&model, &data, split, &predicted))
    };
    if model.kind() == ModelKind::Cnn && physical.is_none() {
        bail!(
            "model {} reads camera frames: evaluate it on a physical dataset's folder (`tabletop dataset --backend physics --cameras`)",
            args.model.display()
        );
    }
    // A state model is also judged pair by pair, and on every state by the rules.
    let evaluation = match model.kind() {
        ModelKind::Cnn => None,
        _ => Some(evaluate(&model, &dataset, split)?),
    };
    let rows = evaluation.as_ref().map(evaluation_rows).unwrap_or_default();
    if args.json {
        let json = EvalJson {
            model: args.model.display().to_string(),
            kind: model.kind().name(),
            reads: match model.cnn_config() {
                Some(cnn) => format!(
                    "{}, {}",
                    cnn.cameras
                        .iter()
                        .map(|c| c.name.as_str())
                        .collect::<Vec<_>>()
                        .join(" + "),
                    cnn.inputs.join(" + ")
                ),
                None => "the state".into(),
            },
            table: format!("{}x{}", grid.width(), grid.height()),
            data: args.data.display().to_string(),
            threshold: model.info.threshold,
            split,
            held_out_states: evaluation.as_ref().map(|e| e.held_out_states),
            training_states: evaluation.as_ref().map(|e| e.training_states),
            rows: rows
                .iter()
                .map(|(name, c)| RowJson {
                    name,
                    pairs: c.total(),
                    accuracy: c.accuracy(),
                    precision: c.precision(),
                    recall: c.recall(),
                    confusion: *c,
                })
                .collect(),
            physical: physical.as_ref().map(|scores| {
                scores
                    .iter()
                    .map(|(source, s)| PhysicalJson {
                        source: source.clone(),
                        held_out_states: RowsJson::of(s.held_out_states),
                        held_out_draws: RowsJson::of(s.held_out_draws),
                        training: RowsJson::of(s.training),
                        all_rows: RowsJson::of(s.all_rows()),
                        rules_wrong: RowsJson::of(s.rules_wrong),
                        rules_wrong_held_out: RowsJson::of(s.rules_wrong_held_out),
                    })
                    .collect()
            }),
        };
        outln!("{}", serde_json::to_string_pretty(&json)?);
        return Ok(());
    }
    outln!(
        "{} model {} ({}x{}, threshold {}) on {}",
        model.kind().name(),
        args.model.display(),
        grid.width(),
        grid.height(),
        model.info.threshold,
        args.data.display(),
    );
    if let Some(evaluation) = &evaluation {
        outln!(
            "{} held-out and {} training states",
            evaluation.held_out_states,
            evaluation.training_states
        );
        let mut table = Table::new([
            "pairs of",
            "pairs",
            "accuracy",
            "precision (unsafe)",
            "recall (unsafe)",
        ]);
        for (name, c) in &rows {
            table.row([
                name.to_string(),
                c.total().to_string(),
                format!("{:.1}%", 100.0 * c.accuracy()),
                format!("{:.1}%", 100.0 * c.precision()),
                format!("{:.1}%", 100.0 * c.recall()),
            ]);
        }
        outln!("{}", table.render());
    }
    if let Some(scores) = &physical {
        outln!("against the physics' labels, row by row:");
        outln!("{}", physical_table(scores).render());
    }
    Ok(())
}
