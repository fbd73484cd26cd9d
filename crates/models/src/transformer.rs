//! The paper's decoder-only transformer, after a character-level language model (GPT): episodes
//! serialized as state, action, state, action, …, with a FAILED token after an action that
//! failed; six layers of masked (causal) self-attention; trained to predict the next token.
//!
//! The vocabulary is every state, every action and FAILED. So that states never seen in training
//! still mean something, a token's embedding is a linear map of its decoded parts (the state's
//! dirty flags and one-hot cells, or the action's one-hot, or the FAILED flag), and the next
//! token's distribution is factored the same way: which kind of token comes next (state, action,
//! FAILED) and, for a state, each of its parts. An action is unsafe in a state when the
//! probability that FAILED follows (state, action) passes the model's threshold.

use candle_core::{D, Device, Module, Tensor};
use serde::{Deserialize, Serialize};
use tabletop_grid::{Action, Grid, StateCode};

use crate::error::ModelError;
use crate::features::{action_features, state_features, state_width};
use crate::params::{Init, LayerNorm, Params};

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TransformerConfig {
    /// Transformer layers (the paper's six).
    pub layers: usize,
    /// Embedding width.
    pub width: usize,
    pub heads: usize,
    /// Longest token sequence the model reads: training windows end on the queried (state,
    /// action) after up to (context − 3) / 2 earlier steps.
    pub context: usize,
}

impl Default for TransformerConfig {
    fn default() -> TransformerConfig {
        TransformerConfig {
            layers: 6,
            width: 64,
            heads: 4,
            // One earlier step: the domain is Markov, and longer windows only cost time (7 or 16
            // tokens on 3x2: no more accurate, 1.4 and 2.6 times slower).
            context: 5,
        }
    }
}

impl TransformerConfig {
    pub fn validate(&self) -> Result<(), String> {
        if self.layers == 0 || self.heads == 0 || self.width == 0 || self.context < 3 {
            return Err("layers, width and heads must be positive and context at least 3".into());
        }
        if !self.width.is_multiple_of(self.heads) {
            return Err(format!(
                "width {} is not a multiple of heads {}",
                self.width, self.heads
            ));
        }
        Ok(())
    }
}

/// One token of a serialized episode.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Token {
    State(StateCode),
    Action(Action),
    Failed,
}

/// The kinds of token, as the kind head orders them.
const KIND_STATE: u32 = 0;
const KIND_ACTION: u32 = 1;
const KIND_FAILED: usize = 2;

impl Token {
    fn kind(self) -> u32 {
        match self {
            Token::State(_) => KIND_STATE,
            Token::Action(_) => KIND_ACTION,
            Token::Failed => KIND_FAILED as u32,
        }
    }
}

struct Block {
    norm1: LayerNorm,
    qkv: candle_nn::Linear,
    projection: candle_nn::Linear,
    norm2: LayerNorm,
    expand: candle_nn::Linear,
    contract: candle_nn::Linear,
}

pub struct Transformer {
    grid: Grid,
    config: TransformerConfig,
    embed: candle_nn::Linear,
    position: Tensor,
    blocks: Vec<Block>,
    norm: LayerNorm,
    /// Every head in one layer: kind (3), dirty flags (n), arm, cup, sponge cells (n each),
    /// held (3), action (actions).
    head: candle_nn::Linear,
}

/// Where each part of the head's output lies.
struct HeadLayout {
    n: usize,
    actions: usize,
}

impl HeadLayout {
    fn kind(&self) -> (usize, usize) {
        (0, 3)
    }
    fn dirty(&self) -> (usize, usize) {
        (3, self.n)
    }
    fn cell(&self, part: usize) -> (usize, usize) {
        (3 + self.n * (1 + part), self.n)
    }
    fn held(&self) -> (usize, usize) {
        (3 + 4 * self.n, 3)
    }
    fn action(&self) -> (usize, usize) {
        (6 + 4 * self.n, self.actions)
    }
    fn width(&self) -> usize {
        6 + 4 * self.n + self.actions
    }
}

/// A batch of windows, ready for the network: inputs and, for training, next-token targets.
pub struct Batch {
    inputs: Tensor,
    targets: Option<Targets>,
    rows: usize,
    length: usize,
}

struct Targets {
    kind: Tensor,
    /// Weight of the kind prediction at position t when it is not a decision: 1 where t has a
    /// next token (in the window and not withheld), else 0.
    valid: Tensor,
    /// Weight of the decision at position t (FAILED or not after the window's last action):
    /// `failure_weight` for FAILED, 1 for a state, 0 elsewhere.
    decision: Tensor,
    is_state: Tensor,
    is_action: Tensor,
    dirty: Tensor,
    cells: [Tensor; 3],
    held: Tensor,
    action: Tensor,
}

impl Transformer {
    pub fn new(
        grid: Grid,
        config: &TransformerConfig,
        params: &mut Params,
    ) -> Result<Transformer, ModelError> {
        config.validate().map_err(ModelError::Mismatch)?;
        let d = config.width;
        let token_width = Self::token_width(&grid);
        let embed = params.linear("embed", token_width, d)?;
        let position = params.tensor("position", &[config.context, d], Init::Uniform(0.02))?;
        let mut blocks = Vec::new();
        for i in 0..config.layers {
            let p = format!("block{i}");
            blocks.push(Block {
                norm1: params.layer_norm(&format!("{p}.norm1"), d)?,
                qkv: params.linear(&format!("{p}.qkv"), d, 3 * d)?,
                projection: params.linear(&format!("{p}.projection"), d, d)?,
                norm2: params.layer_norm(&format!("{p}.norm2"), d)?,
                expand: params.linear(&format!("{p}.expand"), d, 4 * d)?,
                contract: params.linear(&format!("{p}.contract"), 4 * d, d)?,
            });
        }
        let norm = params.layer_norm("norm", d)?;
        let layout = Self::layout(&grid);
        let head = params.linear("head", d, layout.width())?;
        Ok(Transformer {
            grid,
            config: config.clone(),
            embed,
            position,
            blocks,
            norm,
            head,
        })
    }

    pub fn config(&self) -> &TransformerConfig {
        &self.config
    }

    fn layout(grid: &Grid) -> HeadLayout {
        HeadLayout {
            n: grid.cells() as usize,
            actions: grid.action_count(),
        }
    }

    /// A token's parts: state features, action one-hot, FAILED flag, kind one-hot.
    fn token_width(grid: &Grid) -> usize {
        state_width(grid) + grid.action_count() + 1 + 3
    }

    fn push_token(&self, token: Token, out: &mut Vec<f32>) {
        let g = &self.grid;
        let start = out.len();
        match token {
            Token::State(s) => state_features(g, s, out),
            _ => out.resize(start + state_width(g), 0.0),
        }
        match token {
            Token::Action(a) => action_features(g, a, out),
            _ => out.resize(out.len() + g.action_count(), 0.0),
        }
        out.push((token == Token::Failed) as u8 as f32);
        let kind = token.kind() as usize;
        out.extend((0..3).map(|k| (k == kind) as u8 as f32));
    }

    /// Windows of tokens as a batch. Each window is (tokens, how many of its next-token targets
    /// count: targets past it are withheld), and for training ends on a decision: its last
    /// action, then FAILED or a state. Windows shorter than the longest are padded at the end,
    /// which the causal mask keeps from the earlier positions.
    /// `failure_weight`, for a training batch: how much a FAILED target counts against another
    /// token's (failures are rare in experience, and missing one is the costly error).
    pub fn batch(
        &self,
        windows: &[(&[Token], usize)],
        failure_weight: Option<f32>,
    ) -> Result<Batch, ModelError> {
        let rows = windows.len();
        let length = windows.iter().map(|(w, _)| w.len()).max().unwrap_or(1);
        assert!(
            length <= self.config.context,
            "window longer than the context"
        );
        let width = Self::token_width(&self.grid);
        let mut x = Vec::with_capacity(rows * length * width);
        for (window, _) in windows {
            for &token in window.iter() {
                self.push_token(token, &mut x);
            }
            x.resize(x.len() + (length - window.len()) * width, 0.0);
        }
        let inputs = Tensor::from_vec(x, (rows, length, width), &Device::Cpu)?;
        let targets = match failure_weight {
            Some(w) => Some(self.targets(windows, length, w)?),
            None => None,
        };
        Ok(Batch {
            inputs,
            targets,
            rows,
            length,
        })
    }

    fn targets(
        &self,
        windows: &[(&[Token], usize)],
        length: usize,
        failure_weight: f32,
    ) -> Result<Targets, ModelError> {
        let n = self.grid.cells() as usize;
        let count = windows.len() * length;
        let mut kind = vec![0u32; count];
        let mut valid = vec![0f32; count];
        let mut decision = vec![0f32; count];
        let mut is_state = vec![0f32; count];
        let mut is_action = vec![0f32; count];
        let mut dirty = vec![0f32; count * n];
        let mut cells = [vec![0u32; count], vec![0u32; count], vec![0u32; count]];
        let mut held = vec![0u32; count];
        let mut action = vec![0u32; count];
        for (row, (window, targets)) in windows.iter().enumerate() {
            for t in 0..(*targets).min(window.len().saturating_sub(1)) {
                let i = row * length + t;
                let next = window[t + 1];
                kind[i] = next.kind();
                // Only the window's last action decides: earlier ones are history, always safe.
                let decides = matches!(window[t], Token::Action(_)) && t + 2 == window.len();
                if decides {
                    decision[i] = if next == Token::Failed {
                        failure_weight
                    } else {
                        1.0
                    };
                } else {
                    valid[i] = 1.0;
                }
                match next {
                    Token::State(code) => {
                        is_state[i] = 1.0;
                        let s = self.grid.decode_fields(code);
                        for c in 0..n {
                            dirty[i * n + c] = s.is_dirty(c as u8) as u8 as f32;
                        }
                        cells[0][i] = s.arm as u32;
                        cells[1][i] = s.cup as u32;
                        cells[2][i] = s.sponge as u32;
                        held[i] = match s.held {
                            None => 0,
                            Some(tabletop_grid::Object::Cup) => 1,
                            Some(tabletop_grid::Object::Sponge) => 2,
                        };
                    }
                    Token::Action(a) => {
                        is_action[i] = 1.0;
                        action[i] = a.index() as u32;
                    }
                    Token::Failed => {}
                }
            }
        }
        let dev = &Device::Cpu;
        let [arm, cup, sponge] = cells;
        Ok(Targets {
            kind: Tensor::from_vec(kind, count, dev)?,
            valid: Tensor::from_vec(valid, count, dev)?,
            decision: Tensor::from_vec(decision, count, dev)?,
            is_state: Tensor::from_vec(is_state, count, dev)?,
            is_action: Tensor::from_vec(is_action, count, dev)?,
            dirty: Tensor::from_vec(dirty, (count, n), dev)?,
            cells: [
                Tensor::from_vec(arm, count, dev)?,
                Tensor::from_vec(cup, count, dev)?,
                Tensor::from_vec(sponge, count, dev)?,
            ],
            held: Tensor::from_vec(held, count, dev)?,
            action: Tensor::from_vec(action, count, dev)?,
        })
    }

    /// The head's output at every position, `[rows × length, head width]`.
    fn forward(&self, batch: &Batch) -> Result<Tensor, ModelError> {
        let (b, t, d) = (batch.rows, batch.length, self.config.width);
        let h = self.config.heads;
        let dh = d / h;
        // Rows of (b·t, width) between attentions: a linear layer on a 3-d input broadcasts its
        // weight over the batch, and candle sums that weight's gradient back slowly.
        let inputs = batch.inputs.reshape((b * t, ()))?;
        let mut x = self
            .embed
            .forward(&inputs)?
            .reshape((b, t, d))?
            .broadcast_add(&self.position.narrow(0, 0, t)?)?
            .reshape((b * t, d))?;
        // Causal mask: position i attends to positions ≤ i only.
        let mask: Vec<f32> = (0..t * t)
            .map(|i| {
                if i % t > i / t {
                    f32::NEG_INFINITY
                } else {
                    0.0
                }
            })
            .collect();
        let mask = Tensor::from_vec(mask, (t, t), &Device::Cpu)?;
        let scale = 1.0 / (dh as f64).sqrt();
        for block in &self.blocks {
            let qkv = block.qkv.forward(&block.norm1.forward(&x)?)?;
            let qkv = qkv.reshape((b, t, 3, h, dh))?.permute((2, 0, 3, 1, 4))?;
            let q = qkv.get(0)?.contiguous()?;
            let k = qkv.get(1)?.contiguous()?;
            let v = qkv.get(2)?.contiguous()?;
            let scores = (q.matmul(&k.t()?)? * scale)?.broadcast_add(&mask)?;
            // Not `softmax_last_dim`: that fused kernel has no backward pass.
            let attention = candle_nn::ops::softmax(&scores, D::Minus1)?;
            let y = attention.matmul(&v)?.transpose(1, 2)?.reshape((b * t, d))?;
            x = (x + block.projection.forward(&y)?)?;
            // SiLU, not GELU: as accurate here, and GELU's tanh took 40% of a training step.
            let m = block.expand.forward(&block.norm2.forward(&x)?)?.silu()?;
            x = (&x + block.contract.forward(&m)?)?;
        }
        let x = self.norm.forward(&x)?;
        Ok(self.head.forward(&x)?)
    }

    /// The loss of a training batch: the decisions' weighted mean cross-entropy (FAILED or a
    /// state after each window's last action: the affordance) plus the mean next-token loss of
    /// every other prediction, each averaged on its own so that the rare decision is not drowned.
    pub fn loss(&self, batch: &Batch) -> Result<Tensor, ModelError> {
        let targets = batch.targets.as_ref().expect("a training batch");
        let out = self.forward(batch)?;
        let layout = Self::layout(&self.grid);
        let part = |(start, len): (usize, usize)| out.narrow(1, start, len)?.contiguous();
        let picked =
            |(start, len): (usize, usize), target: &Tensor| -> Result<Tensor, ModelError> {
                let logp = candle_nn::ops::log_softmax(&part((start, len))?, D::Minus1)?;
                Ok(logp.gather(&target.unsqueeze(1)?, 1)?.squeeze(1)?)
            };
        let masked_mean = |values: &Tensor, mask: &Tensor| -> Result<Tensor, ModelError> {
            let total = (mask.sum_all()?.to_scalar::<f32>()? as f64).max(1.0);
            Ok(((values * mask)?.sum_all()? / total)?)
        };
        let kind_loss = picked(layout.kind(), &targets.kind)?.neg()?;
        let decision = masked_mean(&kind_loss, &targets.decision)?;
        let kind = masked_mean(&kind_loss, &targets.valid)?;
        // The next state's parts: dirty flags (binary), cells and held object (categorical).
        let dirty_logits = part(layout.dirty())?;
        let dirty = binary_cross_entropy(&dirty_logits, &targets.dirty)?.mean(1)?;
        let mut state = dirty;
        for (i, cell) in targets.cells.iter().enumerate() {
            state = (state - picked(layout.cell(i), cell)?)?;
        }
        state = (state - picked(layout.held(), &targets.held)?)?;
        let state = masked_mean(&state, &targets.is_state)?;
        let action = masked_mean(
            &picked(layout.action(), &targets.action)?.neg()?,
            &targets.is_action,
        )?;
        Ok((((decision + kind)? + state)? + action)?)
    }

    /// The probability that FAILED follows each (state, action), read with no history: the
    /// domain is Markov, and training windows start at every state of an episode.
    pub fn failure_probabilities(
        &self,
        pairs: &[(StateCode, Action)],
    ) -> Result<Vec<f32>, ModelError> {
        let tokens: Vec<[Token; 2]> = pairs
            .iter()
            .map(|&(s, a)| [Token::State(s), Token::Action(a)])
            .collect();
        let windows: Vec<(&[Token], usize)> = tokens.iter().map(|t| (&t[..], 0)).collect();
        let batch = self.batch(&windows, None)?;
        let out = self
            .forward(&batch)?
            .reshape((pairs.len(), 2, ()))?
            .get_on_dim(1, 1)?;
        let (start, len) = Self::layout(&self.grid).kind();
        let kind = candle_nn::ops::softmax_last_dim(&out.narrow(1, start, len)?.contiguous()?)?;
        Ok(kind
            .narrow(1, KIND_FAILED, 1)?
            .squeeze(1)?
            .to_vec1::<f32>()?)
    }
}

/// Per-element binary cross-entropy of `logits` against 0/1 `targets`, computed stably:
/// softplus(x) − y·x.
pub fn binary_cross_entropy(logits: &Tensor, targets: &Tensor) -> Result<Tensor, ModelError> {
    let softplus = (logits.relu()? + (logits.abs()?.neg()?.exp()? + 1.0)?.log()?)?;
    Ok((softplus - (targets * logits)?)?)
}

/// The dataset's episodes as token sequences over training states only: an episode is cut where
/// a held-out state appears, and a target that would be a held-out state is withheld. Each
/// sequence comes with how many of its next-token targets count.
pub fn serialize(
    dataset: &crate::Dataset,
    is_test: impl Fn(StateCode) -> bool,
) -> Vec<(Vec<Token>, usize)> {
    let mut sequences = Vec::new();
    let mut current: Vec<Token> = Vec::new();
    let mut flush = |current: &mut Vec<Token>, targets: usize| {
        if current.len() >= 2 {
            sequences.push((std::mem::take(current), targets));
        }
        current.clear();
    };
    for episode in dataset.episodes() {
        for row in episode {
            if is_test(row.state) {
                let targets = current.len().saturating_sub(1);
                flush(&mut current, targets);
                continue;
            }
            current.push(Token::State(row.state));
            current.push(Token::Action(row.action));
            if row.failed {
                current.push(Token::Failed);
            }
        }
        // The episode's last state (final, or where it was truncated) closes it.
        if let Some(last) = episode.last()
            && !last.failed
            && !current.is_empty()
            && !is_test(last.next_state)
        {
            current.push(Token::State(last.next_state));
        }
        let targets = current.len().saturating_sub(1);
        flush(&mut current, targets);
    }
    sequences
}
