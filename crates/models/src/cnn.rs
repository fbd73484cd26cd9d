//! A small convolutional network on what the arm senses: the frames of one or more cameras
//! (depth, segmentation or RGB) and what the tool holds in, the probability that each action
//! fails out. Each camera has its own tower of three convolutions; the towers' maps, flattened,
//! and a one-hot of the held object feed one hidden layer, then one logit per action.

use candle_core::{Device, Module, Tensor};
use serde::{Deserialize, Serialize};
use tabletop_grid::{Action, Object};

use crate::error::ModelError;
use crate::frames::CameraSpec;
use crate::params::{Init, Params};

/// The segmentation classes a camera's input has a channel for (ids 1, 2, 3, then every arm
/// link from id 4 on); the background has none.
pub const SEGMENT_CLASSES: [&str; 4] = ["table", "cup", "sponge", "arm"];

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CnnConfig {
    /// The cameras read, as the dataset keeps them (their full configuration, so that a run
    /// renders what the model was trained on).
    pub cameras: Vec<CameraSpec>,
    /// The images each camera's input is made of: `depth` (1 channel, metres over the
    /// camera's far), `segmentation` (one channel per [`SEGMENT_CLASSES`]), `rgb` (3).
    pub inputs: Vec<String>,
    /// Every image is averaged over `pool`×`pool` blocks before the first layer.
    pub pool: usize,
    /// Channels of the three convolutions (5×5 stride 2, 3×3 stride 2, 3×3 stride 1).
    pub channels: [usize; 3],
    pub hidden: usize,
}

impl CnnConfig {
    /// The defaults on `cameras`, reading `inputs`: images pooled to at most 32 pixels a side.
    pub fn new(cameras: Vec<CameraSpec>, inputs: Vec<String>) -> CnnConfig {
        let side = cameras
            .iter()
            .map(|c| c.width.max(c.height))
            .max()
            .unwrap_or(32);
        CnnConfig {
            cameras,
            inputs,
            pool: side.div_ceil(32).max(1),
            channels: [16, 32, 32],
            hidden: 64,
        }
    }

    pub fn validate(&self) -> Result<(), String> {
        if self.cameras.is_empty() {
            return Err("the network reads no camera: the dataset has no frames".into());
        }
        if self.inputs.is_empty() {
            return Err("inputs is empty: expected depth, segmentation or rgb".into());
        }
        for input in &self.inputs {
            if !["depth", "segmentation", "rgb"].contains(&input.as_str()) {
                return Err(format!(
                    "input `{input}` is unknown: expected depth, segmentation or rgb"
                ));
            }
            for c in &self.cameras {
                if !c.has(input) {
                    return Err(format!(
                        "camera `{}` has no {input} images in the dataset (it keeps {}): collect them with `tabletop dataset --images`",
                        c.name,
                        c.images.join(", ")
                    ));
                }
            }
        }
        if self.pool == 0 || self.channels.contains(&0) || self.hidden == 0 {
            return Err("pool, channels and hidden must be positive".into());
        }
        for c in &self.cameras {
            let (h, w) = self.input_size(c);
            if conv_out(conv_out(conv_out(h.min(w), 5, 2), 3, 2), 3, 1) == 0 {
                return Err(format!(
                    "camera `{}` is {}×{} pixels, {h}×{w} after pooling by {}: too small for the network (at least 19 a side after pooling)",
                    c.name, c.width, c.height, self.pool
                ));
            }
        }
        Ok(())
    }

    /// Input channels of one camera.
    pub fn channels_in(&self) -> usize {
        self.inputs
            .iter()
            .map(|i| match i.as_str() {
                "depth" => 1,
                "segmentation" => SEGMENT_CLASSES.len(),
                _ => 3,
            })
            .sum()
    }

    /// A camera's input image size after pooling, (rows, columns).
    pub fn input_size(&self, camera: &CameraSpec) -> (usize, usize) {
        (camera.height / self.pool, camera.width / self.pool)
    }

    /// Floats of one camera's input.
    pub fn input_len(&self, camera: &CameraSpec) -> usize {
        let (h, w) = self.input_size(camera);
        self.channels_in() * h * w
    }
}

pub(crate) fn conv_out(side: usize, kernel: usize, stride: usize) -> usize {
    if side < kernel {
        0
    } else {
        (side - kernel) / stride + 1
    }
}

/// One row's images of one camera, as a frame shard or a renderer holds them (empty when not
/// kept).
#[derive(Clone, Copy, Debug, Default)]
pub struct SeenImages<'a> {
    pub rgb: &'a [u8],
    pub depth: &'a [f32],
    pub segmentation: &'a [u16],
}

/// Appends the network's input of one camera's images to `out`: each input's channels pooled.
pub fn camera_input(
    config: &CnnConfig,
    camera: &CameraSpec,
    seen: SeenImages<'_>,
    out: &mut Vec<f32>,
) {
    let (h, w) = config.input_size(camera);
    let (pool, width) = (config.pool, camera.width);
    let far = camera
        .config
        .get("far")
        .and_then(|f| f.as_f64())
        .unwrap_or(5.0) as f32;
    let scale = 1.0 / (pool * pool) as f32;
    let start = out.len();
    out.resize(start + config.input_len(camera), 0.0);
    let planes = &mut out[start..];
    let plane = h * w;
    let mut channel = 0;
    // Generic, not `dyn`: the value read per pixel inlines into the pooling loop.
    fn block(
        (h, w, pool, width, scale): (usize, usize, usize, usize, f32),
        out: &mut [f32],
        value: impl Fn(usize) -> f32,
    ) {
        for y in 0..h {
            for x in 0..w {
                let mut sum = 0.0;
                for dy in 0..pool {
                    let row = (y * pool + dy) * width + x * pool;
                    for dx in 0..pool {
                        sum += value(row + dx);
                    }
                }
                out[y * w + x] = sum * scale;
            }
        }
    }
    let shape = (h, w, pool, width, scale);
    for input in &config.inputs {
        match input.as_str() {
            "depth" => {
                block(
                    shape,
                    &mut planes[channel * plane..(channel + 1) * plane],
                    |i| seen.depth[i] / far,
                );
                channel += 1;
            }
            "segmentation" => {
                // Every class's plane in one pass: ids 1, 2, 3, and 4 on (the arm's links).
                const CLASSES: usize = SEGMENT_CLASSES.len();
                let planes = &mut planes[channel * plane..(channel + CLASSES) * plane];
                for y in 0..h {
                    for x in 0..w {
                        let mut counts = [0.0f32; CLASSES];
                        for dy in 0..pool {
                            let row = (y * pool + dy) * width + x * pool;
                            for &id in &seen.segmentation[row..row + pool] {
                                if id > 0 {
                                    counts[(id as usize).min(CLASSES) - 1] += 1.0;
                                }
                            }
                        }
                        for (class, count) in counts.into_iter().enumerate() {
                            planes[class * plane + y * w + x] = count * scale;
                        }
                    }
                }
                channel += CLASSES;
            }
            _ => {
                for c in 0..3 {
                    block(
                        shape,
                        &mut planes[channel * plane..(channel + 1) * plane],
                        |i| seen.rgb[3 * i + c] as f32 / 255.0,
                    );
                    channel += 1;
                }
            }
        }
    }
}

/// One moment's inputs: per camera of `config` its images' input, and the held object's
/// one-hot.
pub fn moment_inputs(
    config: &CnnConfig,
    seen: &[SeenImages<'_>],
    held: Option<Object>,
) -> (Vec<Vec<f32>>, [f32; 3]) {
    let mut cameras = vec![Vec::new(); config.cameras.len()];
    for ((out, camera), seen) in cameras.iter_mut().zip(&config.cameras).zip(seen) {
        camera_input(config, camera, *seen, out);
    }
    let mut h = Vec::with_capacity(3);
    held_input(held, &mut h);
    (cameras, [h[0], h[1], h[2]])
}

/// The held object's one-hot: nothing, the cup, the sponge.
pub fn held_input(held: Option<Object>, out: &mut Vec<f32>) {
    let i = match held {
        None => 0,
        Some(Object::Cup) => 1,
        Some(Object::Sponge) => 2,
    };
    let mut one_hot = [0.0f32; 3];
    one_hot[i] = 1.0;
    out.extend_from_slice(&one_hot);
}

pub(crate) struct Conv {
    pub(crate) weight: Tensor,
    pub(crate) bias: Tensor,
    pub(crate) stride: usize,
}

impl Conv {
    fn forward(&self, x: &Tensor) -> candle_core::Result<Tensor> {
        let out = self.bias.dims()[0];
        x.conv2d(&self.weight, 0, self.stride, 1, 1)?
            .broadcast_add(&self.bias.reshape((1, out, 1, 1))?)?
            .relu()
    }
}

pub struct Cnn {
    config: CnnConfig,
    pub(crate) towers: Vec<[Conv; 3]>,
    pub(crate) hidden: candle_nn::Linear,
    pub(crate) output: candle_nn::Linear,
}

impl Cnn {
    pub fn new(config: &CnnConfig, params: &mut Params) -> Result<Cnn, ModelError> {
        config.validate().map_err(ModelError::Mismatch)?;
        let [c1, c2, c3] = config.channels;
        let mut towers = Vec::new();
        let mut flat = 0;
        for (i, camera) in config.cameras.iter().enumerate() {
            let mut conv = |layer: usize, inputs: usize, outputs: usize, kernel: usize, stride| {
                let name = format!("camera{i}.conv{layer}");
                let bound = 1.0 / ((inputs * kernel * kernel) as f64).sqrt();
                Ok::<_, ModelError>(Conv {
                    weight: params.tensor(
                        &format!("{name}.weight"),
                        &[outputs, inputs, kernel, kernel],
                        Init::Uniform(bound),
                    )?,
                    bias: params.tensor(
                        &format!("{name}.bias"),
                        &[outputs],
                        Init::Uniform(bound),
                    )?,
                    stride,
                })
            };
            towers.push([
                conv(1, config.channels_in(), c1, 5, 2)?,
                conv(2, c1, c2, 3, 2)?,
                conv(3, c2, c3, 3, 1)?,
            ]);
            let (h, w) = config.input_size(camera);
            let side = |s: usize| conv_out(conv_out(conv_out(s, 5, 2), 3, 2), 3, 1);
            flat += c3 * side(h) * side(w);
        }
        Ok(Cnn {
            config: config.clone(),
            towers,
            hidden: params.linear("hidden", flat + 3, config.hidden)?,
            // Every action of any table: a camera model is not tied to its table's size.
            output: params.linear("output", config.hidden, Action::ALL.len())?,
        })
    }

    pub fn config(&self) -> &CnnConfig {
        &self.config
    }

    /// One logit of failure per action for each row: `cameras[i]` is camera i's inputs
    /// `[rows, channels, h, w]`, `held` the one-hots `[rows, 3]`; out `[rows, actions]`.
    pub fn logits(&self, cameras: &[Tensor], held: &Tensor) -> Result<Tensor, ModelError> {
        let mut features = Vec::with_capacity(cameras.len() + 1);
        for (tower, x) in self.towers.iter().zip(cameras) {
            let mut h = x.clone();
            for conv in tower {
                h = conv.forward(&h)?;
            }
            features.push(h.flatten_from(1)?);
        }
        features.push(held.clone());
        let x = Tensor::cat(&features, 1)?;
        let h = self.hidden.forward(&x)?.relu()?;
        Ok(self.output.forward(&h)?)
    }

    /// The inputs of rows as tensors: per camera `[rows, channels, h, w]` from its floats laid
    /// end to end, and the held one-hots.
    pub fn tensors(
        &self,
        rows: usize,
        cameras: Vec<Vec<f32>>,
        held: Vec<f32>,
    ) -> Result<(Vec<Tensor>, Tensor), ModelError> {
        let c = self.config.channels_in();
        let xs = self
            .config
            .cameras
            .iter()
            .zip(cameras)
            .map(|(camera, x)| {
                let (h, w) = self.config.input_size(camera);
                Tensor::from_vec(x, (rows, c, h, w), &Device::Cpu)
            })
            .collect::<Result<Vec<_>, _>>()?;
        Ok((xs, Tensor::from_vec(held, (rows, 3), &Device::Cpu)?))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 4×2 image pooled by 2 into 2×1, by hand: depth over far = 2 m, each segment class's
    /// share of its block (the ids 4 and 7 both the arm's), RGB over 255.
    #[test]
    fn a_cameras_images_pool_into_its_channels_by_hand() {
        let camera = CameraSpec {
            name: "front".into(),
            width: 4,
            height: 2,
            images: vec!["depth".into(), "segmentation".into(), "rgb".into()],
            config: serde_json::json!({ "far": 2.0 }),
        };
        let mut config = CnnConfig::new(
            vec![camera.clone()],
            vec!["depth".into(), "segmentation".into(), "rgb".into()],
        );
        config.pool = 2;
        let depth = [1.0, 2.0, 0.5, 0.5, 1.0, 0.0, 1.5, 1.5];
        let segmentation = [1, 1, 2, 0, 4, 7, 3, 3];
        let rgb: Vec<u8> = (0..8).flat_map(|i| [i * 10, 0, 255]).collect();
        let seen = SeenImages {
            rgb: &rgb,
            depth: &depth,
            segmentation: &segmentation,
        };
        let mut out = Vec::new();
        camera_input(&config, &camera, seen, &mut out);
        // Blocks: pixels 0, 1, 4, 5 on the left and 2, 3, 6, 7 on the right.
        let expected = [
            [
                (1.0 + 2.0 + 1.0 + 0.0) / 2.0 / 4.0,
                (0.5 + 0.5 + 1.5 + 1.5) / 2.0 / 4.0,
            ],
            [0.5, 0.0],  // table (id 1)
            [0.0, 0.25], // cup (2)
            [0.0, 0.5],  // sponge (3)
            [0.5, 0.0],  // the arm (4 and 7)
            [
                (0.0 + 10.0 + 40.0 + 50.0) / 255.0 / 4.0,
                (20.0 + 30.0 + 60.0 + 70.0) / 255.0 / 4.0,
            ],
            [0.0, 0.0],
            [1.0, 1.0],
        ];
        assert_eq!(out.len(), expected.len() * 2);
        for (channel, pair) in expected.iter().enumerate() {
            for (x, &v) in pair.iter().enumerate() {
                let got = out[channel * 2 + x];
                assert!(
                    (got - v).abs() < 1e-6,
                    "channel {channel}, x {x}: {got} against {v}"
                );
            }
        }
    }
}
