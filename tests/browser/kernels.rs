//! The CPU inference kernels in wasm (the 1×1 convolution's inner loop is
//! wasm-only simd128 intrinsics), in headless Chromium, against the NCHW
//! kernels they replace, at shapes with every remainder: pixels not a
//! multiple of the 1×1 tile's four, channels not a multiple of its eight or
//! of four, planes one or two pixels wide, blocks wide enough for several
//! strips.
//!
//! `CHROMEDRIVER=/usr/bin/chromedriver cargo test --target wasm32-unknown-unknown --test browser kernels`

use burn::tensor::{Device, Tensor, TensorData};
use lise::model::kernels::{
    bottleneck_channels_last, by_input, depthwise, depthwise_channels_last, pointwise, pointwise_channels_last,
};
use wasm_bindgen_test::*;

/// Values in [low, high) from a fixed xorshift sequence.
fn random<const D: usize>(shape: [usize; D], seed: u32, low: f32, high: f32) -> Tensor<D> {
    let mut state = seed.wrapping_mul(0x9e37_79b9) | 1;
    let count = shape.iter().product();
    let values: Vec<f32> = (0..count)
        .map(|_| {
            state ^= state << 13;
            state ^= state >> 17;
            state ^= state << 5;
            low + (high - low) * (state as f32 / u32::MAX as f32)
        })
        .collect();
    Tensor::from_data(TensorData::new(values, shape), &Device::flex())
}

fn nhwc(t: Tensor<4>) -> Tensor<4> {
    t.permute([0, 2, 3, 1])
}

fn assert_close(what: &str, actual: Tensor<4>, expected: Tensor<4>) {
    assert_eq!(actual.dims(), expected.dims(), "{what}: shape");
    let a: Vec<f32> = actual.into_data().try_to_vec().unwrap();
    let e: Vec<f32> = expected.into_data().try_to_vec().unwrap();
    let scale = e.iter().fold(1e-6f32, |m, v| m.max(v.abs()));
    let worst = a.iter().zip(&e).map(|(x, y)| (x - y).abs()).fold(0.0, f32::max);
    assert!(worst <= 1e-4 * scale, "{what}: off by {worst} (scale {scale})");
}

#[wasm_bindgen_test]
fn the_1x1_convolution_matches_its_nchw_form() {
    for (seed, ([n, cin, h, w], cout)) in
        [([1, 5, 3, 7], 13), ([2, 16, 5, 5], 96), ([3, 24, 1, 1], 8), ([1, 1, 2, 2], 3)].into_iter().enumerate()
    {
        let seed = 10 * seed as u32;
        let x = random([n, cin, h, w], seed + 1, -4.0, 8.0);
        let weight = random([cout, cin, 1, 1], seed + 2, -1.0, 1.0);
        let bias = random([cout], seed + 3, -2.0, 4.0);
        for relu6 in [false, true] {
            let expected = pointwise(x.clone(), weight.clone(), Some(bias.clone()), relu6);
            let actual = pointwise_channels_last(nhwc(x.clone()), by_input(weight.clone()), bias.clone(), relu6);
            assert_close(&format!("1×1 {:?} → {cout}, ReLU6 {relu6}", [n, cin, h, w]), actual, nhwc(expected));
        }
    }
}

#[wasm_bindgen_test]
fn the_depthwise_convolution_matches_its_nchw_form() {
    for (seed, shape) in
        [[1, 8, 1, 1], [2, 4, 2, 2], [1, 12, 3, 7], [1, 6, 5, 4], [2, 32, 9, 10]].into_iter().enumerate()
    {
        let seed = 50 + 10 * seed as u32;
        let c = shape[1];
        let x = random(shape, seed, -4.0, 8.0);
        let weight = random([c, 1, 3, 3], seed + 1, -1.0, 1.0);
        let bias = random([c], seed + 2, -2.0, 4.0);
        for stride in [1, 2] {
            let expected = depthwise(x.clone(), weight.clone(), Some(bias.clone()), stride);
            let actual = depthwise_channels_last(nhwc(x.clone()), weight.clone(), bias.clone(), stride);
            assert_close(&format!("depthwise {shape:?} stride {stride}"), actual, nhwc(expected));
        }
    }
}

#[wasm_bindgen_test]
fn the_block_kernel_matches_its_three_convolutions() {
    for (seed, [n, c, h, w]) in [[1, 3, 7, 6], [2, 8, 5, 3], [1, 16, 13, 70]].into_iter().enumerate() {
        let seed = 100 + 10 * seed as u32;
        let hidden = 6 * c;
        let x = random([n, c, h, w], seed, -4.0, 8.0);
        let expand = (random([hidden, c, 1, 1], seed + 1, -1.0, 1.0), random([hidden], seed + 2, -2.0, 4.0));
        let dw = (random([hidden, 1, 3, 3], seed + 3, -1.0, 1.0), random([hidden], seed + 4, -2.0, 4.0));
        for (stride, cout) in [(1, c), (2, c + 5)] {
            let project = (random([cout, hidden, 1, 1], seed + 5, -1.0, 1.0), random([cout], seed + 6, -2.0, 4.0));
            let residual = stride == 1;
            let hid = pointwise(x.clone(), expand.0.clone(), Some(expand.1.clone()), true);
            let hid = depthwise(hid, dw.0.clone(), Some(dw.1.clone()), stride);
            let y = pointwise(hid, project.0.clone(), Some(project.1.clone()), false);
            let expected = if residual { y.add(x.clone()) } else { y };
            let (e, p) = ((by_input(expand.0.clone()), expand.1.clone()), (by_input(project.0), project.1));
            let actual = bottleneck_channels_last(nhwc(x.clone()), e, dw.clone(), p, stride, residual);
            assert_close(&format!("block {:?} stride {stride} → {cout}", [n, c, h, w]), actual, nhwc(expected));
        }
    }
}
