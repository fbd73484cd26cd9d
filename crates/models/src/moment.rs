//! A camera model's forward pass on one moment's frames, without a tensor graph: the network's
//! weights copied once into plain arrays (transposed so that the innermost loop runs over
//! output channels, which the compiler vectorises), buffers reused between calls. Inside a
//! physics step the graph's allocations and copies cost more than the arithmetic; training and
//! batched evaluation keep candle's graph, which this is tested against.

use candle_core::Tensor;
use tabletop_grid::{Action, Object};

use crate::cnn::{Cnn, CnnConfig, SeenImages, conv_out, moment_inputs};
use crate::error::ModelError;

/// One convolution (no padding) followed by ReLU.
struct Conv {
    inputs: usize,
    outputs: usize,
    kernel: usize,
    stride: usize,
    /// `[outputs][inputs × kernel × kernel]`, as candle keeps it.
    weight: Vec<f32>,
    bias: Vec<f32>,
}

/// A dense layer: `[inputs][outputs]` weights.
struct Dense {
    outputs: usize,
    weight: Vec<f32>,
    bias: Vec<f32>,
}

/// The network of a camera model, ready for one moment at a time.
pub struct MomentCnn {
    config: CnnConfig,
    cnn_inputs: Vec<(usize, usize)>,
    towers: Vec<[Conv; 3]>,
    hidden: Dense,
    output: Dense,
    /// Reused between calls: two feature maps, the flattened features, the hidden layer, a
    /// convolution's patches.
    scratch: [Vec<f32>; 5],
}

fn floats(t: &Tensor) -> Result<Vec<f32>, ModelError> {
    Ok(t.flatten_all()?.to_vec1::<f32>()?)
}

impl Conv {
    fn of(conv: &crate::cnn::Conv) -> Result<Conv, ModelError> {
        let (outputs, inputs, kernel, _) = conv.weight.dims4()?;
        Ok(Conv {
            inputs,
            outputs,
            kernel,
            stride: conv.stride,
            weight: floats(&conv.weight)?,
            bias: floats(&conv.bias)?,
        })
    }

    /// `y = relu(conv(x) + b)` on a `[inputs, h, w]` map into `[outputs, h', w']`: the input's
    /// patches laid out as columns (`patches`, `[taps][positions]`), then one matrix product
    /// `weight · patches`; returns `(h', w')`.
    fn forward(
        &self,
        x: &[f32],
        (h, w): (usize, usize),
        patches: &mut Vec<f32>,
        y: &mut Vec<f32>,
    ) -> (usize, usize) {
        let (k, s, n) = (self.kernel, self.stride, self.outputs);
        let (oh, ow) = (conv_out(h, k, s), conv_out(w, k, s));
        let (positions, taps) = (oh * ow, self.inputs * k * k);
        patches.clear();
        patches.resize(taps * positions, 0.0);
        for c in 0..self.inputs {
            for ky in 0..k {
                for kx in 0..k {
                    let tap = (c * k + ky) * k + kx;
                    let column = &mut patches[tap * positions..][..positions];
                    for oy in 0..oh {
                        let row = &x[c * h * w + (oy * s + ky) * w + kx..];
                        for ox in 0..ow {
                            column[oy * ow + ox] = row[ox * s];
                        }
                    }
                }
            }
        }
        y.clear();
        y.resize(n * positions, 0.0);
        // SAFETY: `y` is `[n][positions]`, `weight` `[n][taps]` and `patches` `[taps][positions]`,
        // all row-major with the strides given; gemm reads and writes only within them.
        unsafe {
            gemm::gemm(
                n,
                positions,
                taps,
                y.as_mut_ptr(),
                1,
                positions as isize,
                false,
                self.weight.as_ptr(),
                1,
                taps as isize,
                patches.as_ptr(),
                1,
                positions as isize,
                0.0,
                1.0,
                false,
                false,
                false,
                gemm::Parallelism::None,
            );
        }
        for (out, &b) in y.chunks_mut(positions).zip(&self.bias) {
            for v in out {
                *v = (*v + b).max(0.0);
            }
        }
        (oh, ow)
    }
}

impl Dense {
    fn of(linear: &candle_nn::Linear) -> Result<Dense, ModelError> {
        let (outputs, inputs) = linear.weight().dims2()?;
        let w = floats(linear.weight())?;
        let mut weight = vec![0.0; inputs * outputs];
        for o in 0..outputs {
            for i in 0..inputs {
                weight[i * outputs + o] = w[o * inputs + i];
            }
        }
        let bias = match linear.bias() {
            Some(b) => floats(b)?,
            None => vec![0.0; outputs],
        };
        Ok(Dense {
            outputs,
            weight,
            bias,
        })
    }

    fn forward(&self, x: &[f32], y: &mut Vec<f32>) {
        y.clear();
        y.extend_from_slice(&self.bias);
        for (i, &v) in x.iter().enumerate() {
            let row = &self.weight[i * self.outputs..][..self.outputs];
            for (a, &wt) in y.iter_mut().zip(row) {
                *a += v * wt;
            }
        }
    }
}

impl MomentCnn {
    pub(crate) fn of(cnn: &Cnn) -> Result<MomentCnn, ModelError> {
        let towers = cnn
            .towers
            .iter()
            .map(|[a, b, c]| Ok([Conv::of(a)?, Conv::of(b)?, Conv::of(c)?]))
            .collect::<Result<Vec<_>, ModelError>>()?;
        let config = cnn.config();
        Ok(MomentCnn {
            config: config.clone(),
            cnn_inputs: config
                .cameras
                .iter()
                .map(|c| config.input_size(c))
                .collect(),
            towers,
            hidden: Dense::of(&cnn.hidden)?,
            output: Dense::of(&cnn.output)?,
            scratch: Default::default(),
        })
    }

    /// The probability that each action fails (indexed as [`Action::index`]), from one moment's
    /// images of the model's cameras and what the tool holds.
    pub fn failure_probabilities(
        &mut self,
        seen: &[SeenImages<'_>],
        held: Option<Object>,
    ) -> [f32; Action::ALL.len()] {
        let (cameras, held) = moment_inputs(&self.config, seen, held);
        let [a, b, features, hidden, patches] = &mut self.scratch;
        features.clear();
        for ((tower, x), &size) in self.towers.iter().zip(&cameras).zip(&self.cnn_inputs) {
            let size = tower[0].forward(x, size, patches, a);
            let size = tower[1].forward(a, size, patches, b);
            tower[2].forward(b, size, patches, a);
            features.extend_from_slice(a);
        }
        features.extend_from_slice(&held);
        self.hidden.forward(features, hidden);
        for h in hidden.iter_mut() {
            *h = h.max(0.0);
        }
        self.output.forward(hidden, b);
        let mut p = [0.0; Action::ALL.len()];
        for (p, &logit) in p.iter_mut().zip(b.iter()) {
            *p = 1.0 / (1.0 + (-logit).exp());
        }
        p
    }
}
