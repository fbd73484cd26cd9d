//! The paper's feed-forward network: decoded state and action in, the probability that the step
//! fails out, through two fully connected hidden layers of 256 and 64 units.

use candle_core::{Device, Module, Tensor};
use serde::{Deserialize, Serialize};
use tabletop_grid::{Action, Grid, StateCode};

use crate::error::ModelError;
use crate::features::{action_features, state_features, state_width};
use crate::params::Params;

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MlpConfig {
    /// Hidden layer widths (the paper's 256 and 64).
    pub hidden: [usize; 2],
}

impl Default for MlpConfig {
    fn default() -> MlpConfig {
        MlpConfig { hidden: [256, 64] }
    }
}

pub struct Mlp {
    grid: Grid,
    layers: [candle_nn::Linear; 3],
}

impl Mlp {
    pub fn new(grid: Grid, config: &MlpConfig, params: &mut Params) -> Result<Mlp, ModelError> {
        let inputs = state_width(&grid) + grid.action_count();
        let [h1, h2] = config.hidden;
        Ok(Mlp {
            grid,
            layers: [
                params.linear("hidden1", inputs, h1)?,
                params.linear("hidden2", h1, h2)?,
                params.linear("output", h2, 1)?,
            ],
        })
    }

    /// The network's input for each pair, as one `[pairs, inputs]` tensor.
    pub fn inputs(&self, pairs: &[(StateCode, Action)]) -> Result<Tensor, ModelError> {
        let width = state_width(&self.grid) + self.grid.action_count();
        let mut x = Vec::with_capacity(pairs.len() * width);
        for &(state, action) in pairs {
            state_features(&self.grid, state, &mut x);
            action_features(&self.grid, action, &mut x);
        }
        Ok(Tensor::from_vec(x, (pairs.len(), width), &Device::Cpu)?)
    }

    /// The logit of failure for each row of `inputs`, as a `[pairs]` tensor.
    pub fn logits(&self, inputs: &Tensor) -> Result<Tensor, ModelError> {
        let h = self.layers[0].forward(inputs)?.relu()?;
        let h = self.layers[1].forward(&h)?.relu()?;
        Ok(self.layers[2].forward(&h)?.squeeze(1)?)
    }
}
