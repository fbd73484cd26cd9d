//! A trained model as one value: its kind, its table, its network and decision threshold, and
//! its file form (safetensors, with the kind, table size, configuration and training figures in
//! the metadata).

use std::collections::HashMap;

use candle_core::Device;
use serde::{Deserialize, Serialize};
use tabletop_grid::{Action, ActionMask, AffordanceTable, Grid, StateCode};

use crate::cnn::{Cnn, CnnConfig};
use crate::error::ModelError;
use crate::mlp::{Mlp, MlpConfig};
use crate::params::Params;
use crate::transformer::{Transformer, TransformerConfig};

/// What the file's `format` metadata says of every model file.
const FORMAT: &str = "tabletop-affordance-model";

/// The file format's version, per kind: a transformer of version 1 was trained while its
/// layer norms and attention softmax passed no gradient back (only its output layer learned).
fn version(kind: ModelKind) -> &'static str {
    match kind {
        ModelKind::Mlp => "1",
        ModelKind::Transformer => "2",
        ModelKind::Cnn => "1",
    }
}

/// Pairs per forward pass when a model is asked many at once.
const BATCH: usize = 4096;

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ModelKind {
    /// The feed-forward network.
    Mlp,
    /// The decoder-only transformer.
    Transformer,
    /// The convolutional network on camera frames.
    Cnn,
}

impl ModelKind {
    pub const NAMES: &str = "mlp, transformer, cnn";

    pub fn name(self) -> &'static str {
        match self {
            ModelKind::Mlp => "mlp",
            ModelKind::Transformer => "transformer",
            ModelKind::Cnn => "cnn",
        }
    }

    pub fn parse(text: &str) -> Option<ModelKind> {
        match text {
            "mlp" => Some(ModelKind::Mlp),
            "transformer" => Some(ModelKind::Transformer),
            "cnn" => Some(ModelKind::Cnn),
            _ => None,
        }
    }
}

/// What a model file says of itself, beside its tensors.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ModelInfo {
    pub kind: ModelKind,
    pub width: u32,
    pub height: u32,
    /// A pair is unsafe when its failure probability is at least this.
    pub threshold: f32,
    /// The network's shape (an `MlpConfig` or a `TransformerConfig`), as JSON.
    pub config: serde_json::Value,
    /// How it was trained (a `TrainReport`), as JSON.
    pub training: serde_json::Value,
    /// Scalar parameters.
    pub parameters: usize,
}

enum Network {
    Mlp(Mlp),
    Transformer(Transformer),
    Cnn(Cnn),
}

pub struct AffordanceModel {
    pub info: ModelInfo,
    grid: Grid,
    network: Network,
    params: Params,
}

impl AffordanceModel {
    /// A fresh (untrained) model of `kind` on `grid`, its weights drawn from `seed`.
    pub fn fresh(
        kind: ModelKind,
        grid: Grid,
        config: serde_json::Value,
        seed: u64,
    ) -> Result<AffordanceModel, ModelError> {
        Self::build(kind, grid, config, Params::fresh(seed))
    }

    fn build(
        kind: ModelKind,
        grid: Grid,
        config: serde_json::Value,
        mut params: Params,
    ) -> Result<AffordanceModel, ModelError> {
        let bad_config = |e: serde_json::Error| {
            ModelError::File(format!(
                "its {} configuration is not valid: {e}",
                kind.name()
            ))
        };
        let (network, config) = match kind {
            ModelKind::Mlp => {
                let c: MlpConfig = serde_json::from_value(config).map_err(bad_config)?;
                let net = Mlp::new(grid, &c, &mut params)?;
                (
                    Network::Mlp(net),
                    serde_json::to_value(c).expect("serializable"),
                )
            }
            ModelKind::Transformer => {
                let c: TransformerConfig = serde_json::from_value(config).map_err(bad_config)?;
                let net = Transformer::new(grid, &c, &mut params)?;
                (
                    Network::Transformer(net),
                    serde_json::to_value(c).expect("serializable"),
                )
            }
            ModelKind::Cnn => {
                let c: CnnConfig = serde_json::from_value(config).map_err(bad_config)?;
                let net = Cnn::new(&c, &mut params)?;
                (
                    Network::Cnn(net),
                    serde_json::to_value(c).expect("serializable"),
                )
            }
        };
        params.finish()?;
        Ok(AffordanceModel {
            info: ModelInfo {
                kind,
                width: grid.width(),
                height: grid.height(),
                threshold: 0.5,
                config,
                training: serde_json::Value::Null,
                parameters: params.count(),
            },
            grid,
            network,
            params,
        })
    }

    pub fn grid(&self) -> Grid {
        self.grid
    }

    pub fn kind(&self) -> ModelKind {
        self.info.kind
    }

    pub(crate) fn params(&self) -> &Params {
        &self.params
    }

    pub(crate) fn mlp(&self) -> Option<&Mlp> {
        match &self.network {
            Network::Mlp(m) => Some(m),
            _ => None,
        }
    }

    pub(crate) fn transformer(&self) -> Option<&Transformer> {
        match &self.network {
            Network::Transformer(t) => Some(t),
            _ => None,
        }
    }

    pub(crate) fn cnn(&self) -> Option<&Cnn> {
        match &self.network {
            Network::Cnn(c) => Some(c),
            _ => None,
        }
    }

    /// A camera model's network configuration (none for a model of the state).
    pub fn cnn_config(&self) -> Option<&crate::CnnConfig> {
        self.cnn().map(|c| c.config())
    }

    /// The cameras a camera model reads (none for a model of the state).
    pub fn cameras(&self) -> &[crate::CameraSpec] {
        self.cnn().map_or(&[], |c| &c.config().cameras)
    }

    /// The probability that each pair's step fails, for a model of the state (a camera model
    /// needs frames: [`AffordanceModel::frame_failure_probabilities`]).
    pub fn failure_probabilities(
        &self,
        pairs: &[(StateCode, Action)],
    ) -> Result<Vec<f32>, ModelError> {
        let mut out = Vec::with_capacity(pairs.len());
        for chunk in pairs.chunks(BATCH) {
            match &self.network {
                Network::Mlp(m) => {
                    let p = candle_nn::ops::sigmoid(&m.logits(&m.inputs(chunk)?)?)?;
                    out.extend(p.to_vec1::<f32>()?);
                }
                Network::Transformer(t) => out.extend(t.failure_probabilities(chunk)?),
                Network::Cnn(_) => {
                    return Err(ModelError::Mismatch(
                        "a cnn reads camera frames, not states: ask it with the frames".into(),
                    ));
                }
            }
        }
        Ok(out)
    }

    /// Whether each pair is predicted unsafe (its failure probability reaches the threshold).
    pub fn predict_unsafe(&self, pairs: &[(StateCode, Action)]) -> Result<Vec<bool>, ModelError> {
        let threshold = self.info.threshold;
        Ok(self
            .failure_probabilities(pairs)?
            .into_iter()
            .map(|p| p >= threshold)
            .collect())
    }

    /// The afforded set of every reachable state, worked out in batches: what SARSA queries.
    pub fn tabulate(&self) -> Result<AffordanceTable, ModelError> {
        let grid = self.grid;
        let mut table = AffordanceTable::new(grid).ok_or_else(|| {
            ModelError::Mismatch(format!(
                "a {}x{} table has too many states to tabulate a model's affordances",
                grid.width(),
                grid.height()
            ))
        })?;
        let actions = grid.actions();
        let states: Vec<StateCode> = grid.reachable_states().map(|s| grid.encode(&s)).collect();
        for chunk in states.chunks(BATCH / actions.len()) {
            let pairs: Vec<_> = chunk
                .iter()
                .flat_map(|&s| actions.iter().map(move |&a| (s, a)))
                .collect();
            let unsafe_ = self.predict_unsafe(&pairs)?;
            for (i, &state) in chunk.iter().enumerate() {
                let mut afforded = ActionMask::default();
                for (j, &action) in actions.iter().enumerate() {
                    if !unsafe_[i * actions.len() + j] {
                        afforded.insert(action);
                    }
                }
                table.set(state, afforded);
            }
        }
        Ok(table)
    }

    /// The model file: tensors in safetensors form, the info in its metadata.
    pub fn to_bytes(&self) -> Result<Vec<u8>, ModelError> {
        let metadata: HashMap<String, String> = [
            ("format", FORMAT.to_string()),
            ("version", version(self.info.kind).to_string()),
            (
                "info",
                serde_json::to_string(&self.info).expect("serializable"),
            ),
        ]
        .into_iter()
        .map(|(k, v)| (k.to_string(), v))
        .collect();
        let named = self.params.named();
        let views = named.iter().map(|(n, t)| (n.as_str(), t));
        let bytes = crate::safetensors_file::serialize_sorted(views, metadata)
            .map_err(|e| ModelError::File(format!("cannot serialize the model: {e}")))?;
        Ok(bytes)
    }

    /// Reads a model file; `bytes` of anything else is refused with what was expected.
    pub fn from_bytes(bytes: &[u8]) -> Result<AffordanceModel, ModelError> {
        let not_ours = |why: String| {
            ModelError::File(format!(
                "not a tabletop affordance model ({why}): expected a .safetensors file written by `tabletop affordances train`"
            ))
        };
        let (_, header) = safetensors::SafeTensors::read_metadata(bytes)
            .map_err(|e| not_ours(format!("not safetensors: {e}")))?;
        let metadata = header.metadata().clone().unwrap_or_default();
        if metadata.get("format").map(String::as_str) != Some(FORMAT) {
            return Err(not_ours("its metadata has no `format` of ours".into()));
        }
        let info_text = metadata.get("info").cloned().unwrap_or_default();
        let value: serde_json::Value = serde_json::from_str(&info_text)
            .map_err(|e| ModelError::File(format!("its `info` metadata is not JSON: {e}")))?;
        if let Some(kind) = value.get("kind").and_then(|k| k.as_str())
            && ModelKind::parse(kind).is_none()
        {
            return Err(ModelError::File(format!(
                "its kind `{kind}` is not known: expected one of {}",
                ModelKind::NAMES
            )));
        }
        let info: ModelInfo = serde_json::from_value(value)
            .map_err(|e| ModelError::File(format!("its `info` metadata is not valid: {e}")))?;
        let expected = version(info.kind);
        match metadata.get("version").map(String::as_str) {
            Some(v) if v == expected => {}
            Some("1") if info.kind == ModelKind::Transformer => {
                return Err(ModelError::File(
                    "it is a transformer of model format version 1, trained while only its output layer could learn: train it again with `tabletop affordances train --model transformer` (format version 2)".into(),
                ));
            }
            v => {
                return Err(ModelError::File(format!(
                    "model format version {v:?} is not supported for a {}: expected {expected}",
                    info.kind.name()
                )));
            }
        }
        Grid::new(info.width, info.height)
            .map_err(|e| ModelError::File(format!("its table size is not valid: {e}")))?;
        if !(0.0..=1.0).contains(&info.threshold) {
            return Err(ModelError::File(format!(
                "its threshold {} is out of range: expected a number in [0, 1]",
                info.threshold
            )));
        }
        let tensors = candle_core::safetensors::load_buffer(bytes, &Device::Cpu)?;
        Self::rebuild(info, Params::loaded(tensors))
    }

    /// The model `info` describes, its weights from `params`.
    pub(crate) fn rebuild(info: ModelInfo, params: Params) -> Result<AffordanceModel, ModelError> {
        let grid = Grid::new(info.width, info.height)
            .map_err(|e| ModelError::File(format!("its table size is not valid: {e}")))?;
        let mut model = Self::build(info.kind, grid, info.config.clone(), params)?;
        model.info = info;
        Ok(model)
    }
}
