//! The two building blocks of MobileNetV2: a convolution with its batch norm
//! and optional ReLU6, and the inverted residual bottleneck made of three of
//! them (1×1 expansion, depthwise 3×3, linear 1×1 projection).

use burn::module::{Module, Param};
use burn::nn::conv::{Conv2d, Conv2dConfig};
use burn::nn::{BatchNorm, BatchNormConfig, PaddingConfig2d};
use burn::tensor::{Device, Tensor};

use super::kernels;

/// Convolution → batch norm → ReLU6 (or no activation, for projections).
/// After [`ConvUnit::fuse_batch_norm`] the norm is gone and the convolution
/// carries its effect in its weights and bias.
#[derive(Module, Debug)]
pub struct ConvUnit {
    conv: Conv2d,
    norm: Option<BatchNorm>,
    relu6: bool,
    /// A folded 1×1 unit's weights as the CPU's channels-last kernels read
    /// them ([`kernels::by_input`]), made once by the fold on the CPU.
    by_input: Option<Tensor<2>>,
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
        ConvUnit { conv, norm: Some(BatchNormConfig::new(cout).init(device)), relu6, by_input: None }
    }

    pub fn forward(&self, x: Tensor<4>) -> Tensor<4> {
        let Some(norm) = &self.norm else { return self.forward_folded(x) };
        let x = self.convolve(x);
        if x.device().is_autodiff() && norm.training.is_enabled() {
            return self.normalise_batch(norm, x);
        }
        let x = norm.forward(x);
        if self.relu6 { relu6(x) } else { x }
    }

    fn is_depthwise(&self) -> bool {
        self.conv.groups > 1 && self.conv.kernel_size == [3, 3]
    }

    fn is_pointwise(&self) -> bool {
        self.conv.groups == 1 && self.conv.kernel_size == [1, 1]
    }

    /// The convolution alone, through the network's own kernels where it has
    /// them (an unfolded unit has no bias).
    fn convolve(&self, x: Tensor<4>) -> Tensor<4> {
        if self.conv.bias.is_some() {
            self.conv.forward(x)
        } else if self.is_depthwise() {
            kernels::depthwise(x, self.conv.weight.val(), None, self.conv.stride[0])
        } else if self.is_pointwise() {
            kernels::pointwise(x, self.conv.weight.val(), None, false)
        } else {
            self.conv.forward(x)
        }
    }

    /// Training: batch norm on the batch's statistics with the ReLU6 fused
    /// in, and the running statistics moved towards them as Burn's
    /// `BatchNorm` does.
    fn normalise_batch(&self, norm: &BatchNorm, x: Tensor<4>) -> Tensor<4> {
        let (y, mean, variance) = kernels::norm_train(x, norm.gamma.val(), norm.beta.val(), norm.epsilon, self.relu6);
        let momentum = norm.momentum;
        let device = y.device();
        let running_mean = norm.running_mean.value_sync().to_device(&device);
        let running_var = norm.running_var.value_sync().to_device(&device);
        let running_mean = running_mean.mul_scalar(1.0 - momentum).add(mean.detach().mul_scalar(momentum));
        let running_var = running_var.mul_scalar(1.0 - momentum).add(variance.detach().mul_scalar(momentum));
        norm.running_mean.update(running_mean.detach());
        norm.running_var.update(running_var.detach());
        y
    }

    /// Inference after [`ConvUnit::fuse_batch_norm`]: the convolution with
    /// its bias and activation in one kernel where there is one.
    fn forward_folded(&self, x: Tensor<4>) -> Tensor<4> {
        let bias = self.conv.bias.as_ref().map(|b| b.val());
        if self.is_depthwise() && self.relu6 && bias.is_some() {
            kernels::depthwise(x, self.conv.weight.val(), bias, self.conv.stride[0])
        } else if self.is_pointwise() && bias.is_some() {
            kernels::pointwise(x, self.conv.weight.val(), bias, self.relu6)
        } else {
            let x = self.conv.forward(x);
            if self.relu6 { relu6(x) } else { x }
        }
    }

    /// [`ConvUnit::forward`] of a folded unit on an NHWC tensor (the CPU's
    /// inference layout, see [`kernels::channels_last_on`]).
    pub fn forward_channels_last(&self, x: Tensor<4>) -> Tensor<4> {
        match &self.conv.bias {
            Some(bias) if self.norm.is_none() && self.is_depthwise() && self.relu6 => {
                kernels::depthwise_channels_last(x, self.conv.weight.val(), bias.val(), self.conv.stride[0])
            }
            Some(bias) if self.norm.is_none() && self.is_pointwise() => {
                kernels::pointwise_channels_last(x, self.weight_by_input(), bias.val(), self.relu6)
            }
            _ => self.forward(x.permute([0, 3, 1, 2])).permute([0, 2, 3, 1]),
        }
    }

    /// The stem of a folded network: NCHW patches in, NHWC out.
    pub fn forward_stem_channels_last(&self, x: Tensor<4>) -> Tensor<4> {
        match &self.conv.bias {
            Some(bias)
                if self.norm.is_none() && self.relu6 && self.conv.kernel_size == [3, 3] && self.conv.groups == 1 =>
            {
                kernels::stem_channels_last(x, self.conv.weight.val(), bias.val(), self.conv.stride[0])
            }
            _ => self.forward(x).permute([0, 2, 3, 1]),
        }
    }

    /// Folds the batch norm's affine map `γ (x − μ) / √(σ² + ε) + β` into the
    /// convolution's weights (scaled per output channel) and bias.
    pub fn fuse_batch_norm(self) -> Self {
        let pointwise = self.is_pointwise();
        let Some(norm) = self.norm else { return self };
        let scale = norm.gamma.val().div(norm.running_var.value().add_scalar(norm.epsilon).sqrt());
        let shift = norm.beta.val().sub(norm.running_mean.value().mul(scale.clone()));
        let [cout, _, _, _] = self.conv.weight.dims();
        let weight = self.conv.weight.val().mul(scale.clone().reshape([cout, 1, 1, 1]));
        let bias = match &self.conv.bias {
            Some(b) => b.val().mul(scale).add(shift),
            None => shift,
        };
        let by_input =
            (pointwise && kernels::channels_last_on(&weight.device())).then(|| kernels::by_input(weight.clone()));
        let mut conv = self.conv;
        conv.weight = Param::from_tensor(weight);
        conv.bias = Some(Param::from_tensor(bias));
        ConvUnit { conv, norm: None, relu6: self.relu6, by_input }
    }

    /// The unit with its batch norm's running-statistics momentum set to
    /// `momentum` (none to set once folded).
    pub fn with_batch_norm_momentum(mut self, momentum: f64) -> Self {
        if let Some(norm) = self.norm.as_mut() {
            norm.momentum = momentum;
        }
        self
    }

    /// The weight and bias of a folded unit (`None` before the fold).
    fn folded(&self) -> Option<(Tensor<4>, Tensor<1>)> {
        let bias = self.conv.bias.as_ref().filter(|_| self.norm.is_none())?;
        Some((self.conv.weight.val(), bias.val()))
    }

    /// A folded 1×1 unit's weights `[C_in, C_out]`, and its bias (`None`
    /// for any other unit).
    fn folded_by_input(&self) -> Option<(Tensor<2>, Tensor<1>)> {
        let (_, bias) = self.folded().filter(|_| self.is_pointwise())?;
        Some((self.weight_by_input(), bias))
    }

    /// The 1×1 weights laid out for the channels-last kernels: as the fold
    /// made them, or anew (a unit folded on another device).
    fn weight_by_input(&self) -> Tensor<2> {
        match &self.by_input {
            Some(w) if w.device() == self.conv.weight.device() => w.clone(),
            _ => kernels::by_input(self.conv.weight.val()),
        }
    }

    pub fn is_fused(&self) -> bool {
        self.norm.is_none()
    }

    /// Running mean and variance entries, which count as parameters in Burn.
    pub fn running_statistics(&self) -> usize {
        self.norm.as_ref().map_or(0, |n| 2 * n.gamma.dims()[0])
    }
}

/// `min(max(x, 0), 6)`, outside training (a clamp is the fastest form
/// without autodiff; training fuses the ReLU6 into the batch norm).
fn relu6(x: Tensor<4>) -> Tensor<4> {
    x.clamp(0.0, 6.0)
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

    /// [`InvertedResidual::forward`] of a folded block, channels last: one
    /// kernel for the whole block where it has an expansion.
    pub fn forward_channels_last(&self, input: Tensor<4>) -> Tensor<4> {
        let parts = (
            self.expand.as_ref().and_then(ConvUnit::folded_by_input),
            self.depthwise.folded(),
            self.project.folded_by_input(),
        );
        if let (Some(expand), Some(depthwise), Some(project)) = parts
            && self.depthwise.is_depthwise()
            && self.depthwise.relu6
            && self.project.is_pointwise()
            && !self.project.relu6
            && self.expand.as_ref().is_some_and(|e| e.is_pointwise() && e.relu6)
        {
            let stride = self.depthwise.conv.stride[0];
            return kernels::bottleneck_channels_last(input, expand, depthwise, project, stride, self.residual);
        }
        let x = match &self.expand {
            Some(expand) => expand.forward_channels_last(input.clone()),
            None => input.clone(),
        };
        let x = self.project.forward_channels_last(self.depthwise.forward_channels_last(x));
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

    pub fn with_batch_norm_momentum(self, momentum: f64) -> Self {
        InvertedResidual {
            expand: self.expand.map(|unit| unit.with_batch_norm_momentum(momentum)),
            depthwise: self.depthwise.with_batch_norm_momentum(momentum),
            project: self.project.with_batch_norm_momentum(momentum),
            residual: self.residual,
        }
    }

    pub fn running_statistics(&self) -> usize {
        self.expand.as_ref().map_or(0, ConvUnit::running_statistics)
            + self.depthwise.running_statistics()
            + self.project.running_statistics()
    }
}
