//! The kernels on `flex` tensors: plain loops over contiguous NCHW `f32`
//! planes, written so that the compiler vectorises them (unit-stride zips,
//! eight-lane accumulators), spread over images and channels; matrix
//! products through `gemm`, the crate `flex` itself multiplies with.
//! Anything but `f32` goes to the composed [`reference`](super::reference).

use std::mem::MaybeUninit;

use burn::backend::Flex;
use burn::backend::flex::{FlexTensor, Layout};
use burn::tensor::{Bytes, DType, Shape};

use super::reference;
use crate::parallel;

type Norm = (FlexTensor, FlexTensor, FlexTensor);

fn contiguous(t: FlexTensor) -> FlexTensor {
    if t.as_slice::<f32>().is_some() { t } else { t.to_contiguous() }
}

fn values(t: &FlexTensor) -> &[f32] {
    t.as_slice::<f32>().expect("a contiguous f32 tensor")
}

fn tensor<const N: usize>(data: Vec<f32>, shape: [usize; N]) -> FlexTensor {
    FlexTensor::new(Bytes::from_elems(data), Layout::contiguous(Shape::new(shape)), DType::F32)
}

/// Room for `len` floats, not zeroed: for outputs that a kernel writes in
/// full (zeroing first would be one more pass over every activation).
fn unwritten(len: usize) -> Vec<MaybeUninit<f32>> {
    let mut v = Vec::with_capacity(len);
    // SAFETY: `MaybeUninit` needs no initialisation.
    unsafe { v.set_len(len) };
    v
}

/// # Safety
/// Every element of `s` has been written.
unsafe fn written(s: &mut [MaybeUninit<f32>]) -> &mut [f32] {
    // SAFETY: `MaybeUninit<f32>` has the layout of `f32`, and the caller
    // has initialised every element.
    unsafe { &mut *(s as *mut [MaybeUninit<f32>] as *mut [f32]) }
}

/// # Safety
/// Every element of `v` has been written.
unsafe fn into_written(v: Vec<MaybeUninit<f32>>) -> Vec<f32> {
    let mut v = std::mem::ManuallyDrop::new(v);
    // SAFETY: same allocation, same layout; initialised by the caller.
    unsafe { Vec::from_raw_parts(v.as_mut_ptr().cast::<f32>(), v.len(), v.capacity()) }
}

fn dims4(t: &FlexTensor) -> [usize; 4] {
    let shape = t.layout().shape();
    assert_eq!(shape.num_dims(), 4, "an NCHW tensor expected, got shape {shape:?}");
    [shape[0], shape[1], shape[2], shape[3]]
}

fn dims(t: &FlexTensor) -> Vec<usize> {
    let shape = t.layout().shape();
    (0..shape.num_dims()).map(|i| shape[i]).collect()
}

fn all_f32(tensors: &[&FlexTensor]) -> bool {
    tensors.iter().all(|t| t.dtype() == DType::F32)
}

/// Σ v, over eight lanes so that it vectorises.
fn sum(v: &[f32]) -> f32 {
    let mut lanes = [0f32; 8];
    let chunks = v.chunks_exact(8);
    let tail: f32 = chunks.remainder().iter().sum();
    for chunk in chunks {
        for (lane, x) in lanes.iter_mut().zip(chunk) {
            *lane += x;
        }
    }
    lanes.iter().sum::<f32>() + tail
}

/// Σ (v − centre)².
fn sum_sq_dev(v: &[f32], centre: f32) -> f32 {
    let mut lanes = [0f32; 8];
    let chunks = v.chunks_exact(8);
    let tail: f32 = chunks.remainder().iter().map(|x| (x - centre) * (x - centre)).sum();
    for chunk in chunks {
        for (lane, x) in lanes.iter_mut().zip(chunk) {
            *lane += (x - centre) * (x - centre);
        }
    }
    lanes.iter().sum::<f32>() + tail
}

/// Σ a·b.
#[inline(always)]
fn dot(a: &[f32], b: &[f32]) -> f32 {
    let n = a.len().min(b.len());
    let (a, b) = (&a[..n], &b[..n]);
    let mut lanes = [0f32; 8];
    let (ca, cb) = (a.chunks_exact(8), b.chunks_exact(8));
    let tail: f32 = ca.remainder().iter().zip(cb.remainder()).map(|(x, y)| x * y).sum();
    for (x8, y8) in ca.zip(cb) {
        for ((lane, x), y) in lanes.iter_mut().zip(x8).zip(y8) {
            *lane += x * y;
        }
    }
    lanes.iter().sum::<f32>() + tail
}

/// Σ (a − centre)·b.
fn dot_centred(a: &[f32], centre: f32, b: &[f32]) -> f32 {
    let mut lanes = [0f32; 8];
    let (ca, cb) = (a.chunks_exact(8), b.chunks_exact(8));
    let tail: f32 = ca.remainder().iter().zip(cb.remainder()).map(|(x, y)| (x - centre) * y).sum();
    for (x8, y8) in ca.zip(cb) {
        for ((lane, x), y) in lanes.iter_mut().zip(x8).zip(y8) {
            *lane += (x - centre) * y;
        }
    }
    lanes.iter().sum::<f32>() + tail
}

// ---------------------------------------------------------------------------
// Batch norm on the batch's statistics, with the ReLU6 after it.

/// Mean and biased variance of each channel over the batch and the plane.
fn channel_statistics(xs: &[f32], [n, c, h, w]: [usize; 4]) -> Vec<(f32, f32)> {
    let hw = h * w;
    let count = (n * hw) as f64;
    parallel::map_range(c, |ch| {
        let plane = |i: usize| &xs[(i * c + ch) * hw..][..hw];
        let mean = ((0..n).map(|i| sum(plane(i)) as f64).sum::<f64>() / count) as f32;
        let variance = (0..n).map(|i| sum_sq_dev(plane(i), mean) as f64).sum::<f64>() / count;
        (mean, variance as f32)
    })
}

pub fn norm_train(x: FlexTensor, gamma: FlexTensor, beta: FlexTensor, epsilon: f64, relu6: bool) -> Norm {
    if !all_f32(&[&x, &gamma, &beta]) {
        return reference::norm_train::<Flex>(x, gamma, beta, epsilon, relu6);
    }
    let (x, gamma, beta) = (contiguous(x), contiguous(gamma), contiguous(beta));
    let dims @ [_, c, h, w] = dims4(&x);
    let (xs, gs, bs) = (values(&x), values(&gamma), values(&beta));
    let stats = channel_statistics(xs, dims);
    let hw = h * w;
    let mut out = unwritten(xs.len());
    parallel::for_each_chunk(&mut out, hw, |plane, out| {
        let ch = plane % c;
        let (mean, variance) = stats[ch];
        let scale = gs[ch] / (variance + epsilon as f32).sqrt();
        let shift = bs[ch] - mean * scale;
        let src = &xs[plane * hw..][..hw];
        if relu6 {
            for (o, v) in out.iter_mut().zip(src) {
                o.write((v * scale + shift).clamp(0.0, 6.0));
            }
        } else {
            for (o, v) in out.iter_mut().zip(src) {
                o.write(v * scale + shift);
            }
        }
    });
    // SAFETY: every plane was written in full just above.
    let out = unsafe { into_written(out) };
    let means = stats.iter().map(|s| s.0).collect();
    let variances = stats.iter().map(|s| s.1).collect();
    (tensor(out, dims), tensor(means, [c]), tensor(variances, [c]))
}

/// The gradient that reaches the norm's output through ReLU6: kept where
/// the normalised value lies strictly inside (0, 6).
#[inline(always)]
fn through_relu6(grad: f32, z: f32) -> f32 {
    if z > 0.0 && z < 6.0 { grad } else { 0.0 }
}

#[allow(clippy::too_many_arguments)]
pub fn norm_train_backward(
    x: FlexTensor,
    gamma: FlexTensor,
    beta: FlexTensor,
    mean: FlexTensor,
    variance: FlexTensor,
    epsilon: f64,
    relu6: bool,
    grad: FlexTensor,
) -> Norm {
    if !all_f32(&[&x, &gamma, &beta, &mean, &variance, &grad]) {
        return reference::norm_train_backward::<Flex>(x, gamma, beta, mean, variance, epsilon, relu6, grad);
    }
    let (x, gamma, beta, mean, variance, grad) =
        (contiguous(x), contiguous(gamma), contiguous(beta), contiguous(mean), contiguous(variance), contiguous(grad));
    let dims @ [n, c, h, w] = dims4(&x);
    let (xs, gs, bs, ms, vs, dys) =
        (values(&x), values(&gamma), values(&beta), values(&mean), values(&variance), values(&grad));
    let hw = h * w;
    let count = (n * hw) as f32;
    let inv_std: Vec<f32> = vs.iter().map(|v| 1.0 / (v + epsilon as f32).sqrt()).collect();

    // Per channel: Σ g and Σ g·x̂ over the batch, g the gradient past ReLU6.
    let sums: Vec<(f32, f32)> = parallel::map_range(c, |ch| {
        let (m, s, gamma, beta) = (ms[ch], inv_std[ch], gs[ch], bs[ch]);
        let (mut sum_g, mut sum_gx) = (0f64, 0f64);
        for i in 0..n {
            let base = (i * c + ch) * hw;
            let (src, dy) = (&xs[base..][..hw], &dys[base..][..hw]);
            if relu6 {
                let (mut lane_g, mut lane_gx) = ([0f32; 8], [0f32; 8]);
                for (x8, g8) in src.chunks(8).zip(dy.chunks(8)) {
                    for (k, (x, g)) in x8.iter().zip(g8).enumerate() {
                        let xhat = (x - m) * s;
                        let g = through_relu6(*g, gamma * xhat + beta);
                        lane_g[k] += g;
                        lane_gx[k] += g * xhat;
                    }
                }
                sum_g += lane_g.iter().sum::<f32>() as f64;
                sum_gx += lane_gx.iter().sum::<f32>() as f64;
            } else {
                sum_g += sum(dy) as f64;
                sum_gx += (dot_centred(src, m, dy) * s) as f64;
            }
        }
        (sum_g as f32, sum_gx as f32)
    });

    let mut dx = unwritten(xs.len());
    parallel::for_each_chunk(&mut dx, hw, |plane, dx| {
        let ch = plane % c;
        let (m, s, gamma, beta) = (ms[ch], inv_std[ch], gs[ch], bs[ch]);
        let (mean_g, mean_gx) = (sums[ch].0 / count, sums[ch].1 / count);
        let scale = gamma * s;
        let (src, dy) = (&xs[plane * hw..][..hw], &dys[plane * hw..][..hw]);
        for ((out, x), g) in dx.iter_mut().zip(src).zip(dy) {
            let xhat = (x - m) * s;
            let g = if relu6 { through_relu6(*g, gamma * xhat + beta) } else { *g };
            out.write(scale * (g - mean_g - xhat * mean_gx));
        }
    });
    // SAFETY: every plane was written in full just above.
    let dx = unsafe { into_written(dx) };
    let gamma_grad = sums.iter().map(|s| s.1).collect();
    let beta_grad = sums.iter().map(|s| s.0).collect();
    (tensor(dx, dims), tensor(gamma_grad, [c]), tensor(beta_grad, [c]))
}

// ---------------------------------------------------------------------------
// Depthwise 3×3, padding 1.

fn output_side(input: usize, stride: usize) -> usize {
    (input - 1) / stride + 1
}

/// For the tap `k` (0, 1, 2) of a 3-wide kernel along one axis: the outputs
/// `start..end` whose input `o·stride + k − 1` lies inside `0..input`, and
/// the input of the first of them.
fn tap_span(k: usize, stride: usize, input: usize, output: usize) -> (usize, usize, usize) {
    let start = usize::from(k == 0);
    let end = if input + 1 > k { (input + 1 - k).div_ceil(stride).min(output) } else { 0 };
    (start, end, (start * stride + k).saturating_sub(1))
}

/// `input_grad[o·stride + k − 1] += weight · out_grad[o]` along one row.
fn scatter_tap(input_grad: &mut [f32], out_grad: &[f32], weight: f32, k: usize, stride: usize) {
    let (start, end, first) = tap_span(k, stride, input_grad.len(), out_grad.len());
    if start >= end {
        return;
    }
    if stride == 1 {
        for (x, g) in input_grad[first..].iter_mut().zip(&out_grad[start..end]) {
            *x += weight * g;
        }
    } else {
        for (x, g) in input_grad[first..].iter_mut().step_by(stride).zip(&out_grad[start..end]) {
            *x += weight * g;
        }
    }
}

/// `Σ_o out_grad[o] · input[o·stride + k − 1]` along one row.
fn tap_dot(out_grad: &[f32], input: &[f32], k: usize, stride: usize) -> f32 {
    let (start, end, first) = tap_span(k, stride, input.len(), out_grad.len());
    if start >= end {
        return 0.0;
    }
    if stride == 1 {
        dot(&out_grad[start..end], &input[first..])
    } else {
        out_grad[start..end].iter().zip(input[first..].iter().step_by(stride)).map(|(g, v)| g * v).sum()
    }
}

/// The input row under output row `oy` for kernel row `ky`, if inside.
fn input_row(oy: usize, ky: usize, stride: usize, height: usize) -> Option<usize> {
    (oy * stride + ky).checked_sub(1).filter(|&iy| iy < height)
}

pub fn depthwise(x: FlexTensor, weight: FlexTensor, bias: Option<FlexTensor>, stride: usize) -> FlexTensor {
    let f32_only = all_f32(&[&x, &weight]) && bias.as_ref().is_none_or(|b| b.dtype() == DType::F32);
    if !f32_only {
        let fused = bias.is_some();
        let y = reference::depthwise::<Flex>(x, weight, bias, stride);
        return if fused { reference::relu6::<Flex>(y) } else { y };
    }
    let (x, weight, bias) = (contiguous(x), contiguous(weight), bias.map(contiguous));
    let [n, c, h, w] = dims4(&x);
    assert_eq!(dims4(&weight), [c, 1, 3, 3], "depthwise: a [{c}, 1, 3, 3] kernel expected");
    let (xs, ks, bs) = (values(&x), values(&weight), bias.as_ref().map(values));
    let (oh, ow) = (output_side(h, stride), output_side(w, stride));
    let mut out = unwritten(n * c * oh * ow);
    parallel::for_each_chunk(&mut out, oh * ow, |plane, out| {
        let ch = plane % c;
        let src = &xs[plane * h * w..][..h * w];
        let bias = bs.map(|bs| bs[ch]);
        PADDED.with_borrow_mut(|padded| {
            with_wide_vectors(|| depthwise_plane(src, [h, w], &ks[ch * 9..][..9], bias, stride, out, padded))
        });
    });
    // SAFETY: `depthwise_plane` writes its whole plane.
    tensor(unsafe { into_written(out) }, [n, c, oh, ow])
}

thread_local! {
    /// Each thread's zero-padded copy of the plane it convolves.
    static PADDED: std::cell::RefCell<Vec<f32>> = const { std::cell::RefCell::new(Vec::new()) };
}

/// Runs `f` compiled for AVX2 where the CPU has it (the crate is built
/// for baseline x86-64, whose SSE vectors are half as wide); `f` and what it
/// calls must be `#[inline(always)]` to be compiled into it.
#[inline(always)]
fn with_wide_vectors<R>(f: impl FnOnce() -> R) -> R {
    #[cfg(target_arch = "x86_64")]
    {
        #[target_feature(enable = "avx2")]
        fn avx2<R>(f: impl FnOnce() -> R) -> R {
            f()
        }
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU has just been checked to have AVX2.
            return unsafe { avx2(f) };
        }
    }
    f()
}

/// One output plane of a depthwise 3×3 convolution with padding 1: the
/// input copied into `padded` with a border of zeros, so every tap is a
/// plain unit-stride (or strided) run; with the bias added and ReLU6 applied
/// when there is a bias (the folded inference form).
#[inline(always)]
fn depthwise_plane(
    src: &[f32],
    [h, w]: [usize; 2],
    kernel: &[f32],
    bias: Option<f32>,
    stride: usize,
    out: &mut [MaybeUninit<f32>],
    padded: &mut Vec<f32>,
) {
    for o in out.iter_mut() {
        o.write(bias.unwrap_or(0.0));
    }
    // SAFETY: written just above.
    let out = unsafe { written(out) };
    let pw = w + 2;
    padded.resize((h + 2) * pw, 0.0);
    let padded = &mut padded[..(h + 2) * pw];
    padded[..pw].fill(0.0);
    padded[(h + 1) * pw..].fill(0.0);
    for (row, line) in padded[pw..].chunks_mut(pw).zip(src.chunks(w)) {
        row[0] = 0.0;
        row[1..=w].copy_from_slice(line);
        row[w + 1] = 0.0;
    }
    let ow = output_side(w, stride);
    for (oy, row) in out.chunks_mut(ow).enumerate() {
        for ky in 0..3 {
            let p = &padded[(oy * stride + ky) * pw..][..pw];
            let (k0, k1, k2) = (kernel[ky * 3], kernel[ky * 3 + 1], kernel[ky * 3 + 2]);
            if stride == 1 {
                for (((o, a), b), c) in row.iter_mut().zip(p).zip(&p[1..]).zip(&p[2..]) {
                    *o += k0 * a + k1 * b + k2 * c;
                }
            } else {
                for (ox, o) in row.iter_mut().enumerate() {
                    let i = ox * stride;
                    *o += k0 * p[i] + k1 * p[i + 1] + k2 * p[i + 2];
                }
            }
        }
        if bias.is_some() {
            for v in row.iter_mut() {
                *v = v.clamp(0.0, 6.0);
            }
        }
    }
}

pub fn depthwise_backward(
    x: FlexTensor,
    weight: FlexTensor,
    grad: FlexTensor,
    stride: usize,
) -> (FlexTensor, FlexTensor) {
    if !all_f32(&[&x, &weight, &grad]) {
        return reference::depthwise_backward::<Flex>(x, weight, grad, stride);
    }
    let (x, weight, grad) = (contiguous(x), contiguous(weight), contiguous(grad));
    let dims @ [n, c, h, w] = dims4(&x);
    let [_, _, oh, ow] = dims4(&grad);
    let (xs, ks, dys) = (values(&x), values(&weight), values(&grad));

    let mut dx = vec![0f32; xs.len()];
    parallel::for_each_chunk(&mut dx, h * w, |plane, dx| {
        let kernel = &ks[(plane % c) * 9..][..9];
        let dy = &dys[plane * oh * ow..][..oh * ow];
        for (oy, g) in dy.chunks(ow).enumerate() {
            for ky in 0..3 {
                let Some(iy) = input_row(oy, ky, stride, h) else { continue };
                let row = &mut dx[iy * w..][..w];
                for kx in 0..3 {
                    scatter_tap(row, g, kernel[ky * 3 + kx], kx, stride);
                }
            }
        }
    });

    let mut dk = vec![0f32; c * 9];
    parallel::for_each_chunk(&mut dk, 9, |ch, dk| {
        let mut acc = [0f64; 9];
        for i in 0..n {
            let plane = i * c + ch;
            let src = &xs[plane * h * w..][..h * w];
            let dy = &dys[plane * oh * ow..][..oh * ow];
            for (oy, g) in dy.chunks(ow).enumerate() {
                for ky in 0..3 {
                    let Some(iy) = input_row(oy, ky, stride, h) else { continue };
                    let input = &src[iy * w..][..w];
                    for kx in 0..3 {
                        acc[ky * 3 + kx] += tap_dot(g, input, kx, stride) as f64;
                    }
                }
            }
        }
        for (d, a) in dk.iter_mut().zip(acc) {
            *d = a as f32;
        }
    });
    (tensor(dx, dims), tensor(dk, [c, 1, 3, 3]))
}

// ---------------------------------------------------------------------------
// 1×1 convolution: per image, out[C_out × HW] = W[C_out × C_in] · x[C_in × HW].

/// A row-major matrix view for `gemm`: its first element and its strides
/// (row, column), in elements.
#[derive(Clone, Copy)]
struct Mat {
    ptr: *const f32,
    row: isize,
    col: isize,
}

impl Mat {
    fn rows(data: &[f32], cols: usize) -> Self {
        Mat { ptr: data.as_ptr(), row: cols as isize, col: 1 }
    }

    /// The transpose of a row-major `[rows × cols]` matrix stored in `data`.
    fn transposed(data: &[f32], cols: usize) -> Self {
        Mat { ptr: data.as_ptr(), row: 1, col: cols as isize }
    }
}

/// `out[m × n] (row-major) = lhs · rhs`, or `+=` when `accumulate`.
///
/// When `accumulate`, `out` must have been written before (by a previous
/// call); otherwise it is written in full.
#[allow(clippy::too_many_arguments)]
fn matmul(
    out: &mut [MaybeUninit<f32>],
    m: usize,
    n: usize,
    k: usize,
    lhs: Mat,
    rhs: Mat,
    accumulate: bool,
    threads: usize,
) {
    assert!(out.len() >= m * n);
    #[cfg(not(target_arch = "wasm32"))]
    let parallelism = if threads > 1 { gemm::Parallelism::Rayon(threads) } else { gemm::Parallelism::None };
    #[cfg(target_arch = "wasm32")]
    let parallelism = {
        let _ = threads;
        gemm::Parallelism::None
    };
    // SAFETY: `out` holds the m×n destination; `lhs` and `rhs` point into
    // live slices of at least m×k and k×n elements at the given strides (the
    // callers build them from slices of exactly those shapes), and the
    // destination overlaps neither.
    unsafe {
        gemm::gemm(
            m,
            n,
            k,
            out.as_mut_ptr().cast::<f32>(),
            1,
            n as isize,
            accumulate,
            lhs.ptr,
            lhs.col,
            lhs.row,
            rhs.ptr,
            rhs.col,
            rhs.row,
            1.0,
            1.0,
            false,
            false,
            false,
            parallelism,
        );
    }
}

/// Runs `f(image, out, threads for gemm)` on each image's chunk of `out`:
/// images side by side when there are enough of them for every thread,
/// otherwise one after another with `gemm` spread over the threads.
fn per_image<T: Send>(out: &mut [T], images: usize, f: impl Fn(usize, &mut [T], usize) + Sync + Send) {
    let chunk = out.len() / images.max(1);
    if chunk == 0 {
        return;
    }
    let threads = parallel::threads();
    if images >= threads {
        parallel::for_each_chunk(out, chunk, |i, out| f(i, out, 1));
    } else {
        for (i, out) in out.chunks_mut(chunk).enumerate() {
            f(i, out, threads);
        }
    }
}

pub fn pointwise(x: FlexTensor, weight: FlexTensor, bias: Option<FlexTensor>, relu6: bool) -> FlexTensor {
    let f32_only = all_f32(&[&x, &weight]) && bias.as_ref().is_none_or(|b| b.dtype() == DType::F32);
    if !f32_only {
        let y = reference::pointwise::<Flex>(x, weight, bias);
        return if relu6 { reference::relu6::<Flex>(y) } else { y };
    }
    let (x, weight, bias) = (contiguous(x), contiguous(weight), bias.map(contiguous));
    let [n, cin, h, w] = dims4(&x);
    let [cout, wcin, kh, kw] = dims4(&weight);
    assert_eq!([wcin, kh, kw], [cin, 1, 1], "pointwise: a [C_out, {cin}, 1, 1] kernel expected");
    let hw = h * w;
    let (xs, ws, bs) = (values(&x), values(&weight), bias.as_ref().map(values));
    let mut out = unwritten(n * cout * hw);
    per_image(&mut out, n, |i, out, threads| {
        let input = &xs[i * cin * hw..][..cin * hw];
        matmul(out, cout, hw, cin, Mat::rows(ws, cin), Mat::rows(input, hw), false, threads);
        // SAFETY: the product wrote the image's whole output.
        let out = unsafe { written(out) };
        if let Some(bs) = bs {
            for (row, b) in out.chunks_mut(hw).zip(bs) {
                if relu6 {
                    for v in row.iter_mut() {
                        *v = (*v + b).clamp(0.0, 6.0);
                    }
                } else {
                    for v in row.iter_mut() {
                        *v += b;
                    }
                }
            }
        }
    });
    // SAFETY: every image's output was written above.
    tensor(unsafe { into_written(out) }, [n, cout, h, w])
}

pub fn pointwise_backward(x: FlexTensor, weight: FlexTensor, grad: FlexTensor) -> (FlexTensor, FlexTensor) {
    if !all_f32(&[&x, &weight, &grad]) {
        return reference::pointwise_backward::<Flex>(x, weight, grad);
    }
    let (x, weight, grad) = (contiguous(x), contiguous(weight), contiguous(grad));
    let dims @ [n, cin, h, w] = dims4(&x);
    let [cout, _, _, _] = dims4(&weight);
    let hw = h * w;
    let (xs, ws, dys) = (values(&x), values(&weight), values(&grad));

    // dx = Wᵀ · dy, per image.
    let mut dx = unwritten(xs.len());
    per_image(&mut dx, n, |i, dx, threads| {
        let dy = &dys[i * cout * hw..][..cout * hw];
        matmul(dx, cin, hw, cout, Mat::transposed(ws, cin), Mat::rows(dy, hw), false, threads);
    });

    // dW = Σ_images dy · xᵀ, each thread summing its share of the images.
    let threads = parallel::threads();
    let groups = n.clamp(1, threads);
    let mut partial = unwritten(groups * cout * cin);
    let gemm_threads = if groups == 1 { threads } else { 1 };
    parallel::for_each_chunk(&mut partial, cout * cin, |group, dw| {
        for (j, i) in (group..n).step_by(groups).enumerate() {
            let dy = &dys[i * cout * hw..][..cout * hw];
            let input = &xs[i * cin * hw..][..cin * hw];
            matmul(dw, cout, cin, hw, Mat::rows(dy, hw), Mat::transposed(input, hw), j > 0, gemm_threads);
        }
    });
    // SAFETY: each group has at least one image, whose product wrote its
    // partial sum in full; so did every image's product for dx.
    let (dx, partial) = unsafe { (into_written(dx), into_written(partial)) };
    let mut dw = partial[..cout * cin].to_vec();
    for group in partial.chunks(cout * cin).skip(1) {
        for (d, p) in dw.iter_mut().zip(group) {
            *d += p;
        }
    }
    (tensor(dx, dims), tensor(dw, [cout, cin, 1, 1]))
}

// ---------------------------------------------------------------------------
// Channels last (NHWC), for inference: a pixel's channels are contiguous, so
// the depthwise and stem convolutions vectorise over channels whatever the
// plane's size and stride, and a 1×1 convolution over the whole batch is one
// matrix product, `[N·H·W × C_in] · Wᵀ`.

/// A `[C_out, C_in, 3, 3]` kernel as `[C_in][tap][C_out]`: each tap's
/// weights over the output channels side by side.
fn taps_by_channel(ws: &[f32], cout: usize, cin: usize) -> Vec<f32> {
    let mut taps = vec![0f32; cin * 9 * cout];
    for co in 0..cout {
        for ci in 0..cin {
            for tap in 0..9 {
                taps[(ci * 9 + tap) * cout + co] = ws[(co * cin + ci) * 9 + tap];
            }
        }
    }
    taps
}

/// The input column under output column `ox` for kernel column `kx`, if inside.
#[inline(always)]
fn input_column(ox: usize, kx: usize, stride: usize, width: usize) -> Option<usize> {
    (ox * stride + kx).checked_sub(1).filter(|&ix| ix < width)
}

/// `out[c] = bias[c]` for every pixel of `out`, then the written floats.
fn start_from_bias<'a>(out: &'a mut [MaybeUninit<f32>], bias: &[f32]) -> &'a mut [f32] {
    for pixel in out.chunks_mut(bias.len()) {
        for (o, b) in pixel.iter_mut().zip(bias) {
            o.write(*b);
        }
    }
    // SAFETY: every pixel, and so every element, was written just above.
    unsafe { written(out) }
}

#[inline(always)]
fn clamp_relu6(values: &mut [f32]) {
    for v in values {
        *v = v.clamp(0.0, 6.0);
    }
}

pub fn depthwise_channels_last(x: FlexTensor, weight: FlexTensor, bias: FlexTensor, stride: usize) -> FlexTensor {
    if !all_f32(&[&x, &weight, &bias]) {
        return reference::through_nchw::<Flex>(x, |x| {
            reference::relu6::<Flex>(reference::depthwise::<Flex>(x, weight, Some(bias), stride))
        });
    }
    let (x, weight, bias) = (contiguous(x), contiguous(weight), contiguous(bias));
    let [n, h, w, c] = dims4(&x);
    assert_eq!(dims4(&weight), [c, 1, 3, 3], "depthwise: a [{c}, 1, 3, 3] kernel expected");
    let (xs, bs) = (values(&x), values(&bias));
    let taps = taps_by_channel(values(&weight), c, 1);
    let (oh, ow) = (output_side(h, stride), output_side(w, stride));
    let mut out = unwritten(n * oh * ow * c);
    parallel::for_each_chunk(&mut out, ow * c, |row, out| {
        let (image, oy) = (row / oh, row % oh);
        let src = &xs[image * h * w * c..][..h * w * c];
        let out = start_from_bias(out, bs);
        let rows = [0, 1, 2].map(|ky| input_row(oy, ky, stride, h).map(|iy| &src[iy * w * c..][..w * c]));
        with_wide_vectors(|| depthwise_row_channels_last(rows, &taps, stride, out));
    });
    // SAFETY: every row was written in full.
    tensor(unsafe { into_written(out) }, [n, oh, ow, c])
}

/// One output row of the depthwise convolution, then ReLU6: `out` (started
/// from the bias) += the taps over `rows`, the three input rows under it
/// (`None` above or below the plane), each `w × c` channels last.
#[inline(always)]
fn depthwise_row_channels_last(rows: [Option<&[f32]>; 3], taps: &[f32], stride: usize, out: &mut [f32]) {
    let c = taps.len() / 9;
    let w = rows.iter().flatten().next().map_or(0, |r| r.len() / c);
    let all_rows = if let [Some(r0), Some(r1), Some(r2)] = rows { Some([r0, r1, r2]) } else { None };
    for (ox, pixel) in out.chunks_exact_mut(c).enumerate() {
        match all_rows {
            // Inside the plane: all nine taps at once, one pass over the pixel.
            Some(rows) if ox * stride >= 1 && ox * stride + 1 < w => {
                nine_taps(pixel, rows, (ox * stride - 1) * c, taps);
            }
            _ => {
                for (ky, line) in rows.iter().enumerate() {
                    let Some(line) = line else { continue };
                    for kx in 0..3 {
                        let Some(ix) = input_column(ox, kx, stride, w) else { continue };
                        let tap = &taps[(ky * 3 + kx) * c..][..c];
                        for ((o, k), v) in pixel.iter_mut().zip(tap).zip(&line[ix * c..][..c]) {
                            *o += k * v;
                        }
                    }
                }
            }
        }
    }
    clamp_relu6(out);
}

/// `pixel[c] += Σ_taps k[tap][c] · input[tap][c]` for a pixel whose 3×3
/// neighbourhood lies inside the plane: `base` is the offset of its
/// top-left input pixel in each of the three input rows.
#[inline(always)]
fn nine_taps(pixel: &mut [f32], rows: [&[f32]; 3], base: usize, taps: &[f32]) {
    let c = pixel.len();
    let input = |ky: usize, kx: usize| &rows[ky][base + kx * c..][..c];
    let tap = |t: usize| &taps[t * c..][..c];
    let (i0, i1, i2, i3, i4, i5, i6, i7, i8) = (
        input(0, 0),
        input(0, 1),
        input(0, 2),
        input(1, 0),
        input(1, 1),
        input(1, 2),
        input(2, 0),
        input(2, 1),
        input(2, 2),
    );
    let (k0, k1, k2, k3, k4, k5, k6, k7, k8) = (tap(0), tap(1), tap(2), tap(3), tap(4), tap(5), tap(6), tap(7), tap(8));
    for ch in 0..c {
        pixel[ch] += k0[ch] * i0[ch]
            + k1[ch] * i1[ch]
            + k2[ch] * i2[ch]
            + k3[ch] * i3[ch]
            + k4[ch] * i4[ch]
            + k5[ch] * i5[ch]
            + k6[ch] * i6[ch]
            + k7[ch] * i7[ch]
            + k8[ch] * i8[ch];
    }
}

pub fn stem_channels_last(x: FlexTensor, weight: FlexTensor, bias: FlexTensor, stride: usize) -> FlexTensor {
    if !all_f32(&[&x, &weight, &bias]) {
        return reference::stem_channels_last::<Flex>(x, weight, bias, stride);
    }
    let (x, weight, bias) = (contiguous(x), contiguous(weight), contiguous(bias));
    let [n, cin, h, w] = dims4(&x);
    let [cout, wcin, kh, kw] = dims4(&weight);
    assert_eq!([wcin, kh, kw], [cin, 3, 3], "stem: a [C_out, {cin}, 3, 3] kernel expected");
    let (xs, bs) = (values(&x), values(&bias));
    let taps = taps_by_channel(values(&weight), cout, cin);
    let (oh, ow) = (output_side(h, stride), output_side(w, stride));
    let mut out = unwritten(n * oh * ow * cout);
    parallel::for_each_chunk(&mut out, ow * cout, |row, out| {
        let (image, oy) = (row / oh, row % oh);
        let src = &xs[image * cin * h * w..][..cin * h * w];
        let out = start_from_bias(out, bs);
        // The input under one output pixel, in the order of `taps` (plane,
        // then tap), with zeros where the kernel hangs over the border.
        let mut window = vec![0f32; cin * 9];
        with_wide_vectors(|| {
            for (ox, pixel) in out.chunks_exact_mut(cout).enumerate() {
                window.fill(0.0);
                for (ci, plane) in src.chunks(h * w).enumerate() {
                    for ky in 0..3 {
                        let Some(iy) = input_row(oy, ky, stride, h) else { continue };
                        for kx in 0..3 {
                            let Some(ix) = input_column(ox, kx, stride, w) else { continue };
                            window[ci * 9 + ky * 3 + kx] = plane[iy * w + ix];
                        }
                    }
                }
                weigh_window(pixel, &window, &taps);
            }
            clamp_relu6(out);
        });
    });
    // SAFETY: every row was written in full.
    tensor(unsafe { into_written(out) }, [n, oh, ow, cout])
}

/// `pixel[c] += Σ_t window[t] · taps[t][c]`, eight output channels at a
/// time held in registers over all the taps, rather than the pixel read and
/// written back once per tap.
#[inline(always)]
fn weigh_window(pixel: &mut [f32], window: &[f32], taps: &[f32]) {
    const LANES: usize = 8;
    let c = pixel.len();
    let mut chunks = pixel.chunks_exact_mut(LANES);
    for (j, chunk) in (&mut chunks).enumerate() {
        let mut acc = [0f32; LANES];
        acc.copy_from_slice(chunk);
        for (t, &v) in window.iter().enumerate() {
            let k = &taps[t * c + j * LANES..][..LANES];
            for (a, k) in acc.iter_mut().zip(k) {
                *a += v * k;
            }
        }
        chunk.copy_from_slice(&acc);
    }
    let rest = chunks.into_remainder();
    let first = c - rest.len();
    for (i, o) in rest.iter_mut().enumerate() {
        for (t, &v) in window.iter().enumerate() {
            *o += v * taps[t * c + first + i];
        }
    }
}

pub fn pointwise_channels_last(x: FlexTensor, weight: FlexTensor, bias: FlexTensor, relu6: bool) -> FlexTensor {
    if !all_f32(&[&x, &weight, &bias]) {
        let weight = reference::by_output::<Flex>(weight);
        return reference::through_nchw::<Flex>(x, |x| {
            let y = reference::pointwise::<Flex>(x, weight, Some(bias));
            if relu6 { reference::relu6::<Flex>(y) } else { y }
        });
    }
    let (x, weight, bias) = (contiguous(x), contiguous(weight), contiguous(bias));
    let [n, h, w, cin] = dims4(&x);
    let cout = bias.layout().shape().num_elements();
    assert_eq!(dims(&weight), [cin, cout], "pointwise: weights [{cin}, {cout}] expected (by input channel)");
    let unit = Pointwise { by_input: values(&weight), bias: values(&bias) };
    let xs = values(&x);
    let pixels = n * h * w;
    // One product per thread, over its share of the batch's pixels.
    let share = pixels.div_ceil(parallel::threads()).max(1);
    let mut out = unwritten(pixels * cout);
    parallel::for_each_chunk(&mut out, share * cout, |part, out| {
        let rows = out.len() / cout;
        let input = &xs[part * share * cin..][..rows * cin];
        let out = start_from_bias(out, unit.bias);
        with_wide_vectors(|| {
            unit.accumulate(input, out);
            if relu6 {
                clamp_relu6(out);
            }
        });
    });
    // SAFETY: every share was written in full.
    tensor(unsafe { into_written(out) }, [n, h, w, cout])
}

// ---------------------------------------------------------------------------
// A whole inverted-residual block, channels last, a strip of rows at a time:
// the expanded activations (six times the block's input) and the depthwise
// output live only in strip-sized buffers that stay in cache, instead of
// making full-plane trips through memory between three kernels (at 299² the
// first blocks' expanded planes are 150² × 96 floats, 8.6 MB a patch).

/// The expanded input rows one strip may hold, in floats (about 192 KiB).
const STRIP_FLOATS: usize = 48 * 1024;

/// A folded 1×1 convolution, its weights laid out `[C_in][C_out]` (each
/// input channel's weights over the outputs side by side) and its bias.
struct Pointwise<'a> {
    by_input: &'a [f32],
    bias: &'a [f32],
}

impl Pointwise<'_> {
    fn cin(&self) -> usize {
        self.by_input.len() / self.bias.len().max(1)
    }

    /// `out[p] += W · input[p]` for every pixel `p` of `input` (channels last).
    fn accumulate(&self, input: &[f32], out: &mut [f32]) {
        #[cfg(all(target_arch = "wasm32", target_feature = "simd128"))]
        simd128::accumulate_pixels(input, self.by_input, self.cin(), out);
        #[cfg(not(all(target_arch = "wasm32", target_feature = "simd128")))]
        {
            let (cin, cout) = (self.cin(), self.bias.len());
            let pixels = input.len() / cin;
            assert_eq!(out.len(), pixels * cout);
            // SAFETY: `out` is written memory; the product only writes floats into it.
            let out = unsafe { &mut *(out as *mut [f32] as *mut [MaybeUninit<f32>]) };
            matmul(out, pixels, cout, cin, Mat::rows(input, cin), Mat::rows(self.by_input, cout), true, 1);
        }
    }
}

/// The 1×1 convolution's inner loop in wasm, written with simd128
/// intrinsics. `gemm`'s simd128 path packs both operands on every call and
/// keeps a 12 × 4 tile of outputs; for the network's shapes (few input
/// channels, thousands of pixels) a 4-pixel × 8-channel tile read straight
/// from the input is faster (with the block kernel, one 299² patch 60 → 55
/// ms, 16 patches 1.07–1.11 → 0.84 s). (The depthwise loop written the same
/// way, its taps held in registers, measured no faster than the
/// autovectorised one, so there is none.)
#[cfg(all(target_arch = "wasm32", target_feature = "simd128"))]
mod simd128 {
    use core::arch::wasm32::{f32x4_add, f32x4_mul, v128, v128_load, v128_load32_splat, v128_store};

    const PIXELS: usize = 4;
    const CHANNELS: usize = 8;

    /// `out[p][co] += Σ_ci input[p][ci] · by_input[ci][co]`.
    pub(super) fn accumulate_pixels(input: &[f32], by_input: &[f32], cin: usize, out: &mut [f32]) {
        let cout = by_input.len() / cin.max(1);
        let pixels = input.len() / cin.max(1);
        assert!(input.len() == pixels * cin && out.len() == pixels * cout, "1×1 convolution: operand sizes");
        let wide = cout - cout % CHANNELS;
        let tiled = pixels - pixels % PIXELS;
        let (input, input_rest) = input.split_at(tiled * cin);
        let (out, output_rest) = out.split_at_mut(tiled * cout);
        for (x, o) in input.chunks_exact(PIXELS * cin).zip(out.chunks_exact_mut(PIXELS * cout)) {
            for co in (0..wide).step_by(CHANNELS) {
                // SAFETY: `x` holds 4 pixels of `cin` floats, `o` 4 of `cout`,
                // `by_input` `cin` rows of `cout`; `co + 8 ≤ cout`, so every
                // load and store below lies inside its slice (wasm's v128
                // loads and stores need no alignment).
                unsafe { tile(x.as_ptr(), by_input.as_ptr().add(co), o.as_mut_ptr().add(co), cin, cout) };
            }
            for q in 0..PIXELS {
                accumulate_scalar(&x[q * cin..][..cin], by_input, wide, &mut o[q * cout..][..cout]);
            }
        }
        for (x, o) in input_rest.chunks_exact(cin).zip(output_rest.chunks_exact_mut(cout)) {
            accumulate_scalar(x, by_input, 0, o);
        }
    }

    /// Four pixels × eight output channels, held in registers over all the
    /// input channels.
    #[inline(always)]
    unsafe fn tile(x: *const f32, w: *const f32, o: *mut f32, cin: usize, cout: usize) {
        unsafe {
            let mut acc = [[v128_load(o as *const v128), v128_load(o.add(4) as *const v128)]; PIXELS];
            for (q, a) in acc.iter_mut().enumerate().skip(1) {
                *a = [v128_load(o.add(q * cout) as *const v128), v128_load(o.add(q * cout + 4) as *const v128)];
            }
            for ci in 0..cin {
                let row = w.add(ci * cout);
                let (w0, w1) = (v128_load(row as *const v128), v128_load(row.add(4) as *const v128));
                for (q, a) in acc.iter_mut().enumerate() {
                    let v = v128_load32_splat(x.add(q * cin + ci) as *const u32);
                    a[0] = f32x4_add(a[0], f32x4_mul(v, w0));
                    a[1] = f32x4_add(a[1], f32x4_mul(v, w1));
                }
            }
            for (q, a) in acc.iter().enumerate() {
                v128_store(o.add(q * cout) as *mut v128, a[0]);
                v128_store(o.add(q * cout + 4) as *mut v128, a[1]);
            }
        }
    }

    /// One pixel's output channels `from..`, plainly.
    fn accumulate_scalar(x: &[f32], by_input: &[f32], from: usize, o: &mut [f32]) {
        let cout = o.len();
        for (ci, &v) in x.iter().enumerate() {
            for (o, w) in o[from..].iter_mut().zip(&by_input[ci * cout + from..][..cout - from]) {
                *o += v * w;
            }
        }
    }
}

/// The folded parts of one block and the size of its input plane.
struct Bottleneck<'a> {
    expand: Pointwise<'a>,
    /// The depthwise kernel as [`taps_by_channel`] lays it out, and its bias.
    taps: &'a [f32],
    depthwise_bias: &'a [f32],
    project: Pointwise<'a>,
    stride: usize,
    residual: bool,
    height: usize,
    width: usize,
}

impl Bottleneck<'_> {
    fn hidden(&self) -> usize {
        self.depthwise_bias.len()
    }

    /// Output rows per strip: as many as keep the strip's expanded input
    /// rows within [`STRIP_FLOATS`].
    fn strip_rows(&self) -> usize {
        let rows_held = STRIP_FLOATS / (self.width * self.hidden()).max(1);
        (rows_held.saturating_sub(2) / self.stride).max(1)
    }

    /// The output rows `rows` of one image: `input` is its whole
    /// `height × width × C_in` plane, `out` exactly those rows.
    fn run(&self, input: &[f32], rows: std::ops::Range<usize>, out: &mut [MaybeUninit<f32>]) {
        let (h, w, s) = (self.height, self.width, self.stride);
        let (cin, hidden, cout) = (self.expand.cin(), self.hidden(), self.project.bias.len());
        let ow = output_side(w, s);
        let line = w * hidden;
        let strip = self.strip_rows();
        let mut expanded = vec![0f32; (strip * s + 2).min(h) * line];
        let mut depthwise = vec![0f32; strip * ow * hidden];
        // `expanded` holds the expanded input rows `first..first + held`.
        let (mut first, mut held) = (0, 0);
        let out = start_from_bias(out, self.project.bias);
        for oy0 in rows.clone().step_by(strip) {
            let oy1 = (oy0 + strip).min(rows.end);
            let (lo, hi) = ((oy0 * s).saturating_sub(1), ((oy1 - 1) * s + 2).min(h));
            // Rows the last strip expanded that this one needs again.
            // (`lo` never moves back, so they are the first ones it needs.)
            let reused = (first + held).min(hi).saturating_sub(lo);
            if reused > 0 {
                expanded.copy_within((lo - first) * line..(lo - first + reused) * line, 0);
            }
            let fresh = &mut expanded[reused * line..(hi - lo) * line];
            let fresh = start_from_bias_written(fresh, self.expand.bias);
            self.expand.accumulate(&input[(lo + reused) * w * cin..hi * w * cin], fresh);
            clamp_relu6(fresh);
            (first, held) = (lo, hi - lo);

            let strip_out = &mut depthwise[..(oy1 - oy0) * ow * hidden];
            for (oy, dst) in (oy0..oy1).zip(strip_out.chunks_exact_mut(ow * hidden)) {
                let rows =
                    [0, 1, 2].map(|ky| input_row(oy, ky, s, h).map(|iy| &expanded[(iy - first) * line..][..line]));
                start_from_bias_written(dst, self.depthwise_bias);
                depthwise_row_channels_last(rows, self.taps, s, dst);
            }

            let dst = &mut out[(oy0 - rows.start) * ow * cout..(oy1 - rows.start) * ow * cout];
            if self.residual {
                let skip = &input[oy0 * w * cin..oy1 * w * cin];
                for (o, v) in dst.iter_mut().zip(skip) {
                    *o += v;
                }
            }
            self.project.accumulate(strip_out, dst);
        }
    }
}

/// [`start_from_bias`] over floats already written.
fn start_from_bias_written<'a>(out: &'a mut [f32], bias: &[f32]) -> &'a mut [f32] {
    for pixel in out.chunks_mut(bias.len()) {
        pixel.copy_from_slice(bias);
    }
    out
}

/// Inference, channels last: a whole inverted-residual block with an
/// expansion — 1×1 expansion with bias and ReLU6, depthwise 3×3 at `stride`
/// with bias and ReLU6, 1×1 projection with bias, plus the input when
/// `residual` — strip by strip (see [`STRIP_FLOATS`]).
#[allow(clippy::too_many_arguments)]
pub fn bottleneck_channels_last(
    x: FlexTensor,
    expand_weight: FlexTensor,
    expand_bias: FlexTensor,
    depthwise_weight: FlexTensor,
    depthwise_bias: FlexTensor,
    project_weight: FlexTensor,
    project_bias: FlexTensor,
    stride: usize,
    residual: bool,
) -> FlexTensor {
    let parts = [&x, &expand_weight, &expand_bias, &depthwise_weight, &depthwise_bias, &project_weight, &project_bias];
    if !all_f32(&parts) {
        return reference::bottleneck_channels_last::<Flex>(
            x,
            [expand_weight, expand_bias],
            [depthwise_weight, depthwise_bias],
            [project_weight, project_bias],
            stride,
            residual,
        );
    }
    let [x, ew, eb, dw, db, pw, pb] =
        [x, expand_weight, expand_bias, depthwise_weight, depthwise_bias, project_weight, project_bias].map(contiguous);
    let [n, h, w, cin] = dims4(&x);
    let [hidden, cout] = [db.layout().shape().num_elements(), pb.layout().shape().num_elements()];
    assert_eq!(dims(&ew), [cin, hidden], "bottleneck: expansion weights [{cin}, {hidden}] expected");
    assert_eq!(dims4(&dw), [hidden, 1, 3, 3], "bottleneck: a [{hidden}, 1, 3, 3] depthwise kernel expected");
    assert_eq!(dims(&pw), [hidden, cout], "bottleneck: projection weights [{hidden}, {cout}] expected");
    assert!(!residual || (stride == 1 && cout == cin), "bottleneck: a residual needs stride 1 and C_out = C_in");
    let taps = taps_by_channel(values(&dw), hidden, 1);
    let block = Bottleneck {
        expand: Pointwise { by_input: values(&ew), bias: values(&eb) },
        taps: &taps,
        depthwise_bias: values(&db),
        project: Pointwise { by_input: values(&pw), bias: values(&pb) },
        stride,
        residual,
        height: h,
        width: w,
    };
    let xs = values(&x);
    let (oh, ow) = (output_side(h, stride), output_side(w, stride));
    let (image_in, image_out) = (h * w * cin, oh * ow * cout);
    let mut out = unwritten(n * image_out);
    let threads = parallel::threads();
    if n >= threads {
        parallel::for_each_chunk(&mut out, image_out, |i, out| {
            with_wide_vectors(|| block.run(&xs[i * image_in..][..image_in], 0..oh, out));
        });
    } else {
        // Fewer images than threads: each image's rows shared out, each
        // share expanding the one or two rows above it again.
        let share = oh.div_ceil(threads.div_ceil(n.max(1))).max(1);
        for (i, out) in out.chunks_mut(image_out).enumerate() {
            let input = &xs[i * image_in..][..image_in];
            parallel::for_each_chunk(out, share * ow * cout, |part, out| {
                let start = part * share;
                let rows = start..start + out.len() / (ow * cout);
                with_wide_vectors(|| block.run(input, rows, out));
            });
        }
    }
    // SAFETY: every image's rows were written in full.
    tensor(unsafe { into_written(out) }, [n, oh, ow, cout])
}

/// Inference: a dense layer, `x [B, in] · W [in, out] + b` (Burn's `Linear`
/// layout). For a few rows, each output row is built as a sum of weight
/// rows scaled by the inputs, which reads the weights once and packs
/// nothing (the head's 1280×1280 layer is most of a single patch's memory
/// traffic); for more, one `gemm` product.
pub fn dense(x: FlexTensor, weight: FlexTensor, bias: FlexTensor) -> FlexTensor {
    if !all_f32(&[&x, &weight, &bias]) {
        return reference::dense::<Flex>(x, weight, bias);
    }
    let (x, weight, bias) = (contiguous(x), contiguous(weight), contiguous(bias));
    let shape = x.layout().shape();
    assert_eq!(shape.num_dims(), 2, "dense: a [batch, features] input expected, got {shape:?}");
    let (rows, din) = (shape[0], shape[1]);
    let wshape = weight.layout().shape();
    assert_eq!(wshape[0], din, "dense: weights of [{din}, out] expected, got {wshape:?}");
    let dout = wshape[1];
    let (xs, ws, bs) = (values(&x), values(&weight), values(&bias));
    let mut out = unwritten(rows * dout);
    if rows <= 4 {
        // Columns side by side across the threads, each over every input.
        let share = dout.div_ceil(parallel::threads()).max(1);
        for (r, out) in out.chunks_mut(dout).enumerate() {
            let input = &xs[r * din..][..din];
            parallel::for_each_chunk(out, share, |part, out| {
                let start = part * share;
                let out = start_from_bias(out, &bs[start..][..out.len()]);
                with_wide_vectors(|| {
                    for (i, &xi) in input.iter().enumerate() {
                        for (o, w) in out.iter_mut().zip(&ws[i * dout + start..]) {
                            *o += xi * w;
                        }
                    }
                });
            });
        }
    } else {
        matmul(&mut out, rows, dout, din, Mat::rows(xs, din), Mat::rows(ws, dout), false, parallel::threads());
        // SAFETY: the product wrote every row.
        let written_out = unsafe { written(&mut out) };
        for row in written_out.chunks_mut(dout) {
            for (o, b) in row.iter_mut().zip(bs) {
                *o += b;
            }
        }
    }
    // SAFETY: every row was written in full above.
    tensor(unsafe { into_written(out) }, [rows, dout])
}
