//! The browser benchmark's Burn half (not a test: `scripts/bench-browser.sh`
//! runs it and puts its figures beside ONNX Runtime Web's in
//! BENCHMARKS.md). For each network shape, on Burn's CPU backend in wasm and
//! on the page's WebGPU: one patch (batch 1), a batch of 16, the 50 patches
//! of a photo in batches of 16, and the whole estimate of a photo
//! (sampling, cutting, the network, the median). Each figure is the median
//! of its runs after a warm-up; one `BENCH {json}` line per figure on the
//! console.
//!
//! `CHROMEDRIVER=/usr/bin/chromedriver cargo test --target wasm32-unknown-unknown --bench wasm_bench -- --nocapture`

#![cfg(target_arch = "wasm32")]

use burn::module::Module;
use burn::tensor::Device;
use lise::estimate::EstimateOptions;
use lise::inference::{Engine, Prefer, estimate, now_ms};
use lise::model::ScaleNetConfig;
use lise::model_file::{LoadedModel, ModelMeta};
use std::ops::ControlFlow;
use wasm_bindgen_test::*;

wasm_bindgen_test_configure!(run_in_browser);

/// (width, input px, patch px in the photo): the demo model's shape and the
/// thesis's.
const SHAPES: [(f64, usize, f64); 2] = [(0.35, 128, 310.0), (1.0, 299, 850.0)];

fn model(width: f64, input_px: usize, patch_px: f64) -> LoadedModel {
    let network = ScaleNetConfig::new().with_width(width).with_input_px(input_px);
    let meta = ModelMeta::new(network.clone(), patch_px, [2.0, 10.0], "benchmark (random weights)");
    let net = network.init(&Device::flex()).with_output_bias(4.0).valid().fold_for_inference();
    LoadedModel { net, meta, integrity: lise::model_file::Integrity::Verified }
}

fn inputs(n: usize, px: usize) -> Vec<Vec<f32>> {
    // A fixed pseudo-random pattern in [-1, 1].
    let mut state = 0x2545_f491_u32;
    (0..n)
        .map(|_| {
            (0..px * px)
                .map(|_| {
                    state ^= state << 13;
                    state ^= state >> 17;
                    state ^= state << 5;
                    (state as f32 / u32::MAX as f32) * 2.0 - 1.0
                })
                .collect()
        })
        .collect()
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn report(backend: &str, width: f64, px: usize, case: &str, ms: f64, runs: usize) {
    let line =
        serde_json::json!({"backend": backend, "width": width, "input_px": px, "case": case, "ms": ms, "runs": runs});
    web_sys::console::log_1(&format!("BENCH {line}").into());
}

/// The median time of `runs` passes over `batches`, after a warm-up of at
/// least `warm_up.0` passes lasting at least `warm_up.1` ms: shaders
/// compiled, memory pools grown for these shapes, and V8 done recompiling
/// the hot wasm functions optimised (on 2 cores that work would otherwise
/// land in the first timed runs). ONNX Runtime's half warms batch 1 up in
/// the same way (10 runs, 3 s).
async fn time_batches(engine: &mut Engine, batches: &[Vec<Vec<f32>>], runs: usize, warm_up: (usize, f64)) -> f64 {
    let start = now_ms();
    let mut passes = 0;
    while passes < warm_up.0.max(1) || now_ms() - start < warm_up.1 {
        for b in batches {
            engine.predict(b).await.unwrap();
        }
        passes += 1;
    }
    let mut times = Vec::new();
    for _ in 0..runs {
        let t0 = now_ms();
        for b in batches {
            engine.predict(b).await.unwrap();
        }
        times.push(now_ms() - t0);
    }
    median(times)
}

async fn bench_backend(prefer: Prefer) {
    for (width, px, patch_px) in SHAPES {
        let mut engine = Engine::start(model(width, px, patch_px), prefer).await;
        let backend = engine.backend().to_string();
        if let Some(why) = engine.fallback() {
            web_sys::console::log_1(&format!("BENCH-NOTE {backend}: {why}").into());
        }
        // SwiftShader's WebGPU takes about a second a patch at 128 px: it gets
        // one run per case, and the thesis's shape only the batch cases.
        let emulated = backend == "webgpu";
        let runs = match (emulated, px > 200) {
            (true, _) => 1,
            (false, true) => 5,
            (false, false) => 15,
        };
        let one = vec![inputs(1, px)];
        let warm_up = if emulated { (1, 0.0) } else { (10, 3000.0) };
        report(&backend, width, px, "patch-b1", time_batches(&mut engine, &one, runs, warm_up).await, runs);
        let sixteen = vec![inputs(16, px)];
        report(
            &backend,
            width,
            px,
            "batch-b16",
            time_batches(&mut engine, &sixteen, runs.min(5), (1, 0.0)).await,
            runs.min(5),
        );
        if emulated && px > 200 {
            continue;
        }
        let photo = vec![inputs(16, px), inputs(16, px), inputs(16, px), inputs(2, px)];
        let photo_runs = if emulated { 1 } else { 3 };
        report(
            &backend,
            width,
            px,
            "photo-50-net",
            time_batches(&mut engine, &photo, photo_runs, (1, 0.0)).await,
            photo_runs,
        );

        // The whole estimate on a photo-sized image (sampling and cutting too).
        let image =
            image::GrayImage::from_fn(2400, 1800, |x, y| image::Luma([((x * 31 + y * 17 + x * y) % 253) as u8]));
        let options = EstimateOptions::default();
        let mut times = Vec::new();
        for _ in 0..photo_runs {
            let e = estimate(&image, &[], &[], &mut engine, &options, |_| ControlFlow::Continue(())).await.unwrap();
            assert_eq!(e.estimate.patches, 50);
            times.push(e.ms);
        }
        report(&backend, width, px, "photo-50-estimate", median(times), photo_runs);
    }
}

#[wasm_bindgen_test]
async fn bench_cpu() {
    bench_backend(Prefer::Cpu).await;
}

#[wasm_bindgen_test]
async fn bench_webgpu() {
    bench_backend(Prefer::Gpu).await;
}
