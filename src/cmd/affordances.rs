//! `tabletop affordances train|eval`: learned contextual affordances from a dataset.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, anyhow, bail};
use clap::{Args, Subcommand};
use tabletop_models::{
    AffordanceModel, CnnConfig, Dataset, FramedDataset, MlpConfig, ModelKind, RecallRows,
    StateSplit, TrainConfig, TrainReport, TransformerConfig, evaluate, predict_rows, train_cnn,
};
use tabletop_runs::physical_dataset::{INDEX_FILE, PhysicalDataset};

use super::affordances_eval::{physical_scores, physical_table};
use crate::output::claim_new_file;
use crate::progress::bar;
pub use tabletop_runs::model_file::{loss_curve_path, read_model, save_model};

#[derive(Args)]
pub struct AffordancesArgs {
    #[command(subcommand)]
    command: AffordancesCommand,
}

#[derive(Subcommand)]
enum AffordancesCommand {
    /// Train a model on a dataset's training states and save it (with its loss curve).
    Train(TrainArgs),
    /// Accuracy, precision and recall of "unsafe" on a dataset's held-out states.
    Eval(super::affordances_eval::EvalArgs),
}

#[derive(Args)]
pub struct TrainArgs {
    /// `mlp` (the paper's feed-forward network), `transformer` (decoder-only), or `cnn` (a
    /// convolutional network on camera frames: needs a physical dataset with --cameras).
    #[arg(long, value_parser = parse_kind)]
    model: ModelKind,
    /// A dataset written by `tabletop dataset`: a CSV file, or a physical dataset's folder (cnn:
    /// several folders, comma-separated, of any tables, with the same cameras).
    #[arg(long, value_delimiter = ',', required = true)]
    data: Vec<PathBuf>,
    /// cnn: the images it reads of each camera: depth, segmentation, rgb.
    #[arg(long, value_delimiter = ',', default_value = "depth,segmentation")]
    inputs: Vec<String>,
    /// cnn: the dataset's cameras it reads (comma-separated) [default: all it keeps].
    #[arg(long, value_delimiter = ',')]
    cameras: Option<Vec<String>>,
    /// cnn: average each image over blocks of this many pixels a side first [default: to at
    /// most 32 pixels a side].
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..=64))]
    pool: Option<u64>,
    /// The model file (`.safetensors`); the loss curve goes beside it as `<name>.loss.png`.
    #[arg(long)]
    out: PathBuf,
    /// Optimiser steps [default: 3000 for mlp, 1500 for transformer and cnn].
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..))]
    steps: Option<u64>,
    /// Examples per step: pairs for mlp, windows for transformer, rows for cnn [default: 256,
    /// 32, 64].
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..))]
    batch: Option<u64>,
    /// Peak learning rate (AdamW, warm-up then cosine decay) [default: 1e-3 for mlp and cnn,
    /// 3e-3 for transformer].
    #[arg(long)]
    learning_rate: Option<f64>,
    /// Seed of the weights and of the batches.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Fraction of the dataset's states held out of training.
    #[arg(long, default_value_t = 0.2)]
    test_fraction: f64,
    /// Seed of the split by state.
    #[arg(long, default_value_t = 0)]
    split_seed: u64,
    /// A pair is unsafe when its predicted failure probability reaches this; by default the
    /// value that best separates the training states' unsafe and safe pairs.
    #[arg(long)]
    threshold: Option<f32>,
    /// cnn: choose the threshold for a recall: the largest at which the recall of unsafe on
    /// --recall-on's rows reaches this
    #[arg(long, conflicts_with = "threshold")]
    recall: Option<f64>,
    /// The rows --recall is reached on: `fold`, a validation fold of the training states (a
    /// fifth of them, kept out of the fit), or `training`, the rows fitted (with --recall 1,
    /// every failure trained on is flagged)
    #[arg(long, requires = "recall", value_parser = parse_recall_rows, default_value = "fold")]
    recall_on: RecallRows,
    /// Transformer layers.
    #[arg(long, default_value_t = TransformerConfig::default().layers)]
    layers: usize,
    /// Transformer embedding width.
    #[arg(long, default_value_t = TransformerConfig::default().width)]
    width: usize,
    /// Transformer attention heads.
    #[arg(long, default_value_t = TransformerConfig::default().heads)]
    heads: usize,
    /// Transformer context, in tokens (state, action, … ending with the pair asked about).
    #[arg(long, default_value_t = TransformerConfig::default().context)]
    context: usize,
    /// Replace --out if it exists.
    #[arg(long)]
    force: bool,
}

fn parse_recall_rows(s: &str) -> Result<RecallRows, String> {
    RecallRows::parse(s).ok_or_else(|| format!("`{s}`: expected one of {}", RecallRows::NAMES))
}

fn parse_kind(s: &str) -> Result<ModelKind, String> {
    ModelKind::parse(s).ok_or_else(|| format!("`{s}`: expected one of {}", ModelKind::NAMES))
}

pub fn run(args: AffordancesArgs) -> Result<()> {
    match args.command {
        AffordancesCommand::Train(args) => run_train(args),
        AffordancesCommand::Eval(args) => super::affordances_eval::run_eval(args),
    }
}

/// Reads a dataset (a CSV file, or a physical dataset's folder: its `index.csv`), naming the
/// file in any error.
pub fn read_dataset(path: &Path) -> Result<Dataset> {
    if path.is_dir() {
        return read_dataset(&path.join(INDEX_FILE));
    }
    let name = path.display();
    let text =
        std::fs::read_to_string(path).with_context(|| format!("dataset {name}: cannot read it"))?;
    Dataset::parse(&text).map_err(|e| anyhow!("dataset {name}: {e}"))
}

pub fn threshold_ok(t: f32) -> Result<()> {
    if !(0.0..=1.0).contains(&t) {
        bail!("--threshold {t} is out of range: expected a number in [0, 1]");
    }
    Ok(())
}

/// The training configuration the flags give.
fn config(args: &TrainArgs) -> Result<TrainConfig> {
    let mut config = TrainConfig::default_for(args.model);
    if let Some(steps) = args.steps {
        config.steps = steps as usize;
    }
    if let Some(batch) = args.batch {
        config.batch = batch as usize;
    }
    if let Some(rate) = args.learning_rate {
        config.learning_rate = rate;
    }
    if let Some(t) = args.threshold {
        threshold_ok(t)?;
    }
    config.threshold = args.threshold;
    if args.recall.is_some() && args.model != ModelKind::Cnn {
        bail!("--recall chooses a camera model's threshold: it needs --model cnn");
    }
    config.recall = args.recall;
    config.recall_on = args.recall_on;
    config.seed = args.seed;
    config.split = StateSplit {
        test_fraction: args.test_fraction,
        seed: args.split_seed,
    };
    config.network = match args.model {
        ModelKind::Mlp => serde_json::to_value(MlpConfig::default())?,
        // Set from the dataset's cameras once it is read.
        ModelKind::Cnn => serde_json::Value::Null,
        ModelKind::Transformer => {
            let c = TransformerConfig {
                layers: args.layers,
                width: args.width,
                heads: args.heads,
                context: args.context,
            };
            c.validate()
                .map_err(|e| anyhow!("--layers/--width/--heads/--context: {e}"))?;
            serde_json::to_value(c)?
        }
    };
    config.validate().map_err(|e| {
        anyhow!("{e} (--steps, --batch, --learning-rate, --test-fraction, --recall)")
    })?;
    Ok(config)
}

/// Trains `kind` on `dataset` with a progress bar.
pub fn train_model(
    kind: ModelKind,
    dataset: &Dataset,
    config: &TrainConfig,
) -> Result<AffordanceModel> {
    let progress = bar(config.steps as u64, "steps");
    let model = tabletop_models::train(kind, dataset, config, &mut |step, loss| {
        progress.set_position(step as u64 + 1);
        if step % 50 == 0 {
            progress.set_message(format!("loss {loss:.4}"));
        }
    });
    progress.finish_and_clear();
    Ok(model?)
}

/// The camera network the flags give on `data`'s cameras (the first dataset's, which the
/// others must keep too).
fn cnn_config(args: &TrainArgs, data: &PhysicalDataset, path: &Path) -> Result<CnnConfig> {
    let kept = &data.collection.cameras;
    if kept.is_empty() {
        bail!(
            "dataset {} keeps no camera frames: collect one with `tabletop dataset --backend physics --cameras`",
            path.display()
        );
    }
    let cameras = match &args.cameras {
        None => kept.clone(),
        Some(names) => names
            .iter()
            .map(|n| {
                kept.iter().find(|c| c.name == *n).cloned().ok_or_else(|| {
                    let known: Vec<&str> = kept.iter().map(|c| c.name.as_str()).collect();
                    anyhow!(
                        "--cameras: `{n}` is not a camera of dataset {}: expected one of {}",
                        path.display(),
                        known.join(", ")
                    )
                })
            })
            .collect::<Result<_>>()?,
    };
    let mut network = CnnConfig::new(cameras, args.inputs.clone());
    if let Some(pool) = args.pool {
        network.pool = pool as usize;
    }
    network.validate().map_err(|e| {
        anyhow!(
            "--inputs/--cameras/--pool on dataset {}: {e}",
            path.display()
        )
    })?;
    // A run renders only the images the network reads.
    for camera in &mut network.cameras {
        camera.images.retain(|i| args.inputs.contains(i));
    }
    Ok(network)
}

/// Trains a camera model on physical datasets' frames, with a progress bar.
fn train_camera_model(
    args: &TrainArgs,
    config: &TrainConfig,
) -> Result<(AffordanceModel, Vec<PhysicalDataset>)> {
    let data = args
        .data
        .iter()
        .map(|p| PhysicalDataset::read(p))
        .collect::<Result<Vec<_>>>()?;
    let network = cnn_config(args, &data[0], &args.data[0])?;
    let framed: Vec<FramedDataset<'_>> = data.iter().map(PhysicalDataset::framed).collect();
    for (f, path) in framed.iter().zip(&args.data) {
        f.cameras_read(&network)
            .map_err(|e| anyhow!("dataset {}: {e}", path.display()))?;
    }
    let progress = bar(config.steps as u64, "steps");
    let model = train_cnn(&framed, network, config, &mut |step, loss| {
        progress.set_position(step as u64 + 1);
        if step % 20 == 0 {
            progress.set_message(format!("loss {loss:.4}"));
        }
    });
    progress.finish_and_clear();
    drop(framed);
    Ok((model?, data))
}

/// Writes the model and its loss curve, each atomically.
fn run_train(args: TrainArgs) -> Result<()> {
    let config = config(&args)?;
    if args.model == ModelKind::Cnn {
        return run_train_camera(&args, &config);
    }
    let [data] = args.data.as_slice() else {
        bail!(
            "--data: a {} model trains on one dataset (only a cnn, which reads frames, trains on several)",
            args.model.name()
        );
    };
    let dataset = read_dataset(data)?;
    // Held until the model and its curve are written.
    let _lock = claim_new_file(&args.out, args.force)?;
    let started = std::time::Instant::now();
    let model = train_model(args.model, &dataset, &config)?;
    let seconds = started.elapsed().as_secs_f64();
    save_model(&model, &args.out)?;
    let report: TrainReport = serde_json::from_value(model.info.training.clone())?;
    let evaluation = evaluate(&model, &dataset, config.split)?;
    let size = std::fs::metadata(&args.out)?.len();
    outln!(
        "trained {} on {} ({} rows, {} training states, {} held out) in {:.1} s: {} parameters, {:.2} MB, threshold {}",
        args.model.name(),
        data.display(),
        report.rows,
        report.training_states,
        report.held_out_states,
        seconds,
        model.info.parameters,
        size as f64 / 1e6,
        model.info.threshold
    );
    let c = evaluation.held_out;
    outln!(
        "held-out states: accuracy {:.1}%, precision {:.1}%, recall {:.1}% of unsafe ({} pairs)",
        100.0 * c.accuracy(),
        100.0 * c.precision(),
        100.0 * c.recall(),
        c.total()
    );
    outln!(
        "wrote {} and {}",
        args.out.display(),
        loss_curve_path(&args.out).display()
    );
    Ok(())
}

/// A camera model trained, saved, and scored on each dataset's held-out rows beside the rules.
fn run_train_camera(args: &TrainArgs, config: &TrainConfig) -> Result<()> {
    let _lock = claim_new_file(&args.out, args.force)?;
    let started = std::time::Instant::now();
    let (model, data) = train_camera_model(args, config)?;
    let seconds = started.elapsed().as_secs_f64();
    save_model(&model, &args.out)?;
    let report: TrainReport = serde_json::from_value(model.info.training.clone())?;
    let size = std::fs::metadata(&args.out)?.len();
    let names: Vec<String> = args.data.iter().map(|p| p.display().to_string()).collect();
    outln!(
        "trained cnn on {} ({} rows, {} of them in training states and draws) in {seconds:.1} s: {} parameters, {:.2} MB, threshold {}",
        names.join(", "),
        report.rows,
        report.examples,
        model.info.parameters,
        size as f64 / 1e6,
        model.info.threshold
    );
    for (data, name) in data.iter().zip(&names) {
        let predicted = predict_rows(&model, &data.framed())?;
        let scores = physical_scores(&model, data, config.split, &predicted);
        if args.data.len() > 1 {
            outln!("on {name}:");
        }
        outln!("{}", physical_table(&scores).render());
    }
    outln!(
        "wrote {} and {}",
        args.out.display(),
        loss_curve_path(&args.out).display()
    );
    Ok(())
}
