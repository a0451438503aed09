//! The two building blocks of MobileNetV2: a convolution with its batch norm
//! and optional ReLU6, and the inverted residual bottleneck made of three of
//! them (1×1 expansion, depthwise 3×3, linear 1×1 projection).

use burn::module::{Module, Param};
use burn::nn::conv::{Conv2d, Conv2dConfig};
use burn::nn::{BatchNorm, BatchNormConfig, PaddingConfig2d};
use burn::tensor::activation::relu;
use burn::tensor::{Device, Tensor};

/// Convolution → batch norm → ReLU6 (or no activation, for projections).
/// After [`ConvUnit::fuse_batch_norm`] the norm is gone and the convolution
/// carries its effect in its weights and bias.
#[derive(Module, Debug)]
pub struct ConvUnit {
    conv: Conv2d,
    norm: Option<BatchNorm>,
    relu6: bool,
}

impl ConvUnit {
    /// A dense convolution of `kernel`×`kernel`, padded to keep the size at stride 1.
    pub fn standard(cin: usize, cout: usize, kernel: usize, stride: usize, relu6: bool, device: &Device) -> Self {
        Self::with_groups(cin, cout, kernel, stride, 1, relu6, device)
    }

    /// A depthwise 3×3 convolution: one filter per channel.
    pub fn depthwise(channels: usize, stride: usize, device: &Device) -> Self {
        Self::with_groups(channels, channels, 3, stride, channels, true, device)
    }

    fn with_groups(
        cin: usize,
        cout: usize,
        kernel: usize,
        stride: usize,
        groups: usize,
        relu6: bool,
        device: &Device,
    ) -> Self {
        let pad = kernel / 2;
        let conv = Conv2dConfig::new([cin, cout], [kernel, kernel])
            .with_stride([stride, stride])
            .with_groups(groups)
            .with_padding(PaddingConfig2d::Explicit(pad, pad, pad, pad))
            .with_bias(false)
            .init(device);
        ConvUnit { conv, norm: Some(BatchNormConfig::new(cout).init(device)), relu6 }
    }

    pub fn forward(&self, x: Tensor<4>) -> Tensor<4> {
        let x = self.conv.forward(x);
        let x = match &self.norm {
            Some(norm) => norm.forward(x),
            None => x,
        };
        if self.relu6 { relu6(x) } else { x }
    }


    /// Folds the batch norm's affine map `γ (x − μ) / √(σ² + ε) + β` into the
    /// convolution's weights (scaled per output channel) and bias.
    pub fn fuse_batch_norm(self) -> Self {
        let Some(norm) = self.norm else { return self };
        let scale = norm.gamma.val().div(norm.running_var.value().add_scalar(norm.epsilon).sqrt());
        let shift = norm.beta.val().sub(norm.running_mean.value().mul(scale.clone()));
        let [cout, _, _, _] = self.conv.weight.dims();
        let weight = self.conv.weight.val().mul(scale.clone().reshape([cout, 1, 1, 1]));
        let bias = match &self.conv.bias {
            Some(b) => b.val().mul(scale).add(shift),
            None => shift,
        };
        let mut conv = self.conv;
        conv.weight = Param::from_tensor(weight);
        conv.bias = Some(Param::from_tensor(bias));
        ConvUnit { conv, norm: None, relu6: self.relu6 }
    }

    pub fn is_fused(&self) -> bool {
        self.norm.is_none()
    }

    /// Running mean and variance entries, which count as parameters in Burn.
    pub fn running_statistics(&self) -> usize {
        self.norm.as_ref().map_or(0, |n| 2 * n.gamma.dims()[0])
    }
}

/// `min(max(x, 0), 6)` as `relu(x) − relu(x − 6)`: the same function and
/// gradient, but two of Burn's fast ReLUs cost well under half of its clamp
/// forward and backward on the CPU (BENCHMARKS.md, "Where a training step
/// goes": 698 → 277 ms per 128² batch-32 step).
fn relu6(x: Tensor<4>) -> Tensor<4> {
    relu(x.clone()).sub(relu(x.sub_scalar(6.0)))
}

/// MobileNetV2's bottleneck: expand by `t` (skipped when `t` is 1),
/// depthwise 3×3 at the block's stride, project linearly; a residual
/// connection where the shape allows.
#[derive(Module, Debug)]
pub struct InvertedResidual {
    expand: Option<ConvUnit>,
    depthwise: ConvUnit,
    project: ConvUnit,
    residual: bool,
}

impl InvertedResidual {
    pub fn new(cin: usize, cout: usize, expansion: usize, stride: usize, device: &Device) -> Self {
        let hidden = cin * expansion;
        InvertedResidual {
            expand: (expansion != 1).then(|| ConvUnit::standard(cin, hidden, 1, 1, true, device)),
            depthwise: ConvUnit::depthwise(hidden, stride, device),
            project: ConvUnit::standard(hidden, cout, 1, 1, false, device),
            residual: stride == 1 && cin == cout,
        }
    }

    pub fn forward(&self, input: Tensor<4>) -> Tensor<4> {
        let x = match &self.expand {
            Some(expand) => expand.forward(input.clone()),
            None => input.clone(),
        };
        let x = self.project.forward(self.depthwise.forward(x));
        if self.residual { x.add(input) } else { x }
    }

    pub fn fuse_batch_norm(self) -> Self {
        InvertedResidual {
            expand: self.expand.map(ConvUnit::fuse_batch_norm),
            depthwise: self.depthwise.fuse_batch_norm(),
            project: self.project.fuse_batch_norm(),
            residual: self.residual,
        }
    }

    pub fn running_statistics(&self) -> usize {
        self.expand.as_ref().map_or(0, ConvUnit::running_statistics)
            + self.depthwise.running_statistics()
            + self.project.running_statistics()
    }
}
