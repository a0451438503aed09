//! Each kernel against Burn's own operations, forward and through autodiff,
//! at shapes that hit every border case: odd and even sides, stride 1 and 2,
//! a single pixel, a batch smaller and larger than the thread pool.

use burn::tensor::module::{batch_norm_train, conv2d};
use burn::tensor::ops::ConvOptions;
use burn::tensor::{Device, Tensor, TensorData};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::{depthwise, norm_train, pointwise};

fn random<const D: usize>(shape: [usize; D], seed: u64, low: f32, high: f32, device: &Device) -> Tensor<D> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let count = shape.iter().product();
    let values: Vec<f32> = (0..count).map(|_| rng.random_range(low..high)).collect();
    Tensor::from_data(TensorData::new(values, shape), device)
}

fn values<const D: usize>(t: Tensor<D>) -> Vec<f32> {
    t.into_data().convert::<f32>().try_to_vec::<f32>().unwrap()
}

/// Largest difference relative to the largest magnitude of `expected`.
fn assert_close<const D: usize>(what: &str, actual: Tensor<D>, expected: Tensor<D>) {
    assert_eq!(actual.dims(), expected.dims(), "{what}: shape");
    let (a, e) = (values(actual), values(expected));
    let scale = e.iter().fold(1e-6f32, |m, v| m.max(v.abs()));
    let worst = a.iter().zip(&e).map(|(x, y)| (x - y).abs()).fold(0.0, f32::max);
    assert!(worst <= 1e-4 * scale, "{what}: off by {worst} (scale {scale})");
}

fn depthwise_options(channels: usize, stride: usize) -> ConvOptions<2> {
    ConvOptions::new([stride, stride], [1, 1], [1, 1], channels)
}

const SHAPES: [[usize; 4]; 5] = [[2, 3, 7, 6], [3, 4, 8, 9], [1, 2, 1, 1], [5, 8, 2, 3], [1, 16, 12, 12]];

#[test]
fn norm_train_matches_burns_batch_norm_and_clamp() {
    let device = Device::flex().autodiff();
    for (seed, shape) in SHAPES.into_iter().enumerate() {
        let c = shape[1];
        for relu6 in [false, true] {
            let seed = seed as u64 * 10;
            // γ and β wide enough that ReLU6 cuts at both ends.
            let x = random(shape, seed, -3.0, 5.0, &device).require_grad();
            let gamma = random([c], seed + 1, 0.5, 3.0, &device).require_grad();
            let beta = random([c], seed + 2, -1.0, 5.0, &device).require_grad();
            let r = random(shape, seed + 3, -1.0, 1.0, &device);

            let (y, mean, variance) = norm_train(x.clone(), gamma.clone(), beta.clone(), 1e-5, relu6);
            let reference = batch_norm_train(x.clone(), gamma.clone(), beta.clone(), 1e-5);
            let expected = if relu6 { reference.output.clamp(0.0, 6.0) } else { reference.output };
            assert_close("output", y.clone(), expected.clone());
            assert_close("mean", mean, reference.mean);
            assert_close("variance", variance, reference.variance);

            let grads = y.mul(r.clone()).sum().backward();
            let expected_grads = expected.mul(r).sum().backward();
            assert_close("x", x.grad(&grads).unwrap(), x.grad(&expected_grads).unwrap());
            for (what, t) in [("gamma", &gamma), ("beta", &beta)] {
                assert_close(what, t.grad(&grads).unwrap(), t.grad(&expected_grads).unwrap());
            }
        }
    }
}

#[test]
fn depthwise_matches_burns_grouped_convolution() {
    let device = Device::flex().autodiff();
    for (seed, shape) in SHAPES.into_iter().enumerate() {
        let c = shape[1];
        for stride in [1, 2] {
            let seed = 100 + seed as u64 * 10;
            let x = random(shape, seed, -1.0, 1.0, &device).require_grad();
            let w = random([c, 1, 3, 3], seed + 1, -1.0, 1.0, &device).require_grad();
            let y = depthwise(x.clone(), w.clone(), None, stride);
            let expected = conv2d(x.clone(), w.clone(), None, depthwise_options(c, stride));
            assert_close("output", y.clone(), expected.clone());

            let r = random(expected.dims(), seed + 2, -1.0, 1.0, &device);
            let grads = y.mul(r.clone()).sum().backward();
            let expected_grads = expected.mul(r).sum().backward();
            assert_close("x", x.grad(&grads).unwrap(), x.grad(&expected_grads).unwrap());
            assert_close("weight", w.grad(&grads).unwrap(), w.grad(&expected_grads).unwrap());
        }
    }
}

#[test]
fn depthwise_with_bias_is_the_folded_inference_form() {
    let device = Device::flex();
    for (seed, shape) in SHAPES.into_iter().enumerate() {
        let c = shape[1];
        for stride in [1, 2] {
            let seed = 200 + seed as u64 * 10;
            let x = random(shape, seed, -4.0, 8.0, &device);
            let w = random([c, 1, 3, 3], seed + 1, -1.0, 1.0, &device);
            let b = random([c], seed + 2, -2.0, 4.0, &device);
            let y = depthwise(x.clone(), w.clone(), Some(b.clone()), stride);
            let expected = conv2d(x, w, Some(b), depthwise_options(c, stride)).clamp(0.0, 6.0);
            assert_close("output", y, expected);
        }
    }
}

#[test]
fn pointwise_matches_burns_1x1_convolution() {
    let device = Device::flex().autodiff();
    let options = ConvOptions::new([1, 1], [0, 0], [1, 1], 1);
    for (seed, shape) in SHAPES.into_iter().enumerate() {
        let cout = 2 * shape[1] + 3;
        let seed = 300 + seed as u64 * 10;
        let x = random(shape, seed, -1.0, 1.0, &device).require_grad();
        let w = random([cout, shape[1], 1, 1], seed + 1, -1.0, 1.0, &device).require_grad();
        let y = pointwise(x.clone(), w.clone(), None, false);
        let expected = conv2d(x.clone(), w.clone(), None, options.clone());
        assert_close("output", y.clone(), expected.clone());

        let r = random(expected.dims(), seed + 2, -1.0, 1.0, &device);
        let grads = y.mul(r.clone()).sum().backward();
        let expected_grads = expected.mul(r).sum().backward();
        assert_close("x", x.grad(&grads).unwrap(), x.grad(&expected_grads).unwrap());
        assert_close("weight", w.grad(&grads).unwrap(), w.grad(&expected_grads).unwrap());

        let b = random([cout], seed + 3, -2.0, 4.0, &device);
        let x = x.detach().mul_scalar(5.0);
        let w = w.detach();
        for relu6 in [false, true] {
            let y = pointwise(x.clone(), w.clone(), Some(b.clone()), relu6);
            let expected = conv2d(x.clone(), w.clone(), Some(b.clone()), options.clone());
            let expected = if relu6 { expected.clamp(0.0, 6.0) } else { expected };
            assert_close("folded output", y, expected);
        }
    }
}

#[test]
fn channels_last_kernels_match_their_nchw_forms() {
    use super::{by_input, depthwise_channels_last, pointwise_channels_last, stem_channels_last};
    let device = Device::flex();
    let nhwc = |t: Tensor<4>| t.permute([0, 2, 3, 1]);
    for (seed, shape) in SHAPES.into_iter().enumerate() {
        let c = shape[1];
        let seed = 400 + seed as u64 * 10;
        let x = random(shape, seed, -4.0, 8.0, &device);
        let b = random([c], seed + 2, -2.0, 4.0, &device);
        for stride in [1, 2] {
            let w = random([c, 1, 3, 3], seed + 1, -1.0, 1.0, &device);
            let expected = depthwise(x.clone(), w.clone(), Some(b.clone()), stride);
            assert_close("depthwise", depthwise_channels_last(nhwc(x.clone()), w, b.clone(), stride), nhwc(expected));

            let cout = 2 * c + 3;
            let w = random([cout, c, 3, 3], seed + 3, -1.0, 1.0, &device);
            let bias = random([cout], seed + 4, -2.0, 4.0, &device);
            let options = ConvOptions::new([stride, stride], [1, 1], [1, 1], 1);
            let expected = conv2d(x.clone(), w.clone(), Some(bias.clone()), options).clamp(0.0, 6.0);
            assert_close("stem", stem_channels_last(x.clone(), w, bias, stride), nhwc(expected));
        }
        let cout = 2 * c + 3;
        let w = random([cout, c, 1, 1], seed + 5, -1.0, 1.0, &device);
        let bias = random([cout], seed + 6, -2.0, 4.0, &device);
        for relu6 in [false, true] {
            let expected = pointwise(x.clone(), w.clone(), Some(bias.clone()), relu6);
            let actual = pointwise_channels_last(nhwc(x.clone()), by_input(w.clone()), bias.clone(), relu6);
            assert_close("pointwise", actual, nhwc(expected));
        }
    }
}

#[test]
fn bottleneck_matches_its_three_convolutions() {
    use super::{bottleneck_channels_last, by_input};
    let device = Device::flex();
    let nhwc = |t: Tensor<4>| t.permute([0, 2, 3, 1]);
    // The last two are wide enough (101 × 96 expanded floats a row) for
    // several strips per image, rows shared between strips and threads.
    let shapes = [[2, 3, 7, 6], [1, 2, 1, 1], [5, 8, 2, 3], [1, 16, 23, 101], [3, 16, 9, 101]];
    for (seed, [n, c, h, w]) in shapes.into_iter().enumerate() {
        let seed = 700 + seed as u64 * 10;
        let hidden = 6 * c;
        let x = random([n, c, h, w], seed, -4.0, 8.0, &device);
        let expand =
            (random([hidden, c, 1, 1], seed + 1, -1.0, 1.0, &device), random([hidden], seed + 2, -2.0, 4.0, &device));
        let dw =
            (random([hidden, 1, 3, 3], seed + 3, -1.0, 1.0, &device), random([hidden], seed + 4, -2.0, 4.0, &device));
        for (stride, cout) in [(1, c), (1, c + 5), (2, c), (2, 2 * c + 1)] {
            let project = (
                random([cout, hidden, 1, 1], seed + 5, -1.0, 1.0, &device),
                random([cout], seed + 6, -2.0, 4.0, &device),
            );
            let residual = stride == 1 && cout == c;
            let hid = pointwise(x.clone(), expand.0.clone(), Some(expand.1.clone()), true);
            let hid = depthwise(hid, dw.0.clone(), Some(dw.1.clone()), stride);
            let y = pointwise(hid, project.0.clone(), Some(project.1.clone()), false);
            let expected = if residual { y.add(x.clone()) } else { y };
            let (e, p) = ((by_input(expand.0.clone()), expand.1.clone()), (by_input(project.0), project.1));
            let actual = bottleneck_channels_last(nhwc(x.clone()), e, dw.clone(), p, stride, residual);
            assert_close(&format!("bottleneck {:?} stride {stride} → {cout}", [n, c, h, w]), actual, nhwc(expected));
        }
    }
}

#[test]
fn dense_matches_burns_linear_layout() {
    let device = Device::flex();
    for (seed, rows) in [1usize, 3, 4, 5, 17].into_iter().enumerate() {
        let seed = 500 + seed as u64 * 10;
        let x = random([rows, 37], seed, -1.0, 1.0, &device);
        let w = random([37, 29], seed + 1, -1.0, 1.0, &device);
        let b = random([29], seed + 2, -1.0, 1.0, &device);
        let expected = x.clone().matmul(w.clone()).add(b.clone().reshape([1, 29]));
        assert_close("dense", super::dense(x, w, b), expected);
    }
}
