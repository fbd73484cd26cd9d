//! Models on a physical dataset: the camera network trained on the frames each action was
//! chosen from, and every source (a camera model, a state model, the rules) scored against the
//! physics' own labels, row by row, on held-out states and on held-out variation draws.

use std::time::Instant;

use candle_core::Tensor;
use rand::RngExt;
use serde::Serialize;
use tabletop_grid::Action;

use crate::cnn::{CnnConfig, SeenImages, camera_input, held_input, moment_inputs};
use crate::dataset::Dataset;
use crate::error::ModelError;
use crate::eval::Confusion;
use crate::frames::FrameShard;
use crate::model::{AffordanceModel, ModelKind};
use crate::split::StateSplit;
use crate::train::{TrainConfig, TrainReport, Trainer, calibrate_on};
use crate::transformer::binary_cross_entropy;

/// A dataset's rows with their frames.
pub struct FramedDataset<'a> {
    pub dataset: &'a Dataset,
    /// The shards, in row order.
    pub shards: &'a [FrameShard],
}

impl FramedDataset<'_> {
    /// Row `row`'s images of each camera, if its frames are kept.
    pub fn seen(&self, row: usize) -> Option<Vec<SeenImages<'_>>> {
        let r = row as u64;
        let i = self
            .shards
            .partition_point(|s| s.first_row + s.rows as u64 <= r);
        let shard = self.shards.get(i).filter(|s| s.first_row <= r)?;
        let k = (r - shard.first_row) as usize;
        Some(
            shard
                .cameras
                .iter()
                .zip(&shard.frames)
                .map(|(camera, f)| {
                    let n = camera.pixels();
                    let part = |per: usize| k * per * n..(k + 1) * per * n;
                    SeenImages {
                        rgb: f.rgb.get(part(3)).unwrap_or_default(),
                        depth: f.depth.get(part(1)).unwrap_or_default(),
                        segmentation: f.segmentation.get(part(1)).unwrap_or_default(),
                    }
                })
                .collect(),
        )
    }

    /// The network's inputs of `rows`: per camera their floats end to end, and the held
    /// one-hots.
    fn inputs(
        &self,
        config: &CnnConfig,
        rows: &[usize],
    ) -> Result<(Vec<Vec<f32>>, Vec<f32>), ModelError> {
        let grid = self.dataset.grid;
        let mut cameras = vec![Vec::new(); config.cameras.len()];
        let mut held = Vec::with_capacity(3 * rows.len());
        for &row in rows {
            let seen = self.seen(row).ok_or_else(|| {
                ModelError::Mismatch(format!("row {} has no frames in the dataset", row + 2))
            })?;
            for ((out, camera), seen) in cameras.iter_mut().zip(&config.cameras).zip(seen) {
                camera_input(config, camera, seen, out);
            }
            let state = grid.decode_fields(self.dataset.rows[row].state);
            held_input(state.held, &mut held);
        }
        Ok((cameras, held))
    }
}

/// The rows a camera model trains on: their state and draw both in training.
fn training_rows(dataset: &Dataset, split: StateSplit) -> Vec<usize> {
    (0..dataset.rows.len())
        .filter(|&i| {
            let row = &dataset.rows[i];
            !split.is_test(row.state) && !split.is_test_draw(row.episode)
        })
        .collect()
}

/// Trains a camera model on the frames of `data`'s training rows (training states in training
/// draws), one example per row: its action's failure, by the physics.
pub fn train_cnn(
    data: &FramedDataset<'_>,
    network: CnnConfig,
    config: &TrainConfig,
    progress: &mut dyn FnMut(usize, f32),
) -> Result<AffordanceModel, ModelError> {
    config.validate().map_err(ModelError::Mismatch)?;
    network.validate().map_err(ModelError::Mismatch)?;
    let started = Instant::now();
    let dataset = data.dataset;
    let split = config.split;
    let rows = training_rows(dataset, split);
    if rows.is_empty() {
        return Err(ModelError::Mismatch(
            "the dataset has no training rows left after the splits by state and draw".into(),
        ));
    }
    let network_json = serde_json::to_value(&network).expect("serializable");
    let mut model =
        AffordanceModel::fresh(ModelKind::Cnn, dataset.grid, network_json, config.seed)?;
    let cnn = model.cnn().expect("a cnn");
    let (cameras, held) = data.inputs(&network, &rows)?;
    let (cameras, held) = cnn.tensors(rows.len(), cameras, held)?;
    let actions: Vec<u32> = rows
        .iter()
        .map(|&i| dataset.rows[i].action.index() as u32)
        .collect();
    let labels: Vec<f32> = rows
        .iter()
        .map(|&i| dataset.rows[i].failed as u8 as f32)
        .collect();
    let failed = labels.iter().filter(|&&l| l > 0.5).count().max(1);
    let weight = ((rows.len() - failed.min(rows.len())) as f32 / failed as f32).clamp(1.0, 20.0);
    let weights: Vec<f32> = labels
        .iter()
        .map(|&l| if l > 0.5 { weight } else { 1.0 })
        .collect();
    let device = held.device().clone();
    let actions = Tensor::from_vec(actions, (rows.len(), 1), &device)?;
    let labels = Tensor::from_vec(labels, rows.len(), &device)?;
    let weights = Tensor::from_vec(weights, rows.len(), &device)?;
    let mut trainer = Trainer::new(&model, config)?;
    let batch = config.batch.min(rows.len());
    let cnn = model.cnn().expect("a cnn");
    for step in 0..config.steps {
        let index: Vec<u32> = (0..batch)
            .map(|_| trainer.rng.random_range(0..rows.len()) as u32)
            .collect();
        let index = Tensor::from_vec(index, batch, &device)?;
        let xs = cameras
            .iter()
            .map(|c| c.index_select(&index, 0))
            .collect::<Result<Vec<_>, _>>()?;
        let logits = cnn.logits(&xs, &held.index_select(&index, 0)?)?;
        // Only the action taken has a label: its logit.
        let logit = logits
            .gather(&actions.index_select(&index, 0)?, 1)?
            .squeeze(1)?;
        let y = labels.index_select(&index, 0)?;
        let w = weights.index_select(&index, 0)?;
        let loss = ((binary_cross_entropy(&logit, &y)? * &w)?.sum_all()?
            / w.sum_all()?.to_scalar::<f32>()? as f64)?;
        trainer.step(config, step, &loss, progress)?;
    }
    model.info.threshold = match config.threshold {
        Some(t) => t,
        None => {
            let p = frame_failure_probabilities(&model, data, &rows)?;
            let labelled: Vec<(f32, bool)> = p
                .into_iter()
                .zip(rows.iter().map(|&i| dataset.rows[i].failed))
                .collect();
            calibrate_on(&labelled)
        }
    };
    let mut states: Vec<_> = rows.iter().map(|&i| dataset.rows[i].state).collect();
    states.sort_by_key(|s| s.0);
    states.dedup();
    let mut all_states: Vec<_> = dataset.rows.iter().map(|r| r.state).collect();
    all_states.sort_by_key(|s| s.0);
    all_states.dedup();
    let report = TrainReport {
        config: config.clone(),
        rows: dataset.rows.len(),
        training_states: states.len(),
        held_out_states: all_states.iter().filter(|&&s| split.is_test(s)).count(),
        examples: rows.len(),
        failure_weight: weight,
        seconds: started.elapsed().as_secs_f64(),
        loss_every: trainer.loss_every,
        losses: trainer.losses,
    };
    model.info.training = serde_json::to_value(&report).expect("serializable");
    Ok(model)
}

/// Rows a camera model is asked about at once.
const FRAME_BATCH: usize = 256;

/// A camera model's probability that each row's action fails, from the row's frames.
pub fn frame_failure_probabilities(
    model: &AffordanceModel,
    data: &FramedDataset<'_>,
    rows: &[usize],
) -> Result<Vec<f32>, ModelError> {
    let cnn = model.cnn().ok_or_else(|| {
        ModelError::Mismatch(format!(
            "a {} model reads states, not frames",
            model.kind().name()
        ))
    })?;
    let mut out = Vec::with_capacity(rows.len());
    for chunk in rows.chunks(FRAME_BATCH) {
        let (cameras, held) = data.inputs(cnn.config(), chunk)?;
        let (xs, held) = cnn.tensors(chunk.len(), cameras, held)?;
        let p = candle_nn::ops::sigmoid(&cnn.logits(&xs, &held)?)?.to_vec2::<f32>()?;
        for (&row, p) in chunk.iter().zip(p) {
            out.push(p[data.dataset.rows[row].action.index()]);
        }
    }
    Ok(out)
}

impl AffordanceModel {
    /// A camera model's probability that each action fails, from one moment's images of its
    /// cameras (in [`AffordanceModel::cameras`] order) and what the tool holds.
    pub fn frame_failure_probabilities(
        &self,
        seen: &[SeenImages<'_>],
        held: Option<tabletop_grid::Object>,
    ) -> Result<Vec<f32>, ModelError> {
        let cnn = self.cnn().ok_or_else(|| {
            ModelError::Mismatch(format!(
                "a {} model reads states, not frames",
                self.kind().name()
            ))
        })?;
        let (cameras, held) = moment_inputs(cnn.config(), seen, held);
        let (xs, held) = cnn.tensors(1, cameras, held.to_vec())?;
        let p = candle_nn::ops::sigmoid(&cnn.logits(&xs, &held)?)?.to_vec2::<f32>()?;
        Ok(p.into_iter().next().unwrap_or_default())
    }
}

/// A source's predictions against the physics' labels, one count per row.
#[derive(Clone, Debug, Default, Serialize)]
pub struct PhysicalScore {
    /// Rows of training states in training draws.
    pub training: Confusion,
    /// Rows of held-out states (any draw).
    pub held_out_states: Confusion,
    /// Rows of training states in held-out draws.
    pub held_out_draws: Confusion,
}

/// Scores `predicted_unsafe` (one per row) against the dataset's physical labels.
pub fn score_rows(
    dataset: &Dataset,
    split: StateSplit,
    predicted_unsafe: &[bool],
) -> PhysicalScore {
    let mut score = PhysicalScore::default();
    for (row, &p) in dataset.rows.iter().zip(predicted_unsafe) {
        let c = if split.is_test(row.state) {
            &mut score.held_out_states
        } else if split.is_test_draw(row.episode) {
            &mut score.held_out_draws
        } else {
            &mut score.training
        };
        c.add(p, row.failed);
    }
    score
}

/// Each row's prediction by `model`: a camera model from the row's frames, a state model from
/// its (state, action).
pub fn predict_rows(
    model: &AffordanceModel,
    data: &FramedDataset<'_>,
) -> Result<Vec<bool>, ModelError> {
    let threshold = model.info.threshold;
    let rows: Vec<usize> = (0..data.dataset.rows.len()).collect();
    let p = match model.kind() {
        ModelKind::Cnn => frame_failure_probabilities(model, data, &rows)?,
        _ => {
            let pairs: Vec<(tabletop_grid::StateCode, Action)> = data
                .dataset
                .rows
                .iter()
                .map(|r| (r.state, r.action))
                .collect();
            model.failure_probabilities(&pairs)?
        }
    };
    Ok(p.into_iter().map(|p| p >= threshold).collect())
}

/// The rules' label of each row, from its `rules_failed` column.
pub fn rules_rows(dataset: &Dataset) -> Option<Vec<bool>> {
    (dataset.physical.len() == dataset.rows.len() && !dataset.rows.is_empty())
        .then(|| dataset.physical.iter().map(|p| p.rules_failed).collect())
}
