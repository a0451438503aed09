//! Times the scale network (MobileNetV2 of Table 5.2) on Burn's `flex` CPU
//! backend: inference at 299² and 128², a training step at both, and, with
//! `--layers`, each layer of a training step on its own, so that the figures
//! can be set beside PyTorch's (`bench/net_bench.py` measures the same cases;
//! `scripts/bench-net.sh` runs both and writes BENCHMARKS.md).
//!
//! ```sh
//! cargo build --release --example net_bench
//! target/release/examples/net_bench [--quick] [--cases infer-299-b1,train-128-b32]
//! target/release/examples/net_bench --list             # the case names
//! target/release/examples/net_bench --layers [--layer-px 128] [--layer-batch 32]
//! # any case of the pattern, on a GPU backend of a build with its feature:
//! target/release/examples/net_bench --backend wgpu --cases infer-128-b50-w35,train-299-b32
//! ```
//!
//! A case is `infer` or `train`, the input side, `b` and the batch, then
//! optionally `unfused` (batch norms not folded), `rN` (the step on N
//! replicas) and `wNN` (the network's width ×100; default 100).
//!
//! Each case prints one JSON line `{"case": …, "ms": …, "runs": …, "cores": …}`:
//! the median wall time of `runs` runs after warm-up, results read back with
//! `into_data` so that the time includes the compute, and the mean number of
//! busy cores over the timed runs (CPU time of all threads / wall time).

use burn::module::Module;
use burn::nn::conv::{Conv2d, Conv2dConfig};
use burn::nn::{BatchNorm, BatchNormConfig, PaddingConfig2d};
use burn::optim::SgdConfig;
use burn::optim::momentum::MomentumConfig;
use burn::tensor::activation::{relu, relu6};
use burn::tensor::ops::PadMode;
use burn::tensor::{Device, Distribution, Slice, Tensor, Tolerance};
use lise::model::{STAGES, ScaleHead, ScaleNetConfig, make_divisible};
use lise::train::LossKind;
use lise::train::replicas::step_gradients;
use std::time::Instant;

/// CPU time of this process so far, threads that have ended included (a
/// training step on replicas runs on threads of its own), in ns (Linux:
/// user + system time from `/proc/self/stat`, in clock ticks of 10 ms).
fn process_cpu_ns() -> f64 {
    let Ok(stat) = std::fs::read_to_string("/proc/self/stat") else {
        return f64::NAN;
    };
    // Fields after the command name, which is in parentheses: utime and stime are the 12th and 13th.
    let fields: Vec<&str> = stat.rsplit_once(')').map_or(vec![], |(_, rest)| rest.split_whitespace().collect());
    let ticks = |i: usize| fields.get(i).and_then(|v| v.parse::<f64>().ok()).unwrap_or(f64::NAN);
    (ticks(11) + ticks(12)) * 1e7
}

/// Median of `runs` timed calls of `f` in ms, after `warmup` untimed ones,
/// and the mean number of busy cores over the timed calls (CPU time / wall).
fn median_ms(warmup: usize, runs: usize, mut f: impl FnMut()) -> (f64, f64) {
    for _ in 0..warmup {
        f();
    }
    let (wall, cpu) = (Instant::now(), process_cpu_ns());
    let mut times: Vec<f64> = (0..runs)
        .map(|_| {
            let start = Instant::now();
            f();
            start.elapsed().as_secs_f64() * 1e3
        })
        .collect();
    let cores = (process_cpu_ns() - cpu) / (wall.elapsed().as_secs_f64() * 1e9);
    times.sort_by(f64::total_cmp);
    let n = times.len();
    let median = if n % 2 == 1 { times[n / 2] } else { 0.5 * (times[n / 2 - 1] + times[n / 2]) };
    (median, cores)
}

/// (name, runs, quick runs). `-rN`: the training step on N replicas
/// (`lise train --replicas N`).
const CASES: [(&str, usize, usize); 9] = [
    ("infer-299-b1", 30, 5),
    ("infer-299-b1-unfused", 30, 5),
    ("infer-299-b16", 10, 2),
    ("infer-128-b1", 50, 5),
    ("infer-128-b16", 15, 3),
    ("train-128-b32", 8, 2),
    ("train-299-b32", 3, 1),
    ("train-128-b32-r2", 8, 2),
    ("train-299-b32-r2", 3, 1),
];

/// A case, parsed.
struct Case {
    train: bool,
    px: usize,
    batch: usize,
    unfused: bool,
    replicas: usize,
    width: f64,
}

fn parse(case: &str) -> Option<Case> {
    let parts: Vec<&str> = case.split('-').collect();
    let train = match *parts.first()? {
        "train" => true,
        "infer" => false,
        _ => return None,
    };
    let px = parts.get(1)?.parse().ok()?;
    let batch = parts.get(2)?.strip_prefix('b')?.parse().ok()?;
    let mut parsed = Case { train, px, batch, unfused: false, replicas: 1, width: 1.0 };
    for part in &parts[3..] {
        if *part == "unfused" {
            parsed.unfused = true;
        } else if let Some(r) = part.strip_prefix('r') {
            parsed.replicas = r.parse().ok()?;
        } else if let Some(w) = part.strip_prefix('w') {
            parsed.width = w.parse::<f64>().ok()? / 100.0;
        } else {
            return None;
        }
    }
    Some(parsed)
}

fn run_case(case: &str, runs: usize, base: &Device) -> (f64, f64) {
    let Case { train, px, batch, unfused, replicas, width } = parse(case).expect("a case of the pattern");
    let cfg = ScaleNetConfig::new().with_input_px(px).with_width(width);
    if train {
        let device = base.clone().autodiff();
        device.seed(1);
        // The method's head and loss, as the PyTorch peer computes them.
        let mut net = Some(cfg.init(&device).with_scale_head(ScaleHead::Softplus).with_output_bias(5.0));
        let momentum = MomentumConfig { momentum: 0.9, dampening: 0.0, nesterov: false };
        let mut optim = SgdConfig::new().with_momentum(Some(momentum)).init();
        let x = Tensor::<4>::random([batch, 1, px, px], Distribution::Uniform(-1.0, 1.0), &device);
        let y = Tensor::<2>::random([batch, 1], Distribution::Uniform(3.0, 8.0), &device);
        let warmup = if px > 200 { 1 } else { 2 };
        median_ms(warmup, runs, || {
            let current = net.take().expect("network");
            // The loss is read back inside, as `lise train` does.
            let (_, grads) = step_gradients(&current, x.clone(), y.clone(), LossKind::Mape, replicas);
            // flex computes eagerly: the step is done when `step` returns;
            // a GPU queues it, and the next step's loss read waits for it.
            net = Some(optim.step(1e-4, current, grads));
        })
    } else {
        let device = base.clone();
        device.seed(1);
        let net = cfg.init(&device).valid().with_output_bias(5.0);
        let net = if unfused { net } else { net.fold_for_inference() };
        let x = Tensor::<4>::random([batch, 1, px, px], Distribution::Uniform(-1.0, 1.0), &device);
        median_ms(3, runs, || {
            let _ = net.forward(x.clone()).into_data();
        })
    }
}

// ---------------------------------------------------------------------------
// Layers on their own (`--layers`): every convolution, batch norm, ReLU6 and
// residual sum of one training step, each timed forward (training mode) and
// forward + backward of its output's sum (convolutions also with the weight's
// gradient alone). Repeated shapes are timed once and counted.

#[derive(Clone, Debug, PartialEq)]
enum Op {
    Conv { kind: &'static str, cin: usize, cout: usize, k: usize, stride: usize, groups: usize, h: usize },
    Norm { c: usize, h: usize },
    Relu6 { c: usize, h: usize },
    Add { c: usize, h: usize },
}

impl Op {
    fn kind(&self) -> &'static str {
        match self {
            Op::Conv { kind, .. } => kind,
            Op::Norm { .. } => "batch-norm",
            Op::Relu6 { .. } => "relu6",
            Op::Add { .. } => "residual-add",
        }
    }

    fn shape(&self) -> String {
        match self {
            Op::Conv { cin, cout, k, stride, h, .. } => format!("{cin}->{cout} k{k} s{stride} at {h}x{h}"),
            Op::Norm { c, h } | Op::Relu6 { c, h } | Op::Add { c, h } => {
                format!("{c} ch at {h}x{h}")
            }
        }
    }
}

fn conv_out(h: usize, k: usize, stride: usize) -> usize {
    (h + 2 * (k / 2) - k) / stride + 1
}

/// The network's layers in order at input side `px` (width 1).
fn layers(px: usize) -> Vec<Op> {
    let mut ops = Vec::new();
    let unit = |ops: &mut Vec<Op>, kind, cin, cout, k, stride, groups, h, act: bool| {
        let out = conv_out(h, k, stride);
        ops.push(Op::Conv { kind, cin, cout, k, stride, groups, h });
        ops.push(Op::Norm { c: cout, h: out });
        if act {
            ops.push(Op::Relu6 { c: cout, h: out });
        }
        out
    };
    let mut c = make_divisible(32.0);
    let mut h = unit(&mut ops, "conv-stem-3x3", 1, c, 3, 2, 1, px, true);
    for (t, out_c, n, s) in STAGES {
        let out_c = make_divisible(out_c as f64);
        for repeat in 0..n {
            let stride = if repeat == 0 { s } else { 1 };
            let hidden = c * t;
            if t != 1 {
                unit(&mut ops, "conv-1x1-expand", c, hidden, 1, 1, 1, h, true);
            }
            let h_out = unit(&mut ops, "conv-dw-3x3", hidden, hidden, 3, stride, hidden, h, true);
            unit(&mut ops, "conv-1x1-project", hidden, out_c, 1, 1, 1, h_out, false);
            if stride == 1 && c == out_c {
                ops.push(Op::Add { c: out_c, h: h_out });
            }
            c = out_c;
            h = h_out;
        }
    }
    unit(&mut ops, "conv-1x1-last", c, 1280, 1, 1, 1, h, true);
    ops
}

fn input_shape(op: &Op, batch: usize) -> [usize; 4] {
    match op {
        Op::Conv { cin, h, .. } => [batch, *cin, *h, *h],
        Op::Norm { c, h } | Op::Relu6 { c, h } | Op::Add { c, h } => [batch, *c, *h, *h],
    }
}

fn conv(op: &Op, device: &Device) -> Conv2d {
    let Op::Conv { cin, cout, k, stride, groups, .. } = *op else { unreachable!() };
    let pad = k / 2;
    Conv2dConfig::new([cin, cout], [k, k])
        .with_stride([stride, stride])
        .with_groups(groups)
        .with_padding(PaddingConfig2d::Explicit(pad, pad, pad, pad))
        .with_bias(false)
        .init(device)
}

// With a GPU backend compiled in a tensor is larger than a layer's weights;
// a handful of layers, built once, are not worth boxing.
#[allow(clippy::large_enum_variant)]
enum Layer {
    Conv(Conv2d),
    Norm(BatchNorm),
    Relu6,
    Add(Tensor<4>),
}

impl Layer {
    fn new(op: &Op, batch: usize, device: &Device) -> Self {
        match op {
            Op::Conv { .. } => Layer::Conv(conv(op, device)),
            Op::Norm { c, .. } => Layer::Norm(BatchNormConfig::new(*c).init(device)),
            Op::Relu6 { .. } => Layer::Relu6,
            Op::Add { .. } => Layer::Add(
                Tensor::<4>::random(input_shape(op, batch), Distribution::Normal(0.0, 1.0), device).require_grad(),
            ),
        }
    }

    fn forward(&self, x: Tensor<4>) -> Tensor<4> {
        match self {
            Layer::Conv(c) => c.forward(x),
            Layer::Norm(n) => n.forward(x),
            Layer::Relu6 => relu6(x),
            Layer::Add(other) => x.add(other.clone()),
        }
    }
}

/// A value read back from `t`, cheaply: flex computes eagerly, so the op
/// is done when it returns; one element is read to be sure.
fn touch(t: Tensor<4>) {
    let _ = t.slice([0..1, 0..1, 0..1, 0..1]).into_data();
}

/// Median ms of forward + backward of `layer` on `x`, reading back one element
/// of the gradient of `x` (if it requires one) or else of the weight.
fn time_backward(layer: &Layer, x: &Tensor<4>, x_grad: bool, runs: usize) -> (f64, f64) {
    median_ms(3, runs, || {
        let grads = layer.forward(x.clone()).sum().backward();
        let grad = match layer {
            _ if x_grad => x.grad(&grads).expect("input grad"),
            Layer::Conv(c) => c.weight.grad(&grads).expect("weight grad"),
            _ => unreachable!("a gradient to read"),
        };
        let _ = grad.flatten::<1>(0, 3).narrow(0, 0, 1).into_data();
    })
}

fn run_layers(px: usize, batch: usize, runs: usize) {
    let mut distinct: Vec<(Op, usize)> = Vec::new();
    for op in layers(px) {
        match distinct.iter_mut().find(|(o, _)| *o == op) {
            Some((_, n)) => *n += 1,
            None => distinct.push((op, 1)),
        }
    }
    let device = Device::flex().autodiff();
    device.seed(2);
    for (op, count) in distinct {
        let layer = Layer::new(&op, batch, &device);
        // The stem's input is the data: it needs no gradient.
        let stem = matches!(op, Op::Conv { cin: 1, .. });
        let data = Tensor::<4>::random(input_shape(&op, batch), Distribution::Normal(0.0, 1.0), &device);
        let x = if stem { data.clone() } else { data.clone().require_grad() };
        let (fwd, _) = median_ms(3, runs, || touch(layer.forward(x.clone())));
        let (train, cores) = time_backward(&layer, &x, !stem, runs);
        // Convolutions: the weight's gradient alone (an input without gradient).
        let wgrad = match layer {
            Layer::Conv(_) if !stem => format!(", \"wgrad_ms\": {:.3}", time_backward(&layer, &data, false, runs).0),
            Layer::Conv(_) => format!(", \"wgrad_ms\": {train:.3}"),
            _ => String::new(),
        };
        println!(
            "{{\"case\": \"layer\", \"px\": {px}, \"batch\": {batch}, \"kind\": \"{}\", \"shape\": \"{}\", \"count\": {count}, \"fwd_ms\": {fwd:.3}, \"train_ms\": {train:.3}{wgrad}, \"cores\": {cores:.2}, \"runs\": {runs}}}",
            op.kind(),
            op.shape()
        );
        // A 1×1 convolution (stride 1) as a batched matrix product with the
        // same weight: [1, cout, cin] × [batch, cin, h·w].
        if let (Op::Conv { k: 1, .. }, Layer::Conv(c)) = (&op, &layer) {
            let as_matmul = |x: Tensor<4>| {
                let [b, ci, h, w] = x.dims();
                let [co, _, _, _] = c.weight.dims();
                c.weight.val().reshape([1, co, ci]).matmul(x.reshape([b, ci, h * w])).reshape([b, co, h, w])
            };
            // The same function and gradients as the convolution.
            let (a, b) = (as_matmul(x.clone()), layer.forward(x.clone()));
            b.clone().into_data().assert_approx_eq::<f32>(&a.clone().into_data(), Tolerance::rel_abs(1e-4, 1e-4));
            let (ga, gb) = (a.sum().backward(), b.sum().backward());
            let grad_data = |g: &burn::tensor::Gradients| {
                (x.grad(g).expect("input grad").into_data(), c.weight.grad(g).expect("weight grad").into_data())
            };
            let ((xa, wa), (xb, wb)) = (grad_data(&ga), grad_data(&gb));
            xb.assert_approx_eq::<f32>(&xa, Tolerance::rel_abs(1e-4, 1e-4));
            wb.assert_approx_eq::<f32>(&wa, Tolerance::rel_abs(1e-3, 1e-3));
            let (fwd, _) = median_ms(3, runs, || touch(as_matmul(x.clone())));
            let (train, cores) = median_ms(3, runs, || {
                let grads = as_matmul(x.clone()).sum().backward();
                let _ = x.grad(&grads).expect("input grad").flatten::<1>(0, 3).narrow(0, 0, 1).into_data();
                let _ = c.weight.grad(&grads).expect("weight grad").flatten::<1>(0, 3).narrow(0, 0, 1).into_data();
            });
            let (wgrad, _) = median_ms(3, runs, || {
                let grads = as_matmul(data.clone()).sum().backward();
                let _ = c.weight.grad(&grads).expect("weight grad").flatten::<1>(0, 3).narrow(0, 0, 1).into_data();
            });
            println!(
                "{{\"case\": \"layer-variant\", \"px\": {px}, \"batch\": {batch}, \"kind\": \"{} as matmul\", \"shape\": \"{}\", \"count\": {count}, \"fwd_ms\": {fwd:.3}, \"train_ms\": {train:.3}, \"wgrad_ms\": {wgrad:.3}, \"cores\": {cores:.2}, \"runs\": {runs}}}",
                op.kind(),
                op.shape()
            );
        }
        // A depthwise 3×3 convolution as nine shifted, per-channel scaled
        // copies of the padded input, summed (plain tensor ops only).
        if let (Op::Conv { kind: "conv-dw-3x3", stride, .. }, Layer::Conv(c)) = (&op, &layer) {
            let stride = *stride;
            let as_shifts = |x: Tensor<4>| {
                let [b, ch, h, w] = x.dims();
                let (oh, ow) = (conv_out(h, 3, stride), conv_out(w, 3, stride));
                let padded = x.pad((1, 1, 1, 1), PadMode::Constant(0.0));
                let weight = c.weight.val();
                let mut sum: Option<Tensor<4>> = None;
                for i in 0..3 {
                    for j in 0..3 {
                        let step = |o: usize, n: usize| {
                            Slice::new(o as isize, Some((o + stride * (n - 1) + 1) as isize), stride as isize)
                        };
                        let shifted =
                            padded.clone().slice([Slice::from(0..b), Slice::from(0..ch), step(i, oh), step(j, ow)]);
                        let tap = weight.clone().slice([0..ch, 0..1, i..i + 1, j..j + 1]).reshape([1, ch, 1, 1]);
                        let term = shifted.mul(tap);
                        sum = Some(match sum {
                            None => term,
                            Some(s) => s.add(term),
                        });
                    }
                }
                sum.expect("nine taps")
            };
            let (a, b) = (as_shifts(x.clone()), layer.forward(x.clone()));
            b.clone().into_data().assert_approx_eq::<f32>(&a.clone().into_data(), Tolerance::rel_abs(1e-4, 1e-4));
            let (ga, gb) = (a.sum().backward(), b.sum().backward());
            let grad_data = |g: &burn::tensor::Gradients| {
                (x.grad(g).expect("input grad").into_data(), c.weight.grad(g).expect("weight grad").into_data())
            };
            let ((xa, wa), (xb, wb)) = (grad_data(&ga), grad_data(&gb));
            xb.assert_approx_eq::<f32>(&xa, Tolerance::rel_abs(1e-4, 1e-4));
            wb.assert_approx_eq::<f32>(&wa, Tolerance::rel_abs(1e-3, 1e-3));
            let (fwd, _) = median_ms(3, runs, || touch(as_shifts(x.clone())));
            let (train, cores) = median_ms(3, runs, || {
                let grads = as_shifts(x.clone()).sum().backward();
                let _ = x.grad(&grads).expect("input grad").flatten::<1>(0, 3).narrow(0, 0, 1).into_data();
                let _ = c.weight.grad(&grads).expect("weight grad").flatten::<1>(0, 3).narrow(0, 0, 1).into_data();
            });
            let (wgrad, _) = median_ms(3, runs, || {
                let grads = as_shifts(data.clone()).sum().backward();
                let _ = c.weight.grad(&grads).expect("weight grad").flatten::<1>(0, 3).narrow(0, 0, 1).into_data();
            });
            println!(
                "{{\"case\": \"layer-variant\", \"px\": {px}, \"batch\": {batch}, \"kind\": \"conv-dw-3x3 as 9 shifted products\", \"shape\": \"{}\", \"count\": {count}, \"fwd_ms\": {fwd:.3}, \"train_ms\": {train:.3}, \"wgrad_ms\": {wgrad:.3}, \"cores\": {cores:.2}, \"runs\": {runs}}}",
                op.shape()
            );
        }
        // Batch norm (training mode) written out with reductions over the
        // last axes first, so that no transposed copy of the input is made.
        if let Layer::Norm(n) = &layer {
            let [_, ch, _, _] = x.dims();
            let as_reductions = |x: Tensor<4>| {
                let mean = x.clone().mean_dim(3).mean_dim(2).mean_dim(0);
                let centered = x.sub(mean);
                let var = centered.clone().mul(centered.clone()).mean_dim(3).mean_dim(2).mean_dim(0);
                let scale = var.add_scalar(n.epsilon).sqrt().recip().mul(n.gamma.val().reshape([1, ch, 1, 1]));
                centered.mul(scale).add(n.beta.val().reshape([1, ch, 1, 1]))
            };
            let (a, b) = (as_reductions(x.clone()), layer.forward(x.clone()));
            b.clone().into_data().assert_approx_eq::<f32>(&a.clone().into_data(), Tolerance::rel_abs(1e-3, 1e-3));
            let (ga, gb) = (a.sum().backward(), b.sum().backward());
            x.grad(&gb)
                .expect("input grad")
                .into_data()
                .assert_approx_eq::<f32>(&x.grad(&ga).expect("input grad").into_data(), Tolerance::rel_abs(1e-3, 1e-3));
            let (fwd, _) = median_ms(3, runs, || touch(as_reductions(x.clone())));
            let (train, cores) = median_ms(3, runs, || {
                let grads = as_reductions(x.clone()).sum().backward();
                let _ = x.grad(&grads).expect("input grad").flatten::<1>(0, 3).narrow(0, 0, 1).into_data();
            });
            println!(
                "{{\"case\": \"layer-variant\", \"px\": {px}, \"batch\": {batch}, \"kind\": \"batch-norm as tensor ops, last axes reduced first\", \"shape\": \"{}\", \"count\": {count}, \"fwd_ms\": {fwd:.3}, \"train_ms\": {train:.3}, \"cores\": {cores:.2}, \"runs\": {runs}}}",
                op.shape()
            );
        }
        // ReLU6 written as relu(x) − relu(x − 6): the same function, through
        // flex's own relu kernels instead of clamp (compare + mask_fill under autodiff).
        if let Op::Relu6 { .. } = op {
            let via_relu = |x: Tensor<4>| relu(x.clone()).sub(relu(x.sub_scalar(6.0)));
            let (fwd, _) = median_ms(3, runs, || touch(via_relu(x.clone())));
            let (train, cores) = median_ms(3, runs, || {
                let grads = via_relu(x.clone()).sum().backward();
                let _ = x.grad(&grads).expect("input grad").flatten::<1>(0, 3).narrow(0, 0, 1).into_data();
            });
            // Inference (no autodiff), where flex has a native clamp: both forms.
            let plain = Tensor::<4>::random(input_shape(&op, batch), Distribution::Normal(0.0, 3.0), &Device::flex());
            let (infer_clamp, _) = median_ms(3, runs, || touch(relu6(plain.clone())));
            let (infer_relu, _) = median_ms(3, runs, || touch(via_relu(plain.clone())));
            println!(
                "{{\"case\": \"layer-variant\", \"px\": {px}, \"batch\": {batch}, \"kind\": \"relu6 as relu(x) - relu(x - 6)\", \"shape\": \"{}\", \"count\": {count}, \"fwd_ms\": {fwd:.3}, \"train_ms\": {train:.3}, \"infer_clamp_ms\": {infer_clamp:.3}, \"infer_ms\": {infer_relu:.3}, \"cores\": {cores:.2}, \"runs\": {runs}}}",
                op.shape()
            );
        }
    }
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let quick = args.iter().any(|a| a == "--quick");
    let value = |flag: &str| args.iter().position(|a| a == flag).and_then(|i| args.get(i + 1)).cloned();
    if args.iter().any(|a| a == "--list") {
        CASES.iter().for_each(|(name, _, _)| println!("{name}"));
        return;
    }
    if args.iter().any(|a| a == "--layers") {
        let px = value("--layer-px").map_or(128, |v| v.parse().expect("--layer-px"));
        let batch = value("--layer-batch").map_or(32, |v| v.parse().expect("--layer-batch"));
        run_layers(px, batch, if quick { 3 } else { 7 });
        return;
    }
    let backend: lise::model::Backend =
        value("--backend").map_or(Ok(Default::default()), |b| b.parse()).unwrap_or_else(|e| panic!("{e}"));
    let device = backend.device().unwrap_or_else(|e| panic!("{e}"));
    let runs_of = |name: &str| -> (usize, usize) {
        CASES.iter().find(|(n, _, _)| *n == name).map_or((10, 2), |&(_, runs, quick_runs)| (runs, quick_runs))
    };
    let cases: Vec<String> = match value("--cases") {
        Some(v) => v.split(',').map(str::to_string).collect(),
        None => CASES.iter().map(|c| c.0.to_string()).collect(),
    };
    for name in &cases {
        assert!(parse(name).is_some(), "unknown case {name}: see the module doc for the pattern");
    }
    for name in &cases {
        let (runs, quick_runs) = runs_of(name);
        let runs = if quick { quick_runs } else { runs };
        let (ms, cores) = run_case(name, runs, &device);
        println!(
            "{{\"case\": \"{name}\", \"backend\": \"{backend}\", \"ms\": {ms:.2}, \"runs\": {runs}, \"cores\": {cores:.2}}}"
        );
    }
}
