//! The network's own kernels: the layers where Burn's general operations
//! cost the most on the CPU, written once for `flex` and routed through a
//! Burn backend extension, so the model code stays device-agnostic.
//!
//! - batch norm on the batch's statistics with the ReLU6 after it, as one
//!   operation with one backward pass (Burn's version reduces through
//!   transposed copies and records the clamp as two more operations);
//! - the depthwise 3×3 convolution and its two gradients (Burn's grouped
//!   convolution goes through a general im2col);
//! - the 1×1 convolution as one matrix product per image, forward and
//!   backward, and with bias and ReLU6 fused for inference;
//! - for inference on the CPU, channels last: the stem, and each inverted
//!   residual block with an expansion as one kernel, a strip of rows at a
//!   time, so its expanded activations never go through memory.
//!
//! On `flex` these run the hand-written loops of [`flex`]; on any other
//! backend (WebGPU in the browser, wgpu or CUDA natively) the trait's default
//! bodies compose Burn's own operations ([`reference`]), which the tests also
//! use as the truth. Under autodiff, [`autodiff`] records each as one node
//! with its own backward.

#[cfg(not(target_arch = "wasm32"))]
mod autodiff;
mod flex;
pub mod reference;
#[cfg(test)]
mod tests;

use burn::backend::tensor::FloatTensor;
use burn::backend::{Backend, Dispatch, backend_extension};
use burn::tensor::{Device, Tensor};

/// The three tensors that batch norm on the batch's statistics yields.
pub(crate) type NormTrain<B> = (FloatTensor<B>, FloatTensor<B>, FloatTensor<B>);

/// Operations of the scale network that a backend may implement faster
/// than Burn's composition of them. Tensors are NCHW, `f32`.
#[backend_extension(
    Flex,
    Cube: cfg(any(target_arch = "wasm32", feature = "wgpu", feature = "vulkan", feature = "cuda")),
    Autodiff: cfg(not(target_arch = "wasm32")),
)]
pub trait NetOps: Backend {
    /// Batch norm with the batch's own statistics, then ReLU6 when `relu6`:
    /// `(output, mean, biased variance)`, the statistics per channel.
    fn norm_train(
        x: FloatTensor<Self>,
        gamma: FloatTensor<Self>,
        beta: FloatTensor<Self>,
        epsilon: f64,
        relu6: bool,
    ) -> (FloatTensor<Self>, FloatTensor<Self>, FloatTensor<Self>) {
        reference::norm_train::<Self>(x, gamma, beta, epsilon, relu6)
    }

    /// Gradients of [`NetOps::norm_train`] for `x`, `gamma` and `beta`.
    #[allow(clippy::too_many_arguments)]
    fn norm_train_backward(
        x: FloatTensor<Self>,
        gamma: FloatTensor<Self>,
        beta: FloatTensor<Self>,
        mean: FloatTensor<Self>,
        variance: FloatTensor<Self>,
        epsilon: f64,
        relu6: bool,
        grad: FloatTensor<Self>,
    ) -> (FloatTensor<Self>, FloatTensor<Self>, FloatTensor<Self>) {
        reference::norm_train_backward::<Self>(x, gamma, beta, mean, variance, epsilon, relu6, grad)
    }

    /// Depthwise 3×3 convolution, padding 1, no bias; `weight` is `[C, 1, 3, 3]`.
    fn depthwise(x: FloatTensor<Self>, weight: FloatTensor<Self>, stride: usize) -> FloatTensor<Self> {
        reference::depthwise::<Self>(x, weight, None, stride)
    }

    /// Gradients of [`NetOps::depthwise`] for `x` and `weight`.
    fn depthwise_backward(
        x: FloatTensor<Self>,
        weight: FloatTensor<Self>,
        grad: FloatTensor<Self>,
        stride: usize,
    ) -> (FloatTensor<Self>, FloatTensor<Self>) {
        reference::depthwise_backward::<Self>(x, weight, grad, stride)
    }

    /// Inference: depthwise 3×3 convolution with a bias, then ReLU6.
    fn depthwise_bias_relu6(
        x: FloatTensor<Self>,
        weight: FloatTensor<Self>,
        bias: FloatTensor<Self>,
        stride: usize,
    ) -> FloatTensor<Self> {
        reference::relu6::<Self>(reference::depthwise::<Self>(x, weight, Some(bias), stride))
    }

    /// 1×1 convolution, no bias; `weight` is `[C_out, C_in, 1, 1]`.
    fn pointwise(x: FloatTensor<Self>, weight: FloatTensor<Self>) -> FloatTensor<Self> {
        reference::pointwise::<Self>(x, weight, None)
    }

    /// Gradients of [`NetOps::pointwise`] for `x` and `weight`.
    fn pointwise_backward(
        x: FloatTensor<Self>,
        weight: FloatTensor<Self>,
        grad: FloatTensor<Self>,
    ) -> (FloatTensor<Self>, FloatTensor<Self>) {
        reference::pointwise_backward::<Self>(x, weight, grad)
    }

    /// Inference: 1×1 convolution with a bias, then ReLU6 when `relu6`.
    fn pointwise_bias(
        x: FloatTensor<Self>,
        weight: FloatTensor<Self>,
        bias: FloatTensor<Self>,
        relu6: bool,
    ) -> FloatTensor<Self> {
        let y = reference::pointwise::<Self>(x, weight, Some(bias));
        if relu6 { reference::relu6::<Self>(y) } else { y }
    }

    /// Inference, channels last: the stem's dense 3×3 convolution (padding
    /// 1) with a bias, then ReLU6, from NCHW patches to an NHWC output.
    fn stem_channels_last(
        x: FloatTensor<Self>,
        weight: FloatTensor<Self>,
        bias: FloatTensor<Self>,
        stride: usize,
    ) -> FloatTensor<Self> {
        reference::stem_channels_last::<Self>(x, weight, bias, stride)
    }

    /// Inference, channels last: [`NetOps::depthwise_bias_relu6`] on NHWC.
    fn depthwise_channels_last(
        x: FloatTensor<Self>,
        weight: FloatTensor<Self>,
        bias: FloatTensor<Self>,
        stride: usize,
    ) -> FloatTensor<Self> {
        reference::through_nchw::<Self>(x, |x| Self::depthwise_bias_relu6(x, weight, bias, stride))
    }

    /// Inference, channels last: [`NetOps::pointwise_bias`] on NHWC, with
    /// the weights `[C_in, C_out]` (see [`by_input`]).
    fn pointwise_channels_last(
        x: FloatTensor<Self>,
        weight: FloatTensor<Self>,
        bias: FloatTensor<Self>,
        relu6: bool,
    ) -> FloatTensor<Self> {
        let weight = reference::by_output::<Self>(weight);
        reference::through_nchw::<Self>(x, |x| Self::pointwise_bias(x, weight, bias, relu6))
    }

    /// Inference, channels last: a folded inverted-residual block with an
    /// expansion (1×1 with ReLU6, depthwise 3×3 at `stride` with ReLU6,
    /// linear 1×1), plus its input when `residual`; the 1×1 weights
    /// `[C_in, C_out]` (see [`by_input`]).
    #[allow(clippy::too_many_arguments)]
    fn bottleneck_channels_last(
        x: FloatTensor<Self>,
        expand_weight: FloatTensor<Self>,
        expand_bias: FloatTensor<Self>,
        depthwise_weight: FloatTensor<Self>,
        depthwise_bias: FloatTensor<Self>,
        project_weight: FloatTensor<Self>,
        project_bias: FloatTensor<Self>,
        stride: usize,
        residual: bool,
    ) -> FloatTensor<Self> {
        reference::bottleneck_channels_last::<Self>(
            x,
            [expand_weight, expand_bias],
            [depthwise_weight, depthwise_bias],
            [project_weight, project_bias],
            stride,
            residual,
        )
    }

    /// Inference: a dense layer `x [B, in] · W [in, out] + b`, Burn's
    /// `Linear` layout.
    fn dense(x: FloatTensor<Self>, weight: FloatTensor<Self>, bias: FloatTensor<Self>) -> FloatTensor<Self> {
        reference::dense::<Self>(x, weight, bias)
    }
}

impl NetOps for burn::backend::Flex {
    fn norm_train(
        x: FloatTensor<Self>,
        gamma: FloatTensor<Self>,
        beta: FloatTensor<Self>,
        epsilon: f64,
        relu6: bool,
    ) -> NormTrain<Self> {
        flex::norm_train(x, gamma, beta, epsilon, relu6)
    }

    fn norm_train_backward(
        x: FloatTensor<Self>,
        gamma: FloatTensor<Self>,
        beta: FloatTensor<Self>,
        mean: FloatTensor<Self>,
        variance: FloatTensor<Self>,
        epsilon: f64,
        relu6: bool,
        grad: FloatTensor<Self>,
    ) -> NormTrain<Self> {
        flex::norm_train_backward(x, gamma, beta, mean, variance, epsilon, relu6, grad)
    }

    fn depthwise(x: FloatTensor<Self>, weight: FloatTensor<Self>, stride: usize) -> FloatTensor<Self> {
        flex::depthwise(x, weight, None, stride)
    }

    fn depthwise_backward(
        x: FloatTensor<Self>,
        weight: FloatTensor<Self>,
        grad: FloatTensor<Self>,
        stride: usize,
    ) -> (FloatTensor<Self>, FloatTensor<Self>) {
        flex::depthwise_backward(x, weight, grad, stride)
    }

    fn depthwise_bias_relu6(
        x: FloatTensor<Self>,
        weight: FloatTensor<Self>,
        bias: FloatTensor<Self>,
        stride: usize,
    ) -> FloatTensor<Self> {
        flex::depthwise(x, weight, Some(bias), stride)
    }

    fn pointwise(x: FloatTensor<Self>, weight: FloatTensor<Self>) -> FloatTensor<Self> {
        flex::pointwise(x, weight, None, false)
    }

    fn pointwise_backward(
        x: FloatTensor<Self>,
        weight: FloatTensor<Self>,
        grad: FloatTensor<Self>,
    ) -> (FloatTensor<Self>, FloatTensor<Self>) {
        flex::pointwise_backward(x, weight, grad)
    }

    fn pointwise_bias(
        x: FloatTensor<Self>,
        weight: FloatTensor<Self>,
        bias: FloatTensor<Self>,
        relu6: bool,
    ) -> FloatTensor<Self> {
        flex::pointwise(x, weight, Some(bias), relu6)
    }

    fn stem_channels_last(
        x: FloatTensor<Self>,
        weight: FloatTensor<Self>,
        bias: FloatTensor<Self>,
        stride: usize,
    ) -> FloatTensor<Self> {
        flex::stem_channels_last(x, weight, bias, stride)
    }

    fn depthwise_channels_last(
        x: FloatTensor<Self>,
        weight: FloatTensor<Self>,
        bias: FloatTensor<Self>,
        stride: usize,
    ) -> FloatTensor<Self> {
        flex::depthwise_channels_last(x, weight, bias, stride)
    }

    fn pointwise_channels_last(
        x: FloatTensor<Self>,
        weight: FloatTensor<Self>,
        bias: FloatTensor<Self>,
        relu6: bool,
    ) -> FloatTensor<Self> {
        flex::pointwise_channels_last(x, weight, bias, relu6)
    }

    fn bottleneck_channels_last(
        x: FloatTensor<Self>,
        expand_weight: FloatTensor<Self>,
        expand_bias: FloatTensor<Self>,
        depthwise_weight: FloatTensor<Self>,
        depthwise_bias: FloatTensor<Self>,
        project_weight: FloatTensor<Self>,
        project_bias: FloatTensor<Self>,
        stride: usize,
        residual: bool,
    ) -> FloatTensor<Self> {
        flex::bottleneck_channels_last(
            x,
            expand_weight,
            expand_bias,
            depthwise_weight,
            depthwise_bias,
            project_weight,
            project_bias,
            stride,
            residual,
        )
    }

    fn dense(x: FloatTensor<Self>, weight: FloatTensor<Self>, bias: FloatTensor<Self>) -> FloatTensor<Self> {
        flex::dense(x, weight, bias)
    }
}

#[cfg(any(target_arch = "wasm32", feature = "wgpu", feature = "vulkan", feature = "cuda"))]
impl NetOps for burn::backend::Cube {}

/// Batch norm on the batch's statistics (then ReLU6 when `relu6`):
/// `(output, mean, biased variance)`.
pub fn norm_train(
    x: Tensor<4>,
    gamma: Tensor<1>,
    beta: Tensor<1>,
    epsilon: f64,
    relu6: bool,
) -> (Tensor<4>, Tensor<1>, Tensor<1>) {
    let (y, mean, variance) = <Dispatch as NetOps>::norm_train(
        x.into_dispatch(),
        gamma.into_dispatch(),
        beta.into_dispatch(),
        epsilon,
        relu6,
    );
    (Tensor::from_dispatch(y), Tensor::from_dispatch(mean), Tensor::from_dispatch(variance))
}

/// Depthwise 3×3 convolution (padding 1), with `bias` and ReLU6 when a bias
/// is given (the folded inference form), bare otherwise (training form).
pub fn depthwise(x: Tensor<4>, weight: Tensor<4>, bias: Option<Tensor<1>>, stride: usize) -> Tensor<4> {
    let y = match bias {
        Some(bias) => <Dispatch as NetOps>::depthwise_bias_relu6(
            x.into_dispatch(),
            weight.into_dispatch(),
            bias.into_dispatch(),
            stride,
        ),
        None => <Dispatch as NetOps>::depthwise(x.into_dispatch(), weight.into_dispatch(), stride),
    };
    Tensor::from_dispatch(y)
}

/// 1×1 convolution: bare (training form), or with `bias` and then ReLU6
/// when `relu6` (the folded inference form).
pub fn pointwise(x: Tensor<4>, weight: Tensor<4>, bias: Option<Tensor<1>>, relu6: bool) -> Tensor<4> {
    let y = match bias {
        Some(bias) => {
            <Dispatch as NetOps>::pointwise_bias(x.into_dispatch(), weight.into_dispatch(), bias.into_dispatch(), relu6)
        }
        None => {
            assert!(!relu6, "pointwise: ReLU6 is fused only with a bias (inference)");
            <Dispatch as NetOps>::pointwise(x.into_dispatch(), weight.into_dispatch())
        }
    };
    Tensor::from_dispatch(y)
}

/// Whether the folded network should run channels last on `device`: on the
/// CPU, where the kernels for that layout are (a depthwise convolution then
/// vectorises over channels, and each 1×1 convolution is one matrix product
/// for the whole batch); GPUs keep Burn's NCHW convolutions.
pub fn channels_last_on(device: &Device) -> bool {
    matches!(device.as_dispatch(), burn::backend::DispatchDevice::Flex(_))
}

/// See [`NetOps::stem_channels_last`]: NCHW in, NHWC out.
pub fn stem_channels_last(x: Tensor<4>, weight: Tensor<4>, bias: Tensor<1>, stride: usize) -> Tensor<4> {
    Tensor::from_dispatch(<Dispatch as NetOps>::stem_channels_last(
        x.into_dispatch(),
        weight.into_dispatch(),
        bias.into_dispatch(),
        stride,
    ))
}

/// See [`NetOps::depthwise_channels_last`]: NHWC in and out.
pub fn depthwise_channels_last(x: Tensor<4>, weight: Tensor<4>, bias: Tensor<1>, stride: usize) -> Tensor<4> {
    Tensor::from_dispatch(<Dispatch as NetOps>::depthwise_channels_last(
        x.into_dispatch(),
        weight.into_dispatch(),
        bias.into_dispatch(),
        stride,
    ))
}

/// A 1×1 convolution's weights `[C_out, C_in, 1, 1]` laid out `[C_in, C_out]`,
/// as the channels-last kernels take them: each input channel's weights
/// over the outputs side by side, which is what their inner loop reads. The
/// fold does this once per layer: done on every call, it made one 128²
/// patch in wasm 2.98 ms instead of 2.46.
pub fn by_input(weight: Tensor<4>) -> Tensor<2> {
    let [cout, cin, _, _] = weight.dims();
    let device = weight.device();
    let transposed = weight.reshape([cout, cin]).transpose();
    if channels_last_on(&device) {
        // Laid out anew in memory, not a strided view of the old layout (a
        // CPU tensor can be read at once; a GPU's only asynchronously in wasm).
        Tensor::from_data(transposed.into_data(), &device)
    } else {
        transposed
    }
}

/// See [`NetOps::pointwise_channels_last`]: NHWC in and out, the weights
/// `[C_in, C_out]` ([`by_input`]).
pub fn pointwise_channels_last(x: Tensor<4>, weight: Tensor<2>, bias: Tensor<1>, relu6: bool) -> Tensor<4> {
    Tensor::from_dispatch(<Dispatch as NetOps>::pointwise_channels_last(
        x.into_dispatch(),
        weight.into_dispatch(),
        bias.into_dispatch(),
        relu6,
    ))
}

/// See [`NetOps::bottleneck_channels_last`]: NHWC in and out; each part a
/// folded unit's weight and bias, the 1×1 weights `[C_in, C_out]`
/// ([`by_input`]).
pub fn bottleneck_channels_last(
    x: Tensor<4>,
    (expand_weight, expand_bias): (Tensor<2>, Tensor<1>),
    (depthwise_weight, depthwise_bias): (Tensor<4>, Tensor<1>),
    (project_weight, project_bias): (Tensor<2>, Tensor<1>),
    stride: usize,
    residual: bool,
) -> Tensor<4> {
    Tensor::from_dispatch(<Dispatch as NetOps>::bottleneck_channels_last(
        x.into_dispatch(),
        expand_weight.into_dispatch(),
        expand_bias.into_dispatch(),
        depthwise_weight.into_dispatch(),
        depthwise_bias.into_dispatch(),
        project_weight.into_dispatch(),
        project_bias.into_dispatch(),
        stride,
        residual,
    ))
}

/// See [`NetOps::dense`].
pub fn dense(x: Tensor<2>, weight: Tensor<2>, bias: Tensor<1>) -> Tensor<2> {
    Tensor::from_dispatch(<Dispatch as NetOps>::dense(x.into_dispatch(), weight.into_dispatch(), bias.into_dispatch()))
}
