//! A camera model that learns as a run goes, from the run's own outcomes (the paper's
//! "learning continuously on this stream of data"): each step the agent takes is an example —
//! the frames its action was chosen from, what the tool held, the action, whether it failed —
//! kept in a replay buffer of the last `capacity`; every `every` examples the network takes
//! `steps` AdamW steps on batches drawn half from the failures kept (when there are any), half
//! from all. No environment step is spent on it. Its whole state (weights, the optimiser's
//! moments, the buffer, its random stream) is saved and restored with a run's checkpoint, so a
//! resumed run learns as an uninterrupted one.

use std::collections::HashMap;

use candle_core::{Device, Tensor, Var};
use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64Mcg;
use safetensors::tensor::SafeTensors;
use serde::{Deserialize, Serialize};
use tabletop_grid::Object;

use crate::cnn::{SeenImages, moment_inputs};
use crate::error::ModelError;
use crate::model::{AffordanceModel, ModelInfo};
use crate::params::Params;
use crate::transformer::binary_cross_entropy;

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OnlineConfig {
    /// Examples kept (the oldest dropped first).
    pub capacity: usize,
    /// An update after every this many examples.
    pub every: usize,
    /// AdamW steps per update.
    pub steps: usize,
    pub batch: usize,
    pub learning_rate: f64,
    pub weight_decay: f64,
}

impl Default for OnlineConfig {
    fn default() -> OnlineConfig {
        OnlineConfig {
            capacity: 2048,
            every: 16,
            steps: 4,
            batch: 32,
            learning_rate: 1e-3,
            weight_decay: 1e-4,
        }
    }
}

impl OnlineConfig {
    /// For a model trained on a dataset: a tenth of the rate, so that one run's few thousand
    /// steps refine what it learned from far more rows rather than overwrite it.
    pub fn fine_tuning() -> OnlineConfig {
        OnlineConfig {
            learning_rate: 1e-4,
            ..OnlineConfig::default()
        }
    }
}

/// One example: the network's inputs, the action, its outcome.
#[derive(Clone, Debug, PartialEq)]
struct Example {
    cameras: Vec<Vec<f32>>,
    held: [f32; 3],
    action: u32,
    failed: bool,
}

/// AdamW as candle's, with its moments kept where they can be saved.
struct AdamW {
    vars: Vec<Var>,
    moments: Vec<(Tensor, Tensor)>,
    step: u32,
}

const BETA1: f64 = 0.9;
const BETA2: f64 = 0.999;
const EPS: f64 = 1e-8;

impl AdamW {
    fn new(vars: Vec<Var>) -> Result<AdamW, ModelError> {
        let moments = vars
            .iter()
            .map(|v| Ok((v.zeros_like()?, v.zeros_like()?)))
            .collect::<Result<Vec<_>, ModelError>>()?;
        Ok(AdamW {
            vars,
            moments,
            step: 0,
        })
    }

    fn step(&mut self, loss: &Tensor, lr: f64, weight_decay: f64) -> Result<(), ModelError> {
        let grads = loss.backward()?;
        self.step += 1;
        let scale_m = 1.0 / (1.0 - BETA1.powi(self.step as i32));
        let scale_v = 1.0 / (1.0 - BETA2.powi(self.step as i32));
        for (var, (m, v)) in self.vars.iter().zip(&mut self.moments) {
            if let Some(g) = grads.get(var) {
                let next_m = ((&*m * BETA1)? + (g * (1.0 - BETA1))?)?;
                let next_v = ((&*v * BETA2)? + (g.sqr()? * (1.0 - BETA2))?)?;
                let adjusted = ((&next_m * scale_m)? / ((&next_v * scale_v)?.sqrt()? + EPS)?)?;
                let next = ((var.as_tensor() * (1.0 - lr * weight_decay))? - (adjusted * lr)?)?;
                var.set(&next)?;
                // Detached: kept with their graph, each step's moments would hold the last
                // one's and the gradient's, back to the first forward pass (gigabytes an hour).
                *m = next_m.detach();
                *v = next_v.detach();
            }
        }
        Ok(())
    }
}

/// A camera model learning from a run's outcomes.
pub struct OnlineModel {
    model: AffordanceModel,
    config: OnlineConfig,
    adam: AdamW,
    buffer: Vec<Example>,
    /// Examples added so far (the next one goes to slot `added % capacity`).
    added: u64,
    updates: u64,
    rng: Pcg64Mcg,
}

/// What the online state's metadata says besides its tensors.
#[derive(Serialize, Deserialize)]
struct Saved {
    info: ModelInfo,
    config: OnlineConfig,
    adam_step: u32,
    added: u64,
    updates: u64,
    rng: Pcg64Mcg,
    actions: Vec<u32>,
    failed: Vec<bool>,
    held: Vec<[f32; 3]>,
}

const ONLINE_FORMAT: &str = "tabletop-online-affordances";

impl OnlineModel {
    /// `model` (a camera model: fresh, or trained on a dataset) learning on from here.
    pub fn new(
        model: AffordanceModel,
        config: OnlineConfig,
        seed: u64,
    ) -> Result<OnlineModel, ModelError> {
        if model.cnn().is_none() {
            return Err(ModelError::Mismatch(format!(
                "a {} model reads states: only a camera model (cnn) learns online here",
                model.kind().name()
            )));
        }
        if config.capacity == 0 || config.every == 0 || config.batch == 0 {
            return Err(ModelError::Mismatch(
                "capacity, every and batch must be positive".into(),
            ));
        }
        let adam = AdamW::new(model.params().vars())?;
        Ok(OnlineModel {
            model,
            config,
            adam,
            buffer: Vec::new(),
            added: 0,
            updates: 0,
            rng: Pcg64Mcg::seed_from_u64(seed),
        })
    }

    /// The model as it stands.
    pub fn model(&self) -> &AffordanceModel {
        &self.model
    }

    /// Updates made so far.
    pub fn updates(&self) -> u64 {
        self.updates
    }

    /// Whether any optimiser moment still carries a computation graph: one that does keeps
    /// every earlier step's tensors alive, so memory grows with the run (a run was once
    /// killed for it at 23 GB).
    pub fn moments_hold_graphs(&self) -> bool {
        self.adam
            .moments
            .iter()
            .any(|(m, v)| m.track_op() || v.track_op())
    }

    /// Examples seen so far.
    pub fn examples(&self) -> u64 {
        self.added
    }

    /// Learns from one step: the images its action was chosen from (one per camera of the
    /// model), what the tool held, the action, and whether it failed. Returns whether the
    /// network was updated (its answers may then differ).
    pub fn add(
        &mut self,
        seen: &[SeenImages<'_>],
        held: Option<Object>,
        action: usize,
        failed: bool,
    ) -> Result<bool, ModelError> {
        let cnn = self.model.cnn().expect("a cnn");
        let (cameras, held) = moment_inputs(cnn.config(), seen, held);
        let example = Example {
            cameras,
            held,
            action: action as u32,
            failed,
        };
        let slot = (self.added % self.config.capacity as u64) as usize;
        if slot < self.buffer.len() {
            self.buffer[slot] = example;
        } else {
            self.buffer.push(example);
        }
        self.added += 1;
        if !self.added.is_multiple_of(self.config.every as u64) {
            return Ok(false);
        }
        for _ in 0..self.config.steps {
            self.update_step()?;
        }
        self.updates += 1;
        Ok(true)
    }

    /// One AdamW step on a batch drawn half from the failures kept, half from all.
    fn update_step(&mut self) -> Result<(), ModelError> {
        let failures: Vec<usize> = (0..self.buffer.len())
            .filter(|&i| self.buffer[i].failed)
            .collect();
        let batch: Vec<usize> = (0..self.config.batch)
            .map(|k| {
                if k % 2 == 0 && !failures.is_empty() {
                    failures[self.rng.random_range(0..failures.len())]
                } else {
                    self.rng.random_range(0..self.buffer.len())
                }
            })
            .collect();
        let cnn = self.model.cnn().expect("a cnn");
        let mut cameras = vec![Vec::new(); cnn.config().cameras.len()];
        let mut held = Vec::with_capacity(3 * batch.len());
        for &i in &batch {
            let e = &self.buffer[i];
            for (out, x) in cameras.iter_mut().zip(&e.cameras) {
                out.extend_from_slice(x);
            }
            held.extend_from_slice(&e.held);
        }
        let (xs, held) = cnn.tensors(batch.len(), cameras, held)?;
        let actions: Vec<u32> = batch.iter().map(|&i| self.buffer[i].action).collect();
        let labels: Vec<f32> = batch
            .iter()
            .map(|&i| self.buffer[i].failed as u8 as f32)
            .collect();
        let actions = Tensor::from_vec(actions, (batch.len(), 1), &Device::Cpu)?;
        let labels = Tensor::from_vec(labels, batch.len(), &Device::Cpu)?;
        let logit = cnn.logits(&xs, &held)?.gather(&actions, 1)?.squeeze(1)?;
        let loss = binary_cross_entropy(&logit, &labels)?.mean_all()?;
        self.adam
            .step(&loss, self.config.learning_rate, self.config.weight_decay)
    }

    /// The whole state, in safetensors form: the weights (`model.NAME`), the optimiser's
    /// moments (`adam.m.I`, `adam.v.I`), the buffer's inputs (`buffer.cameraK`), the rest in
    /// the metadata.
    pub fn to_bytes(&self) -> Result<Vec<u8>, ModelError> {
        let mut tensors: Vec<(String, Tensor)> = self
            .model
            .params()
            .named()
            .into_iter()
            .map(|(n, t)| (format!("model.{n}"), t))
            .collect();
        for (i, (m, v)) in self.adam.moments.iter().enumerate() {
            tensors.push((format!("adam.m.{i}"), m.clone()));
            tensors.push((format!("adam.v.{i}"), v.clone()));
        }
        let cnn = self.model.cnn().expect("a cnn");
        for (k, camera) in cnn.config().cameras.iter().enumerate() {
            let len = cnn.config().input_len(camera);
            let values: Vec<f32> = self
                .buffer
                .iter()
                .flat_map(|e| e.cameras[k].iter().copied())
                .collect();
            tensors.push((
                format!("buffer.camera{k}"),
                Tensor::from_vec(values, (self.buffer.len(), len), &Device::Cpu)?,
            ));
        }
        let saved = Saved {
            info: self.model.info.clone(),
            config: self.config.clone(),
            adam_step: self.adam.step,
            added: self.added,
            updates: self.updates,
            rng: self.rng.clone(),
            actions: self.buffer.iter().map(|e| e.action).collect(),
            failed: self.buffer.iter().map(|e| e.failed).collect(),
            held: self.buffer.iter().map(|e| e.held).collect(),
        };
        let metadata: HashMap<String, String> = [
            ("format".to_string(), ONLINE_FORMAT.to_string()),
            (
                "state".to_string(),
                serde_json::to_string(&saved).expect("serializable"),
            ),
        ]
        .into_iter()
        .collect();
        let views = tensors.iter().map(|(n, t)| (n.as_str(), t));
        crate::safetensors_file::serialize_sorted(views, metadata)
            .map_err(|e| ModelError::File(format!("cannot serialize the online model: {e}")))
    }

    /// The state [`OnlineModel::to_bytes`] wrote.
    pub fn from_bytes(bytes: &[u8]) -> Result<OnlineModel, ModelError> {
        let bad = |why: String| ModelError::File(format!("not an online affordance state ({why})"));
        let (_, header) = SafeTensors::read_metadata(bytes).map_err(|e| bad(e.to_string()))?;
        let metadata = header.metadata().clone().unwrap_or_default();
        if metadata.get("format").map(String::as_str) != Some(ONLINE_FORMAT) {
            return Err(bad("its metadata has no `format` of ours".into()));
        }
        let saved: Saved = serde_json::from_str(metadata.get("state").map_or("", String::as_str))
            .map_err(|e| bad(format!("its `state` metadata is not valid: {e}")))?;
        let mut tensors = candle_core::safetensors::load_buffer(bytes, &Device::Cpu)?;
        let weights: HashMap<String, Tensor> = tensors
            .iter()
            .filter_map(|(n, t)| n.strip_prefix("model.").map(|n| (n.to_string(), t.clone())))
            .collect();
        let model = AffordanceModel::rebuild(saved.info.clone(), Params::loaded(weights))?;
        let mut adam = AdamW::new(model.params().vars())?;
        for (i, (m, v)) in adam.moments.iter_mut().enumerate() {
            let mut take = |name: String| {
                tensors
                    .remove(&name)
                    .ok_or_else(|| bad(format!("`{name}` is missing")))
            };
            *m = take(format!("adam.m.{i}"))?;
            *v = take(format!("adam.v.{i}"))?;
        }
        adam.step = saved.adam_step;
        let rows = saved.actions.len();
        if saved.failed.len() != rows || saved.held.len() != rows {
            return Err(bad("its buffer's columns differ in length".into()));
        }
        let cameras = model.cnn().map_or(0, |c| c.config().cameras.len());
        let mut columns = Vec::with_capacity(cameras);
        for k in 0..cameras {
            let name = format!("buffer.camera{k}");
            let t = tensors
                .remove(&name)
                .ok_or_else(|| bad(format!("`{name}` is missing")))?;
            columns.push(if rows == 0 {
                Vec::new()
            } else {
                t.to_vec2::<f32>()?
            });
        }
        let buffer = (0..rows)
            .map(|i| Example {
                cameras: columns.iter().map(|c| c[i].clone()).collect(),
                held: saved.held[i],
                action: saved.actions[i],
                failed: saved.failed[i],
            })
            .collect();
        Ok(OnlineModel {
            model,
            config: saved.config,
            adam,
            buffer,
            added: saved.added,
            updates: saved.updates,
            rng: saved.rng,
        })
    }
}
