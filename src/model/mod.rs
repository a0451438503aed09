//! The scale estimator: MobileNetV2 of the thesis's Table 5.2 on a
//! one-channel patch, with its regression head (global average pool,
//! Dense 1280, Dense 1 with a non-negative output).
//!
//! The output is scale-free ([`ScaleHead::LogRelative`]): the last layer
//! gives `z`, and the scale is `centre · exp(z)`, where the centre is the
//! median label of the training patches. A target in log units learns the
//! same on a survey at 0.3–3 px/mm as on one at 2–20, every layer starts
//! where its gradients are useful (a fresh network reads the centre), and
//! the output can never collapse to 0: the thesis's non-negative output,
//! first built as a softplus ([`ScaleHead::Softplus`], what format-1 model
//! files hold), could be pushed so far negative by MAPE that it went flat and
//! stopped learning, which a survey at 0.5–2.5 px/mm did at the method's
//! learning rate. The Dense 1280 layer is linear (the thesis gives an
//! activation only for the output; with a ReLU there every unit went dark
//! within 80 steps and the network settled on one constant).
//!
//! The model code knows no device: the same `ScaleNet` trains on an autodiff
//! device natively and runs inference on the CPU or WebGPU in the browser.
//! [`ScaleNet::fold_for_inference`] folds every batch norm into its
//! convolution, which removes a pass over every activation, and the head's
//! two dense layers into one, which removes the 1280×1280 product. The layers
//! that cost most on the CPU go through the network's own kernels
//! ([`kernels`]), and a folded network on the CPU runs channels last; the
//! model code only says which operation, never which device.

mod block;
pub mod device;
pub mod kernels;
pub mod predictor;

pub use block::{ConvUnit, InvertedResidual};
pub use device::Backend;
pub use predictor::{NetPredictor, batch_tensor};

use burn::config::Config;
use burn::module::{Module, Param};
use burn::nn::pool::{AdaptiveAvgPool2d, AdaptiveAvgPool2dConfig};
use burn::nn::{Linear, LinearConfig};
use burn::tensor::activation::softplus;
use burn::tensor::{Device, Tensor};
use serde::{Deserialize, Serialize};

/// The bottleneck stages of MobileNetV2 (Table 5.2): expansion `t`, output
/// channels `c`, repeats `n`, stride of the first repeat `s`.
pub const STAGES: [(usize, usize, usize, usize); 7] =
    [(1, 16, 1, 1), (6, 24, 2, 2), (6, 32, 3, 2), (6, 64, 4, 2), (6, 96, 3, 1), (6, 160, 3, 2), (6, 320, 1, 1)];

/// The network's shape: what a model file records so that it can be rebuilt.
#[derive(Config, Debug, PartialEq)]
pub struct ScaleNetConfig {
    /// Width multiplier α of MobileNetV2: every layer's channels scale by it
    /// (rounded to multiples of 8), except the last 1×1 convolution, which
    /// keeps 1280 channels for α ≤ 1 as in the original.
    #[config(default = 1.0)]
    pub width: f64,
    /// Side of the square network input, px.
    #[config(default = 299)]
    pub input_px: usize,
    /// Width of the dense layer of the head.
    #[config(default = 1280)]
    pub head_width: usize,
    /// Channels of the input (1: grayscale patches).
    #[config(default = 1)]
    pub in_channels: usize,
}

impl ScaleNetConfig {
    /// Channels after the first convolution.
    pub fn stem_channels(&self) -> usize {
        make_divisible(32.0 * self.width)
    }

    /// Channels of the last 1×1 convolution, before pooling.
    pub fn last_channels(&self) -> usize {
        if self.width > 1.0 { make_divisible(1280.0 * self.width) } else { 1280 }
    }

    /// Why a configuration cannot be built, if it cannot.
    pub fn check(&self) -> Result<(), String> {
        if !(self.width.is_finite() && (0.1..=2.0).contains(&self.width)) {
            return Err(format!("width multiplier {} is outside 0.1–2", self.width));
        }
        if !(32..=1024).contains(&self.input_px) {
            return Err(format!("input size {} px is outside 32–1024", self.input_px));
        }
        if !(1..=8192).contains(&self.head_width) {
            return Err(format!("head width {} is outside 1–8192", self.head_width));
        }
        if !(1..=4).contains(&self.in_channels) {
            return Err(format!("{} input channels: 1–4 expected", self.in_channels));
        }
        Ok(())
    }

    /// A freshly initialised network on `device`.
    pub fn init(&self, device: &Device) -> ScaleNet {
        let stem_out = self.stem_channels();
        let stem = ConvUnit::standard(self.in_channels, stem_out, 3, 2, true, device);
        let mut blocks = Vec::new();
        let mut channels = stem_out;
        for (t, c, n, s) in STAGES {
            let out = make_divisible(c as f64 * self.width);
            for repeat in 0..n {
                let stride = if repeat == 0 { s } else { 1 };
                blocks.push(InvertedResidual::new(channels, out, t, stride, device));
                channels = out;
            }
        }
        let last = ConvUnit::standard(channels, self.last_channels(), 1, 1, true, device);
        ScaleNet {
            stem,
            blocks,
            last,
            pool: AdaptiveAvgPool2dConfig::new([1, 1]).init(),
            dense: LinearConfig::new(self.last_channels(), self.head_width).init(device),
            output: LinearConfig::new(self.head_width, 1).init(device),
            scale_head: ScaleHead::LogRelative { centre_px_per_mm: 1.0 },
            output_scale: 1.0,
        }
    }
}

/// How the last layer's value `z` becomes a scale in px/mm.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum ScaleHead {
    /// `centre · exp(z)`: `z` is the log of the scale relative to the
    /// training set's median label (the centre).
    LogRelative { centre_px_per_mm: f64 },
    /// `softplus(z)`: the first output, kept so that format-1 model files
    /// and runs load and give what they gave.
    Softplus,
}

impl ScaleHead {
    /// Why this head cannot give scales, if it cannot.
    pub fn check(&self) -> Result<(), String> {
        match *self {
            ScaleHead::LogRelative { centre_px_per_mm: c } if !(c.is_finite() && c > 0.0) => {
                Err(format!("output centre {c} px/mm is not a positive scale"))
            }
            _ => Ok(()),
        }
    }

    /// The scales `[batch, 1]` px/mm for last-layer values `z`, before any
    /// calibration factor.
    pub fn scale(&self, z: Tensor<2>) -> Tensor<2> {
        match *self {
            ScaleHead::LogRelative { centre_px_per_mm } => z.exp().mul_scalar(centre_px_per_mm),
            ScaleHead::Softplus => softplus(z, 1.0),
        }
    }

    /// The `z` that gives `scale` px/mm.
    pub fn raw_for(&self, scale: f64) -> f64 {
        match *self {
            ScaleHead::LogRelative { centre_px_per_mm } => (scale.max(1e-9) / centre_px_per_mm).ln(),
            ScaleHead::Softplus => inverse_softplus(scale),
        }
    }
}

/// Rounds a channel count to a multiple of 8, never by more than 10 % down
/// (MobileNetV2's rule, so widths match other implementations).
pub fn make_divisible(v: f64) -> usize {
    let rounded = (((v + 4.0) / 8.0).floor() as usize * 8).max(8);
    if (rounded as f64) < 0.9 * v { rounded + 8 } else { rounded }
}

/// The `x` with `softplus(x) = y`, for `y` > 0.
fn inverse_softplus(y: f64) -> f64 {
    let y = y.max(1e-6);
    if y > 20.0 { y } else { y.exp_m1().ln() }
}

/// Two dense layers with nothing between them, `x ↦ (x·W₁ + b₁)·W₂ + b₂`,
/// as the single map `x ↦ x·(W₁W₂) + (b₁W₂ + b₂)` followed by a 1 → 1
/// identity (so the head keeps its shape). The head's Dense 1280 is linear
/// (see the module doc), so this is exact up to rounding. It removes 1.6 M
/// multiply-adds per patch (the demo model's shape has 19 M in all) and the
/// network's largest weights, 6.5 MB read once per batch: most of the cost of
/// a single patch beyond the convolutions.
fn fold_linear_pair(first: Linear, second: Linear) -> (Linear, Linear) {
    let (w1, w2) = (first.weight.val(), second.weight.val());
    let device = w1.device();
    let [_, inner] = w1.dims();
    let [_, outputs] = w2.dims();
    let zeros = |n| Tensor::<1>::zeros([n], &device);
    let b1 = first.bias.as_ref().map_or_else(|| zeros(inner), |b| b.val());
    let b2 = second.bias.as_ref().map_or_else(|| zeros(outputs), |b| b.val());
    let weight = w1.matmul(w2.clone());
    let bias = b1.reshape([1, inner]).matmul(w2).reshape([outputs]).add(b2);
    let folded = Linear { weight: Param::from_tensor(weight), bias: Some(Param::from_tensor(bias)) };
    let identity = Linear {
        weight: Param::from_tensor(Tensor::<2>::eye(outputs, &device)),
        bias: Some(Param::from_tensor(zeros(outputs))),
    };
    (folded, identity)
}

/// Mean absolute percentage error, the method's loss: `100 · |ŷ − y| / y`.
pub fn mape_loss(predicted: Tensor<2>, target: Tensor<2>) -> Tensor<1> {
    predicted.sub(target.clone()).abs().div(target).mean().mul_scalar(100.0)
}

/// MobileNetV2 with the scale-regression head.
#[derive(Module, Debug)]
pub struct ScaleNet {
    stem: ConvUnit,
    blocks: Vec<InvertedResidual>,
    last: ConvUnit,
    pool: AdaptiveAvgPool2d,
    dense: Linear,
    output: Linear,
    /// Not a parameter: the model file keeps it in its metadata.
    #[module(skip)]
    scale_head: ScaleHead,
    /// A calibration factor on the output (1 while training); not a
    /// parameter: a model file keeps it in its metadata.
    output_scale: f64,
}

impl ScaleNet {
    /// Patches `[batch, channels, px, px]`, normalised to [−1, 1] →
    /// scales `[batch, 1]` in px/mm, never negative.
    pub fn forward(&self, patches: Tensor<4>) -> Tensor<2> {
        self.scale_from_raw(self.forward_raw(patches))
    }

    /// Patches → the last layer's value `z` `[batch, 1]`, before the head
    /// turns it into a scale (for [`ScaleHead::LogRelative`], the log of the
    /// scale over the centre: what a loss in log units compares).
    pub fn forward_raw(&self, patches: Tensor<4>) -> Tensor<2> {
        let cpu_kernels = self.is_folded() && kernels::channels_last_on(&patches.device());
        self.head(self.pooled_features(patches), cpu_kernels)
    }

    /// Patches → the pooled features `[batch, channels]` the head reads:
    /// what stays fixed when only the head is tuned (see
    /// [`crate::tune`]).
    pub fn pooled_features(&self, patches: Tensor<4>) -> Tensor<2> {
        if self.is_folded() && kernels::channels_last_on(&patches.device()) {
            return self.features_channels_last(patches);
        }
        let mut x = self.stem.forward(patches);
        for block in &self.blocks {
            x = block.forward(x);
        }
        let x = self.last.forward(x);
        let [batch, channels, _, _] = x.dims();
        self.pool.forward(x).reshape([batch, channels])
    }

    /// The scale for the last layer's value `z`, calibration included.
    pub fn scale_from_raw(&self, z: Tensor<2>) -> Tensor<2> {
        let scale = self.scale_head.scale(z);
        if self.output_scale == 1.0 { scale } else { scale.mul_scalar(self.output_scale) }
    }

    /// The folded network up to the pooled features, channels last (NHWC),
    /// the layout the CPU's inference kernels are fastest in.
    fn features_channels_last(&self, patches: Tensor<4>) -> Tensor<2> {
        let mut x = self.stem.forward_stem_channels_last(patches);
        for block in &self.blocks {
            x = block.forward_channels_last(x);
        }
        let x = self.last.forward_channels_last(x);
        let [batch, h, w, channels] = x.dims();
        x.reshape([batch, h * w, channels]).mean_dim(1).reshape([batch, channels])
    }

    /// Pooled features `[batch, channels]` → the last layer's `[batch, 1]`;
    /// through the CPU's inference kernel for dense layers when `cpu_kernels`.
    fn head(&self, features: Tensor<2>, cpu_kernels: bool) -> Tensor<2> {
        let dense = |layer: &Linear, x: Tensor<2>| match &layer.bias {
            Some(bias) if cpu_kernels => kernels::dense(x, layer.weight.val(), bias.val()),
            _ => layer.forward(x),
        };
        let x = dense(&self.dense, features);
        dense(&self.output, x)
    }

    /// The head's two dense layers: the first from the pooled features to
    /// the head's width, the last to the value `z`. After
    /// [`ScaleNet::fold_for_inference`] the first is both folded and the
    /// last the identity.
    pub fn head_layers(&self) -> (&Linear, &Linear) {
        (&self.dense, &self.output)
    }

    /// The same network with another last layer (`head_width → 1`), as
    /// tuning the head to a structure gives it.
    pub fn with_output_layer(self, output: Linear) -> Self {
        ScaleNet { output, ..self }
    }

    /// Bottleneck blocks in the network (17 in MobileNetV2).
    pub fn block_count(&self) -> usize {
        self.blocks.len()
    }

    /// The same network with its first convolution and first `blocks`
    /// bottleneck blocks frozen (no gradients; batch norm on its running
    /// statistics), so that training moves only the layers after them: a
    /// model tuned to one structure on few photos keeps the general
    /// features it learnt from many.
    pub fn freeze_first_blocks(self, blocks: usize) -> Self {
        if blocks == 0 {
            return self;
        }
        let (frozen, rest): (Vec<_>, Vec<_>) = self.blocks.into_iter().enumerate().partition(|(i, _)| *i < blocks);
        let blocks = frozen.into_iter().map(|(_, b)| b.freeze()).chain(rest.into_iter().map(|(_, b)| b)).collect();
        ScaleNet { stem: self.stem.freeze(), blocks, ..self }
    }

    /// How this network's last layer becomes a scale.
    pub fn scale_head(&self) -> ScaleHead {
        self.scale_head
    }

    /// The same network read through `head`: set before training from
    /// random weights, or as a model file records it.
    pub fn with_scale_head(self, head: ScaleHead) -> Self {
        ScaleNet { scale_head: head, ..self }
    }

    /// The same network with its output multiplied by `factor` (see
    /// [`ModelMeta::output_scale`](crate::model_file::ModelMeta::output_scale)).
    pub fn with_output_scale(self, factor: f64) -> Self {
        ScaleNet { output_scale: factor, ..self }
    }

    /// Starts the output near `scale` px/mm (a typical training label), so
    /// the first epochs learn the texture rather than the offset.
    pub fn with_output_bias(mut self, scale: f64) -> Self {
        let device = self.output.weight.device();
        let bias = Tensor::<1>::from_floats([self.scale_head.raw_for(scale) as f32], &device);
        self.output.bias = Some(Param::from_tensor(bias));
        self
    }

    /// The same function in fewer operations, for inference only: every
    /// batch norm folded into the convolution before it (the running
    /// statistics become constants), and the head's two dense layers into
    /// one (see [`fold_linear_pair`]).
    pub fn fold_for_inference(self) -> Self {
        let (dense, output) = fold_linear_pair(self.dense, self.output);
        ScaleNet {
            stem: self.stem.fuse_batch_norm(),
            blocks: self.blocks.into_iter().map(InvertedResidual::fuse_batch_norm).collect(),
            last: self.last.fuse_batch_norm(),
            dense,
            output,
            ..self
        }
    }

    /// The network with every batch norm's running-statistics momentum set
    /// to `momentum`: the weight a training step's batch statistics get in
    /// the running ones (Burn's default 0.1; `1 / (k + 1)` at the `k`-th of
    /// a series of batches makes the running statistics their mean).
    pub fn with_batch_norm_momentum(self, momentum: f64) -> Self {
        ScaleNet {
            stem: self.stem.with_batch_norm_momentum(momentum),
            blocks: self.blocks.into_iter().map(|b| b.with_batch_norm_momentum(momentum)).collect(),
            last: self.last.with_batch_norm_momentum(momentum),
            ..self
        }
    }

    /// Whether [`ScaleNet::fold_for_inference`] has been applied.
    pub fn is_folded(&self) -> bool {
        self.stem.is_fused()
    }

    /// Trainable parameters only (batch-norm running statistics excluded,
    /// so the figure compares with other frameworks').
    pub fn trainable_params(&self) -> usize {
        self.num_params() - self.running_statistics()
    }

    fn running_statistics(&self) -> usize {
        self.stem.running_statistics()
            + self.blocks.iter().map(InvertedResidual::running_statistics).sum::<usize>()
            + self.last.running_statistics()
    }
}

#[cfg(test)]
mod tests;
