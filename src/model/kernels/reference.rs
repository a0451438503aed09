//! The network's operations composed of Burn's own: what every backend
//! without a kernel of its own runs, and the truth the kernels are tested
//! against.

use burn::backend::ops::ConvOptions;
use burn::backend::tensor::FloatTensor;
use burn::backend::{Backend, Scalar, TensorMetadata, get_or_init_device_settings};

/// `min(max(x, 0), 6)`.
pub fn relu6<B: Backend>(x: FloatTensor<B>) -> FloatTensor<B> {
    B::float_clamp(x, Scalar::Float(0.0), Scalar::Float(6.0))
}

pub fn norm_train<B: Backend>(
    x: FloatTensor<B>,
    gamma: FloatTensor<B>,
    beta: FloatTensor<B>,
    epsilon: f64,
    relu6_after: bool,
) -> (FloatTensor<B>, FloatTensor<B>, FloatTensor<B>) {
    let result = B::batch_norm_train(x, gamma, beta, epsilon);
    let output = if relu6_after { relu6::<B>(result.output) } else { result.output };
    (output, result.mean, result.variance)
}

#[allow(clippy::too_many_arguments)]
pub fn norm_train_backward<B: Backend>(
    x: FloatTensor<B>,
    gamma: FloatTensor<B>,
    beta: FloatTensor<B>,
    mean: FloatTensor<B>,
    variance: FloatTensor<B>,
    epsilon: f64,
    relu6_after: bool,
    grad: FloatTensor<B>,
) -> (FloatTensor<B>, FloatTensor<B>, FloatTensor<B>) {
    let grad = if relu6_after {
        // ReLU6 passes the gradient where the normalised value lies in (0, 6).
        let z = B::batch_norm(x.clone(), gamma.clone(), beta, mean.clone(), variance.clone(), epsilon);
        let bool_dtype = get_or_init_device_settings::<B>(&z.device()).bool_dtype;
        let low = B::float_lower_equal_elem(z.clone(), Scalar::Float(0.0), bool_dtype);
        let high = B::float_greater_equal_elem(z, Scalar::Float(6.0), bool_dtype);
        let grad = B::float_mask_fill(grad, low, Scalar::Float(0.0));
        B::float_mask_fill(grad, high, Scalar::Float(0.0))
    } else {
        grad
    };
    let backward = B::batch_norm_train_backward(x, gamma, mean, variance, epsilon, grad);
    (backward.x_grad, backward.gamma_grad, backward.beta_grad)
}

fn depthwise_options(channels: usize, stride: usize) -> ConvOptions<2> {
    ConvOptions::new([stride, stride], [1, 1], [1, 1], channels)
}

fn pointwise_options() -> ConvOptions<2> {
    ConvOptions::new([1, 1], [0, 0], [1, 1], 1)
}

pub fn depthwise<B: Backend>(
    x: FloatTensor<B>,
    weight: FloatTensor<B>,
    bias: Option<FloatTensor<B>>,
    stride: usize,
) -> FloatTensor<B> {
    let channels = x.shape()[1];
    B::conv2d(x, weight, bias, depthwise_options(channels, stride))
}

pub fn depthwise_backward<B: Backend>(
    x: FloatTensor<B>,
    weight: FloatTensor<B>,
    grad: FloatTensor<B>,
    stride: usize,
) -> (FloatTensor<B>, FloatTensor<B>) {
    let options = depthwise_options(x.shape()[1], stride);
    let x_grad = B::conv2d_x_backward(x.clone(), weight.clone(), grad.clone(), options.clone());
    let weight_grad = B::conv2d_weight_backward(x, weight, grad, options);
    (x_grad, weight_grad)
}

pub fn pointwise<B: Backend>(
    x: FloatTensor<B>,
    weight: FloatTensor<B>,
    bias: Option<FloatTensor<B>>,
) -> FloatTensor<B> {
    B::conv2d(x, weight, bias, pointwise_options())
}

pub fn pointwise_backward<B: Backend>(
    x: FloatTensor<B>,
    weight: FloatTensor<B>,
    grad: FloatTensor<B>,
) -> (FloatTensor<B>, FloatTensor<B>) {
    let x_grad = B::conv2d_x_backward(x.clone(), weight.clone(), grad.clone(), pointwise_options());
    let weight_grad = B::conv2d_weight_backward(x, weight, grad, pointwise_options());
    (x_grad, weight_grad)
}

pub fn stem_channels_last<B: Backend>(
    x: FloatTensor<B>,
    weight: FloatTensor<B>,
    bias: FloatTensor<B>,
    stride: usize,
) -> FloatTensor<B> {
    let y = B::conv2d(x, weight, Some(bias), ConvOptions::new([stride, stride], [1, 1], [1, 1], 1));
    B::float_permute(relu6::<B>(y), &[0, 2, 3, 1])
}

/// `f` applied to an NHWC tensor through its NCHW form.
pub fn through_nchw<B: Backend>(x: FloatTensor<B>, f: impl FnOnce(FloatTensor<B>) -> FloatTensor<B>) -> FloatTensor<B> {
    B::float_permute(f(B::float_permute(x, &[0, 3, 1, 2])), &[0, 2, 3, 1])
}

pub fn dense<B: Backend>(x: FloatTensor<B>, weight: FloatTensor<B>, bias: FloatTensor<B>) -> FloatTensor<B> {
    let outputs = weight.shape()[1];
    let bias = B::float_reshape(bias, burn::tensor::Shape::new([1, outputs]));
    B::float_add(B::float_matmul(x, weight), bias)
}

/// An inverted-residual block with an expansion, channels last, in NCHW
/// through Burn's convolutions: each `[weight, bias]` a folded unit, the 1×1
/// weights `[C_in, C_out]`.
pub fn bottleneck_channels_last<B: Backend>(
    x: FloatTensor<B>,
    [expand_weight, expand_bias]: [FloatTensor<B>; 2],
    [depthwise_weight, depthwise_bias]: [FloatTensor<B>; 2],
    [project_weight, project_bias]: [FloatTensor<B>; 2],
    stride: usize,
    residual: bool,
) -> FloatTensor<B> {
    let (expand_weight, project_weight) = (by_output::<B>(expand_weight), by_output::<B>(project_weight));
    let input = B::float_permute(x, &[0, 3, 1, 2]);
    let hidden = relu6::<B>(pointwise::<B>(input.clone(), expand_weight, Some(expand_bias)));
    let hidden = relu6::<B>(depthwise::<B>(hidden, depthwise_weight, Some(depthwise_bias), stride));
    let y = pointwise::<B>(hidden, project_weight, Some(project_bias));
    let y = if residual { B::float_add(y, input) } else { y };
    B::float_permute(y, &[0, 2, 3, 1])
}

/// 1×1 weights `[C_in, C_out]` back in Burn's `[C_out, C_in, 1, 1]`.
pub fn by_output<B: Backend>(weight: FloatTensor<B>) -> FloatTensor<B> {
    let shape = weight.shape();
    let (cin, cout) = (shape[0], shape[1]);
    B::float_reshape(B::float_permute(weight, &[1, 0]), [cout, cin, 1, 1].into())
}
