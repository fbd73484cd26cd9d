//! The parameters of a model: made fresh from a seeded generator (candle's CPU generator cannot
//! be seeded, and a run must be repeatable), or read back from a model file. Both go through the
//! same builder code, so a saved model is rebuilt exactly as it was trained.

use std::collections::HashMap;

use candle_core::{DType, Device, Tensor, Var};
use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64Mcg;

use crate::error::ModelError;

/// How a fresh tensor starts.
#[derive(Clone, Copy)]
pub enum Init {
    /// Uniform in ±bound.
    Uniform(f64),
    Zeros,
    Ones,
}

enum Source {
    Fresh(Pcg64Mcg),
    Loaded(HashMap<String, Tensor>),
}

/// Layer normalisation over the last dimension, made of differentiable tensor ops: candle_nn's
/// `LayerNorm` runs a fused kernel with no backward pass on contiguous input, which would
/// silently stop every gradient at it.
pub struct LayerNorm {
    weight: Tensor,
    bias: Tensor,
}

impl candle_core::Module for LayerNorm {
    fn forward(&self, x: &Tensor) -> candle_core::Result<Tensor> {
        let x = x.broadcast_sub(&x.mean_keepdim(candle_core::D::Minus1)?)?;
        let variance = x.sqr()?.mean_keepdim(candle_core::D::Minus1)?;
        x.broadcast_div(&(variance + 1e-5)?.sqrt()?)?
            .broadcast_mul(&self.weight)?
            .broadcast_add(&self.bias)
    }
}

pub struct Params {
    source: Source,
    /// Every parameter, in creation order, with its name.
    vars: Vec<(String, Var)>,
}

impl Params {
    pub fn fresh(seed: u64) -> Params {
        Params {
            source: Source::Fresh(Pcg64Mcg::seed_from_u64(seed)),
            vars: Vec::new(),
        }
    }

    pub fn loaded(tensors: HashMap<String, Tensor>) -> Params {
        Params {
            source: Source::Loaded(tensors),
            vars: Vec::new(),
        }
    }

    /// The parameter `name` of `shape`.
    pub fn tensor(
        &mut self,
        name: &str,
        shape: &[usize],
        init: Init,
    ) -> Result<Tensor, ModelError> {
        let tensor = match &mut self.source {
            Source::Fresh(rng) => {
                let count: usize = shape.iter().product();
                let values: Vec<f32> = match init {
                    Init::Uniform(bound) => (0..count)
                        .map(|_| rng.random_range(-bound..bound) as f32)
                        .collect(),
                    Init::Zeros => vec![0.0; count],
                    Init::Ones => vec![1.0; count],
                };
                Tensor::from_vec(values, shape, &Device::Cpu)?
            }
            Source::Loaded(tensors) => {
                let t = tensors
                    .remove(name)
                    .ok_or_else(|| ModelError::File(format!("the tensor `{name}` is missing")))?;
                if t.dims() != shape {
                    return Err(ModelError::File(format!(
                        "the tensor `{name}` has shape {:?}: expected {shape:?}",
                        t.dims()
                    )));
                }
                t.to_dtype(DType::F32)?
            }
        };
        let var = Var::from_tensor(&tensor)?;
        let t = var.as_tensor().clone();
        self.vars.push((name.to_string(), var));
        Ok(t)
    }

    /// A linear layer `inputs → outputs` (PyTorch's default initialisation).
    pub fn linear(
        &mut self,
        name: &str,
        inputs: usize,
        outputs: usize,
    ) -> Result<candle_nn::Linear, ModelError> {
        let bound = 1.0 / (inputs as f64).sqrt();
        let w = self.tensor(
            &format!("{name}.weight"),
            &[outputs, inputs],
            Init::Uniform(bound),
        )?;
        let b = self.tensor(&format!("{name}.bias"), &[outputs], Init::Uniform(bound))?;
        Ok(candle_nn::Linear::new(w, Some(b)))
    }

    pub fn layer_norm(&mut self, name: &str, width: usize) -> Result<LayerNorm, ModelError> {
        let weight = self.tensor(&format!("{name}.weight"), &[width], Init::Ones)?;
        let bias = self.tensor(&format!("{name}.bias"), &[width], Init::Zeros)?;
        Ok(LayerNorm { weight, bias })
    }

    /// Checks that a loaded file held nothing more than the model uses.
    pub fn finish(&self) -> Result<(), ModelError> {
        if let Source::Loaded(rest) = &self.source
            && let Some(name) = rest.keys().min()
        {
            return Err(ModelError::File(format!(
                "the tensor `{name}` is not part of this model"
            )));
        }
        Ok(())
    }

    pub fn vars(&self) -> Vec<Var> {
        self.vars.iter().map(|(_, v)| v.clone()).collect()
    }

    /// Every parameter by name, for saving.
    pub fn named(&self) -> Vec<(String, Tensor)> {
        self.vars
            .iter()
            .map(|(n, v)| (n.clone(), v.as_tensor().clone()))
            .collect()
    }

    /// Number of scalar parameters.
    pub fn count(&self) -> usize {
        self.vars
            .iter()
            .map(|(_, v)| v.as_tensor().elem_count())
            .sum()
    }
}
