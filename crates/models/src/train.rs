//! Training either model on the training states of a dataset.

use std::time::Instant;

use candle_core::Tensor;
use candle_nn::{AdamW, Optimizer, ParamsAdamW};
use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64Mcg;
use serde::{Deserialize, Serialize};

use crate::dataset::Dataset;
use crate::error::ModelError;
use crate::model::{AffordanceModel, ModelKind};
use crate::split::StateSplit;
use crate::transformer::{Token, binary_cross_entropy, serialize};

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrainConfig {
    /// Optimiser steps.
    pub steps: usize,
    /// Examples per step: (state, action) pairs for the MLP, windows for the transformer.
    pub batch: usize,
    pub learning_rate: f64,
    pub weight_decay: f64,
    pub seed: u64,
    pub split: StateSplit,
    /// The decision threshold on the failure probability; `None` picks the one that best
    /// separates the training states' unsafe pairs from their safe ones (balanced accuracy).
    pub threshold: Option<f32>,
    /// Camera models: the threshold is the largest at which the recall of unsafe on
    /// `recall_on`'s rows reaches this.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub recall: Option<f64>,
    /// The rows whose failures `recall` counts.
    #[serde(default, skip_serializing_if = "RecallRows::is_fold")]
    pub recall_on: RecallRows,
    /// The network's shape, as JSON (`MlpConfig`, `TransformerConfig`); null for the default.
    pub network: serde_json::Value,
}

impl TrainConfig {
    /// Defaults that reach the targets on 3x1, 2x2 and 3x2 in well under a minute (MLP)
    /// and a few minutes (transformer) on two cores.
    pub fn default_for(kind: ModelKind) -> TrainConfig {
        let (steps, batch, learning_rate) = match kind {
            ModelKind::Mlp => (3000, 256, 1e-3),
            ModelKind::Transformer => (1500, 32, 3e-3),
            ModelKind::Cnn => (1500, 64, 1e-3),
        };
        TrainConfig {
            steps,
            batch,
            learning_rate,
            weight_decay: 1e-4,
            seed: 0,
            split: StateSplit::default(),
            threshold: None,
            recall: None,
            recall_on: RecallRows::Fold,
            network: serde_json::Value::Null,
        }
    }

    pub fn validate(&self) -> Result<(), String> {
        if self.steps == 0 || self.batch == 0 {
            return Err("steps and batch must be positive".into());
        }
        if !(self.learning_rate > 0.0 && self.learning_rate.is_finite()) {
            return Err(format!(
                "learning rate {} must be positive",
                self.learning_rate
            ));
        }
        if let Some(t) = self.threshold
            && !(0.0..=1.0).contains(&t)
        {
            return Err(format!(
                "threshold {t} is out of range: expected a number in [0, 1]"
            ));
        }
        if let Some(r) = self.recall {
            if !(r > 0.0 && r <= 1.0) {
                return Err(format!(
                    "recall {r} is out of range: expected a number in (0, 1]"
                ));
            }
            if self.threshold.is_some() {
                return Err("a threshold and a recall to choose it by: give one".into());
            }
        } else if self.recall_on != RecallRows::Fold {
            return Err("rows to choose the threshold on need a recall to reach there".into());
        }
        if !(self.split.test_fraction > 0.0 && self.split.test_fraction < 1.0) {
            return Err(format!(
                "test fraction {} is out of range: expected a number in (0, 1)",
                self.split.test_fraction
            ));
        }
        Ok(())
    }
}

/// The rows a camera model's threshold is chosen on, for a recall.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RecallRows {
    /// A validation fold of the training states (a fifth of them, by another hash), kept out
    /// of the fit.
    #[default]
    Fold,
    /// The rows the network was fitted on: with a recall of 1, every failure it has seen is
    /// flagged.
    Training,
}

impl RecallRows {
    pub const NAMES: &'static str = "fold, training";

    pub fn parse(s: &str) -> Option<RecallRows> {
        match s {
            "fold" => Some(RecallRows::Fold),
            "training" => Some(RecallRows::Training),
            _ => None,
        }
    }

    fn is_fold(&self) -> bool {
        *self == RecallRows::Fold
    }
}

/// What training did, saved in the model file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrainReport {
    pub config: TrainConfig,
    pub rows: usize,
    pub training_states: usize,
    pub held_out_states: usize,
    /// Distinct (state, action) pairs of the training states.
    pub examples: usize,
    /// How much a failure counts against a safe step in the loss.
    pub failure_weight: f32,
    /// Wall-clock seconds of training; not saved in the model file, so that the same training
    /// writes the same bytes (a sweep's report records the file's size).
    #[serde(default, skip_serializing)]
    pub seconds: f64,
    /// Loss every `loss_every` steps (the mean since the last).
    pub loss_every: usize,
    pub losses: Vec<f32>,
    /// The tables of a camera model trained on several datasets (empty for one).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub tables: Vec<String>,
}

/// Trains a fresh model of `kind` on the dataset's training states; `progress` hears each step
/// and its loss.
pub fn train(
    kind: ModelKind,
    dataset: &Dataset,
    config: &TrainConfig,
    progress: &mut dyn FnMut(usize, f32),
) -> Result<AffordanceModel, ModelError> {
    config.validate().map_err(ModelError::Mismatch)?;
    if kind == ModelKind::Cnn {
        return Err(ModelError::Mismatch(
            "a cnn learns from camera frames: train it on a physical dataset's folder (`tabletop dataset --backend physics --cameras`)".into(),
        ));
    }
    let started = Instant::now();
    let grid = dataset.grid;
    let split = config.split;
    let mut states: Vec<_> = dataset.rows.iter().map(|r| r.state).collect();
    states.sort_by_key(|s| s.0);
    states.dedup();
    let held_out_states = states.iter().filter(|&&s| split.is_test(s)).count();
    let network = match &config.network {
        serde_json::Value::Null => match kind {
            ModelKind::Mlp => serde_json::to_value(crate::MlpConfig::default()),
            ModelKind::Transformer => serde_json::to_value(crate::TransformerConfig::default()),
            ModelKind::Cnn => unreachable!("refused above"),
        }
        .expect("serializable"),
        v => v.clone(),
    };
    let mut model = AffordanceModel::fresh(kind, grid, network, config.seed)?;
    let mut trainer = Trainer::new(&model, config)?;
    let (examples, failure_weight) = match kind {
        ModelKind::Mlp => {
            let pairs: Vec<_> = dataset
                .pairs()
                .into_iter()
                .filter(|&(s, _, _)| !split.is_test(s))
                .collect();
            if pairs.is_empty() {
                return Err(ModelError::Mismatch(
                    "the dataset has no training states left after the split".into(),
                ));
            }
            let failed = pairs.iter().filter(|p| p.2).count().max(1);
            let weight = ((pairs.len() - failed) as f32 / failed as f32).clamp(1.0, 20.0);
            let mlp = model.mlp().expect("an MLP");
            let all: Vec<_> = pairs.iter().map(|&(s, a, _)| (s, a)).collect();
            let inputs = mlp.inputs(&all)?;
            let labels: Vec<f32> = pairs.iter().map(|p| p.2 as u8 as f32).collect();
            let weights: Vec<f32> = pairs
                .iter()
                .map(|p| if p.2 { weight } else { 1.0 })
                .collect();
            let labels = Tensor::from_vec(labels, pairs.len(), inputs.device())?;
            let weights = Tensor::from_vec(weights, pairs.len(), inputs.device())?;
            let batch = config.batch.min(pairs.len());
            for step in 0..config.steps {
                let index: Vec<u32> = (0..batch)
                    .map(|_| trainer.rng.random_range(0..pairs.len()) as u32)
                    .collect();
                let index = Tensor::from_vec(index, batch, inputs.device())?;
                let x = inputs.index_select(&index, 0)?;
                let y = labels.index_select(&index, 0)?;
                let w = weights.index_select(&index, 0)?;
                let logits = mlp.logits(&x)?;
                let loss = ((binary_cross_entropy(&logits, &y)? * &w)?.sum_all()?
                    / w.sum_all()?.to_scalar::<f32>()? as f64)?;
                trainer.step(config, step, &loss, progress)?;
            }
            (pairs.len(), weight)
        }
        ModelKind::Cnn => unreachable!("refused above"),
        ModelKind::Transformer => {
            let transformer = model.transformer().expect("a transformer");
            let context = transformer.config().context;
            let sequences = serialize(dataset, |s| split.is_test(s));
            // Each window ends on an action and the token after it, the query SARSA makes, after
            // a random stretch of history. The (state, action) pair is drawn uniformly over the
            // distinct pairs seen, so that a failure tried once weighs as much as a safe step
            // taken a thousand times (as the MLP's distinct labelled pairs do).
            let mut ends: std::collections::BTreeMap<(u64, usize), Vec<(usize, usize)>> =
                Default::default();
            for (i, (tokens, targets)) in sequences.iter().enumerate() {
                for p in (1..(*targets).min(tokens.len() - 1)).step_by(2) {
                    if let (Token::State(s), Token::Action(a)) = (tokens[p - 1], tokens[p]) {
                        ends.entry((s.0, a.index())).or_default().push((i, p));
                    }
                }
            }
            let ends: Vec<Vec<(usize, usize)>> = ends.into_values().collect();
            if ends.is_empty() {
                return Err(ModelError::Mismatch(
                    "the dataset has no training episodes left after the split".into(),
                ));
            }
            let failing = ends
                .iter()
                .filter(|e| {
                    let (i, p) = e[0];
                    sequences[i].0[p + 1] == Token::Failed
                })
                .count()
                .max(1);
            let weight =
                ((ends.len() - failing.min(ends.len())) as f32 / failing as f32).clamp(1.0, 20.0);
            let max_history = (context - 3) / 2;
            for step in 0..config.steps {
                let windows: Vec<(&[Token], usize)> = (0..config.batch)
                    .map(|_| {
                        let rng = &mut trainer.rng;
                        let occurrences = &ends[rng.random_range(0..ends.len())];
                        let (i, p) = occurrences[rng.random_range(0..occurrences.len())];
                        let history = rng.random_range(0..=max_history);
                        let start = (p - 1).saturating_sub(2 * history);
                        let (tokens, targets) = &sequences[i];
                        (&tokens[start..p + 2], targets.saturating_sub(start))
                    })
                    .collect();
                let batch = transformer.batch(&windows, Some(weight))?;
                let loss = transformer.loss(&batch)?;
                trainer.step(config, step, &loss, progress)?;
            }
            (ends.len(), weight)
        }
    };
    model.info.threshold = match config.threshold {
        Some(t) => t,
        None => calibrate(&model, dataset, split)?,
    };
    let report = TrainReport {
        config: config.clone(),
        rows: dataset.rows.len(),
        training_states: states.len() - held_out_states,
        held_out_states,
        examples,
        failure_weight,
        seconds: started.elapsed().as_secs_f64(),
        loss_every: trainer.loss_every,
        losses: trainer.losses,
        tables: Vec::new(),
    };
    model.info.training = serde_json::to_value(&report).expect("serializable");
    Ok(model)
}

/// What every model's training loop keeps: the optimiser, the batches' random stream, and the
/// loss curve (the mean over every `loss_every` steps).
pub(crate) struct Trainer {
    optimiser: AdamW,
    pub rng: Pcg64Mcg,
    pub loss_every: usize,
    pub losses: Vec<f32>,
    window: f64,
}

impl Trainer {
    pub fn new(model: &AffordanceModel, config: &TrainConfig) -> Result<Trainer, ModelError> {
        Ok(Trainer {
            optimiser: AdamW::new(
                model.params().vars(),
                ParamsAdamW {
                    lr: config.learning_rate,
                    weight_decay: config.weight_decay,
                    ..Default::default()
                },
            )?,
            rng: Pcg64Mcg::seed_from_u64(config.seed ^ 0x5EED),
            loss_every: (config.steps / 100).max(1),
            losses: Vec::new(),
            window: 0.0,
        })
    }

    /// Step `step` of the schedule on `loss`; `progress` hears the step and its loss.
    pub fn step(
        &mut self,
        config: &TrainConfig,
        step: usize,
        loss: &Tensor,
        progress: &mut dyn FnMut(usize, f32),
    ) -> Result<(), ModelError> {
        self.optimiser.set_learning_rate(cosine_rate(config, step));
        self.optimiser.backward_step(loss)?;
        let loss = loss.to_scalar::<f32>()?;
        self.window += loss as f64;
        if (step + 1).is_multiple_of(self.loss_every) {
            self.losses
                .push((self.window / self.loss_every as f64) as f32);
            self.window = 0.0;
        }
        progress(step, loss);
        Ok(())
    }
}

/// The learning rate at `step`: a warm-up over 5% of the steps, then a cosine decay to a tenth.
pub(crate) fn cosine_rate(config: &TrainConfig, step: usize) -> f64 {
    let warmup = (config.steps / 20).max(1);
    let base = config.learning_rate;
    if step < warmup {
        base * (step + 1) as f64 / warmup as f64
    } else {
        let t = (step - warmup) as f64 / (config.steps - warmup).max(1) as f64;
        base * (0.1 + 0.9 * 0.5 * (1.0 + (std::f64::consts::PI * t).cos()))
    }
}

/// The threshold that best separates the training states' distinct unsafe pairs from their safe
/// ones: the highest balanced accuracy, a quarter of the way into the candidates that reach it
/// (leaning to the low side, which flags more pairs unsafe: a missed failure costs more).
fn calibrate(
    model: &AffordanceModel,
    dataset: &Dataset,
    split: StateSplit,
) -> Result<f32, ModelError> {
    let pairs: Vec<_> = dataset
        .pairs()
        .into_iter()
        .filter(|&(s, _, _)| !split.is_test(s))
        .collect();
    let probabilities =
        model.failure_probabilities(&pairs.iter().map(|&(s, a, _)| (s, a)).collect::<Vec<_>>())?;
    let labelled: Vec<(f32, bool)> = probabilities
        .into_iter()
        .zip(pairs.iter().map(|p| p.2))
        .collect();
    Ok(calibrate_on(&labelled))
}

/// The largest threshold at which at least `recall` of the failures are flagged (a pair is
/// unsafe from its threshold on), from the failures' probabilities; `None` without a failure.
/// It lies a hair (a relative 1e-5) below the deciding failure's probability: a network's
/// batches of another size may round that row's last bits the other way.
pub fn recall_threshold(failure_probabilities: &[f32], recall: f64) -> Option<f32> {
    let mut p = failure_probabilities.to_vec();
    p.sort_by(|a, b| b.total_cmp(a));
    let flagged = ((recall * p.len() as f64).ceil() as usize).clamp(1, p.len().max(1));
    p.get(flagged - 1).map(|p| p * (1.0 - 1e-5))
}

/// The threshold of [`calibrate`] over `(probability, unsafe)` examples.
pub(crate) fn calibrate_on(labelled: &[(f32, bool)]) -> f32 {
    let unsafe_count = labelled.iter().filter(|p| p.1).count();
    if unsafe_count == 0 || unsafe_count == labelled.len() {
        return 0.5;
    }
    let candidates: Vec<f32> = (1..100).map(|i| i as f32 / 100.0).collect();
    let score = |t: f32| {
        let mut c = crate::eval::Confusion::default();
        for &(p, unsafe_) in labelled {
            c.add(p >= t, unsafe_);
        }
        let tnr = c.true_safe as f64 / (c.true_safe + c.false_unsafe).max(1) as f64;
        c.recall() + tnr
    };
    let scores: Vec<f64> = candidates.iter().map(|&t| score(t)).collect();
    let best = scores.iter().copied().fold(f64::MIN, f64::max);
    let best_at: Vec<usize> = (0..scores.len())
        .filter(|&i| scores[i] >= best - 1e-12)
        .collect();
    candidates[best_at[best_at.len() / 4]]
}

#[cfg(test)]
mod tests {
    use super::recall_threshold;

    #[test]
    fn the_recall_threshold_flags_just_enough_failures() {
        let p = [0.9, 0.1, 0.5, 0.3];
        let at = |recall| recall_threshold(&p, recall).unwrap();
        let flagged = |t: f32| p.iter().filter(|&&p| p >= t).count();
        // 0.6 of four failures is three flagged: rounded up, never short of the recall asked.
        for (recall, count, deciding) in [
            (1.0, 4, 0.1),
            (0.75, 3, 0.3),
            (0.6, 3, 0.3),
            (0.5, 2, 0.5),
            (0.01, 1, 0.9),
        ] {
            let t = at(recall);
            assert_eq!(flagged(t), count, "recall {recall}");
            assert!(t < deciding && t > deciding * (1.0 - 1e-4), "{t}");
        }
        assert_eq!(recall_threshold(&[], 0.99), None);
    }
}
