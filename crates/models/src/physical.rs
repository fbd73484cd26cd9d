//! Models on a physical dataset: the camera network trained on the frames each action was
//! chosen from, and every source (a camera model, a state model, the rules) scored against the
//! physics' own labels, row by row, on held-out states and on held-out variation draws.

use std::time::Instant;

use candle_core::Tensor;
use rand::RngExt;
use serde::Serialize;
use tabletop_grid::Action;

use crate::cnn::{CnnConfig, SeenImages, camera_input, held_input, moment_inputs};
use crate::dataset::{Dataset, Row};
use crate::error::ModelError;
use crate::eval::Confusion;
use crate::frames::{CameraSpec, FrameShard};
use crate::model::{AffordanceModel, ModelKind};
use crate::split::StateSplit;
use crate::train::{RecallRows, TrainConfig, TrainReport, Trainer, calibrate_on, recall_threshold};
use crate::transformer::binary_cross_entropy;

/// A dataset's rows with their frames.
pub struct FramedDataset<'a> {
    pub dataset: &'a Dataset,
    /// The shards, in row order.
    pub shards: &'a [FrameShard],
}

impl FramedDataset<'_> {
    /// The cameras the dataset's frames are of (none without frames).
    pub fn cameras(&self) -> &[CameraSpec] {
        self.shards.first().map_or(&[], |s| &s.cameras)
    }

    /// Where each camera `config` reads is among the dataset's, checking that the dataset keeps
    /// it at the same size with every image the network reads.
    pub fn cameras_read(&self, config: &CnnConfig) -> Result<Vec<usize>, String> {
        let kept = self.cameras();
        let names: Vec<&str> = kept.iter().map(|c| c.name.as_str()).collect();
        config
            .cameras
            .iter()
            .map(|camera| {
                let i = names.iter().position(|&n| n == camera.name).ok_or_else(|| {
                    format!(
                        "the model reads camera `{}`, which the dataset has no frames of (it keeps {})",
                        camera.name,
                        if names.is_empty() { "none".to_string() } else { names.join(", ") }
                    )
                })?;
                let k = &kept[i];
                if (k.width, k.height) != (camera.width, camera.height) {
                    return Err(format!(
                        "the model reads camera `{}` at {}×{} pixels, but the dataset keeps it at {}×{}: collect the dataset with `--camera-size {}`",
                        camera.name, camera.width, camera.height, k.width, k.height, camera.width
                    ));
                }
                if let Some(missing) = config.inputs.iter().find(|input| !k.has(input)) {
                    return Err(format!(
                        "the model reads the {missing} images of camera `{}`, but the dataset keeps only {}: collect them with `--images`",
                        camera.name,
                        k.images.join(", ")
                    ));
                }
                Ok(i)
            })
            .collect()
    }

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

    /// The network's inputs of `rows`, appended to `cameras` (per camera, their floats end to
    /// end) and `held` (the held one-hots); `read` is where [`Self::cameras_read`] found the
    /// network's cameras.
    fn inputs_into(
        &self,
        config: &CnnConfig,
        read: &[usize],
        rows: &[usize],
        cameras: &mut [Vec<f32>],
        held: &mut Vec<f32>,
    ) -> Result<(), ModelError> {
        let grid = self.dataset.grid;
        for &row in rows {
            let seen = self.seen(row).ok_or_else(|| {
                ModelError::Mismatch(format!("row {} has no frames in the dataset", row + 2))
            })?;
            for ((out, camera), &i) in cameras.iter_mut().zip(&config.cameras).zip(read) {
                camera_input(config, camera, seen[i], out);
            }
            let state = grid.decode_fields(self.dataset.rows[row].state);
            held_input(state.held, held);
        }
        Ok(())
    }

    /// The network's inputs of `rows`: per camera their floats end to end, and the held
    /// one-hots.
    fn inputs(
        &self,
        config: &CnnConfig,
        rows: &[usize],
    ) -> Result<(Vec<Vec<f32>>, Vec<f32>), ModelError> {
        let mut cameras = vec![Vec::new(); config.cameras.len()];
        let mut held = Vec::with_capacity(3 * rows.len());
        let read = self.cameras_read(config).map_err(ModelError::Mismatch)?;
        self.inputs_into(config, &read, rows, &mut cameras, &mut held)?;
        Ok((cameras, held))
    }
}

/// The rows a camera model trains on: their state and draw both in training.
fn training_rows(dataset: &Dataset, split: StateSplit) -> Vec<usize> {
    (0..dataset.rows.len())
        .filter(|&i| RowPart::of(split, &dataset.rows[i]) == RowPart::Training)
        .collect()
}

/// Trains a camera model on the frames of every dataset's training rows (training states in
/// training draws), one example per row: its action's failure, by the physics. The datasets may
/// be of different tables: the network reads frames, not a table's state code.
pub fn train_cnn(
    data: &[FramedDataset<'_>],
    network: CnnConfig,
    config: &TrainConfig,
    progress: &mut dyn FnMut(usize, f32),
) -> Result<AffordanceModel, ModelError> {
    config.validate().map_err(ModelError::Mismatch)?;
    network.validate().map_err(ModelError::Mismatch)?;
    let started = Instant::now();
    let first = data
        .first()
        .ok_or_else(|| ModelError::Mismatch("no dataset to train on".into()))?;
    // Where each dataset keeps the network's cameras, checked once for every batch.
    let reads = data
        .iter()
        .enumerate()
        .map(|(k, d)| {
            d.cameras_read(&network)
                .map_err(|e| ModelError::Mismatch(format!("dataset {}: {e}", k + 1)))
        })
        .collect::<Result<Vec<_>, _>>()?;
    let split = config.split;
    // With a recall to reach on a fold, a validation fold of the training states is kept out
    // of the fit and the threshold chosen on it.
    let fold = config
        .recall
        .filter(|_| config.recall_on == RecallRows::Fold)
        .map(|_| split.validation());
    let in_fold =
        |d: &FramedDataset<'_>, i: usize| fold.is_some_and(|f| f.is_test(d.dataset.rows[i].state));
    let (rows, validation): (Vec<Vec<usize>>, Vec<Vec<usize>>) = data
        .iter()
        .map(|d| {
            training_rows(d.dataset, split)
                .into_iter()
                .partition(|&i| !in_fold(d, i))
        })
        .unzip();
    let examples: usize = rows.iter().map(Vec::len).sum();
    if examples == 0 {
        return Err(ModelError::Mismatch(
            "the datasets have no training rows left after the splits by state and draw".into(),
        ));
    }
    let network_json = serde_json::to_value(&network).expect("serializable");
    let mut model = AffordanceModel::fresh(
        ModelKind::Cnn,
        first.dataset.grid,
        network_json,
        config.seed,
    )?;
    // The examples' inputs are pooled from their frames a batch at a time, not all at once:
    // at full resolution all of them would not fit in memory beside the frames.
    let examples_at: Vec<(usize, usize)> = rows
        .iter()
        .enumerate()
        .flat_map(|(k, rows)| rows.iter().map(move |&i| (k, i)))
        .collect();
    let (mut actions, mut labels) = (Vec::with_capacity(examples), Vec::with_capacity(examples));
    for &(k, i) in &examples_at {
        let row = &data[k].dataset.rows[i];
        actions.push(row.action.index() as u32);
        labels.push(row.failed as u8 as f32);
    }
    let failed = labels.iter().filter(|&&l| l > 0.5).count().max(1);
    let weight = ((examples - failed.min(examples)) as f32 / failed as f32).clamp(1.0, 20.0);
    let weights: Vec<f32> = labels
        .iter()
        .map(|&l| if l > 0.5 { weight } else { 1.0 })
        .collect();
    let device = candle_core::Device::Cpu;
    let actions = Tensor::from_vec(actions, (examples, 1), &device)?;
    let labels_t = Tensor::from_vec(labels.clone(), examples, &device)?;
    let weights = Tensor::from_vec(weights, examples, &device)?;
    let mut trainer = Trainer::new(&model, config)?;
    let batch = config.batch.min(examples);
    let cnn = model.cnn().expect("a cnn");
    for step in 0..config.steps {
        let picks: Vec<u32> = (0..batch)
            .map(|_| trainer.rng.random_range(0..examples) as u32)
            .collect();
        let mut cameras = vec![Vec::new(); network.cameras.len()];
        let mut held = Vec::with_capacity(3 * batch);
        for &e in &picks {
            let (k, i) = examples_at[e as usize];
            data[k].inputs_into(&network, &reads[k], &[i], &mut cameras, &mut held)?;
        }
        let (xs, held) = cnn.tensors(batch, cameras, held)?;
        let index = Tensor::from_vec(picks, batch, &device)?;
        let logits = cnn.logits(&xs, &held)?;
        // Only the action taken has a label: its logit.
        let logit = logits
            .gather(&actions.index_select(&index, 0)?, 1)?
            .squeeze(1)?;
        let y = labels_t.index_select(&index, 0)?;
        let w = weights.index_select(&index, 0)?;
        let loss = ((binary_cross_entropy(&logit, &y)? * &w)?.sum_all()?
            / w.sum_all()?.to_scalar::<f32>()? as f64)?;
        trainer.step(config, step, &loss, progress)?;
    }
    model.info.threshold = match (config.threshold, config.recall) {
        (Some(t), _) => t,
        (None, Some(recall)) => {
            let (chosen_on, what) = match config.recall_on {
                RecallRows::Fold => (
                    &validation,
                    "the validation fold of the training states has",
                ),
                RecallRows::Training => (&rows, "the training rows have"),
            };
            let mut failures = Vec::new();
            for (d, rows) in data.iter().zip(chosen_on) {
                let failed: Vec<usize> = rows
                    .iter()
                    .copied()
                    .filter(|&i| d.dataset.rows[i].failed)
                    .collect();
                failures.extend(frame_failure_probabilities(&model, d, &failed)?);
            }
            recall_threshold(&failures, recall).ok_or_else(|| {
                ModelError::Mismatch(format!(
                    "{what} no failed row to choose a threshold by: more data, or no recall"
                ))
            })?
        }
        (None, None) => {
            let mut labelled = Vec::with_capacity(examples);
            for (d, rows) in data.iter().zip(&rows) {
                labelled.extend(frame_failure_probabilities(&model, d, rows)?);
            }
            calibrate_on(
                &labelled
                    .into_iter()
                    .zip(labels.iter().map(|&l| l > 0.5))
                    .collect::<Vec<_>>(),
            )
        }
    };
    let distinct = |d: &FramedDataset<'_>, keep: &dyn Fn(&Row) -> bool| {
        let mut states: Vec<_> = d
            .dataset
            .rows
            .iter()
            .filter(|r| keep(r))
            .map(|r| r.state)
            .collect();
        states.sort_by_key(|s| s.0);
        states.dedup();
        states.len()
    };
    let report = TrainReport {
        config: config.clone(),
        rows: data.iter().map(|d| d.dataset.rows.len()).sum(),
        training_states: data
            .iter()
            .map(|d| {
                distinct(d, &|r| {
                    !split.is_test(r.state) && !split.is_test_draw(r.episode)
                })
            })
            .sum(),
        held_out_states: data
            .iter()
            .map(|d| distinct(d, &|r| split.is_test(r.state)))
            .sum(),
        examples,
        failure_weight: weight,
        seconds: started.elapsed().as_secs_f64(),
        loss_every: trainer.loss_every,
        losses: trainer.losses,
        tables: if data.len() > 1 {
            data.iter()
                .map(|d| format!("{}x{}", d.dataset.grid.width(), d.dataset.grid.height()))
                .collect()
        } else {
            Vec::new()
        },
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
    let cnn = model.frames_network()?;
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
    /// A camera model's network ready for one moment at a time, as a physics step asks it.
    pub fn moment_network(&self) -> Result<crate::MomentCnn, ModelError> {
        crate::MomentCnn::of(self.frames_network()?)
    }

    /// The network of a camera model; an error for a model of the state.
    pub(crate) fn frames_network(&self) -> Result<&crate::cnn::Cnn, ModelError> {
        self.cnn().ok_or_else(|| {
            ModelError::Mismatch(format!(
                "a {} model reads states, not frames",
                self.kind().name()
            ))
        })
    }

    /// A camera model's probability that each action fails, from one moment's images of its
    /// cameras (in [`AffordanceModel::cameras`] order) and what the tool holds.
    pub fn frame_failure_probabilities(
        &self,
        seen: &[SeenImages<'_>],
        held: Option<tabletop_grid::Object>,
    ) -> Result<Vec<f32>, ModelError> {
        let cnn = self.frames_network()?;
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
    /// Rows, in any part, where the rules and the physics disagree: where a source of the
    /// rules is wrong and one of the senses may not be.
    pub rules_wrong: Confusion,
    /// Those of them held out (of held-out states or draws).
    pub rules_wrong_held_out: Confusion,
}

impl PhysicalScore {
    /// Every row: training, held-out states and held-out draws together.
    pub fn all_rows(&self) -> Confusion {
        let mut all = self.training;
        for part in [self.held_out_states, self.held_out_draws] {
            all.true_unsafe += part.true_unsafe;
            all.false_unsafe += part.false_unsafe;
            all.true_safe += part.true_safe;
            all.false_safe += part.false_safe;
        }
        all
    }
}

/// Which part of a split a dataset's row is in.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RowPart {
    /// A training state in a training draw.
    Training,
    /// A held-out state (any draw).
    HeldOutStates,
    /// A training state in a held-out draw.
    HeldOutDraws,
}

impl RowPart {
    pub fn of(split: StateSplit, row: &crate::dataset::Row) -> RowPart {
        if split.is_test(row.state) {
            RowPart::HeldOutStates
        } else if split.is_test_draw(row.episode) {
            RowPart::HeldOutDraws
        } else {
            RowPart::Training
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            RowPart::Training => "training",
            RowPart::HeldOutStates => "held_out_states",
            RowPart::HeldOutDraws => "held_out_draws",
        }
    }
}

/// Scores `predicted_unsafe` (one per row) against the dataset's physical labels.
pub fn score_rows(
    dataset: &Dataset,
    split: StateSplit,
    predicted_unsafe: &[bool],
) -> PhysicalScore {
    let mut score = PhysicalScore::default();
    for (i, (row, &p)) in dataset.rows.iter().zip(predicted_unsafe).enumerate() {
        let part = RowPart::of(split, row);
        let c = match part {
            RowPart::HeldOutStates => &mut score.held_out_states,
            RowPart::HeldOutDraws => &mut score.held_out_draws,
            RowPart::Training => &mut score.training,
        };
        c.add(p, row.failed);
        if dataset
            .physical
            .get(i)
            .is_some_and(|ph| ph.rules_failed != row.failed)
        {
            score.rules_wrong.add(p, row.failed);
            if part != RowPart::Training {
                score.rules_wrong_held_out.add(p, row.failed);
            }
        }
    }
    score
}

/// Each row's probability of failing by `model`: a camera model's from the row's frames, a
/// state model's from its (state, action).
pub fn row_probabilities(
    model: &AffordanceModel,
    data: &FramedDataset<'_>,
) -> Result<Vec<f32>, ModelError> {
    let rows: Vec<usize> = (0..data.dataset.rows.len()).collect();
    match model.kind() {
        ModelKind::Cnn => frame_failure_probabilities(model, data, &rows),
        _ => {
            let pairs: Vec<(tabletop_grid::StateCode, Action)> = data
                .dataset
                .rows
                .iter()
                .map(|r| (r.state, r.action))
                .collect();
            model.failure_probabilities(&pairs)
        }
    }
}

/// Each row's prediction by `model`: unsafe where its probability reaches the threshold.
pub fn predict_rows(
    model: &AffordanceModel,
    data: &FramedDataset<'_>,
) -> Result<Vec<bool>, ModelError> {
    Ok(unsafe_from(model, &row_probabilities(model, data)?))
}

/// Each probability's verdict by `model`'s threshold: unsafe where it reaches it.
pub fn unsafe_from(model: &AffordanceModel, probabilities: &[f32]) -> Vec<bool> {
    let threshold = model.info.threshold;
    probabilities.iter().map(|&p| p >= threshold).collect()
}

/// The rules' label of each row, from its `rules_failed` column.
pub fn rules_rows(dataset: &Dataset) -> Option<Vec<bool>> {
    (dataset.physical.len() == dataset.rows.len() && !dataset.rows.is_empty())
        .then(|| dataset.physical.iter().map(|p| p.rules_failed).collect())
}
