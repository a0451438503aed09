//! The estimator in headless Chromium, on both backends: the bundled demo
//! model on a committed synthetic photo gives, on Burn's CPU backend in wasm
//! and on the page's WebGPU (SwiftShader here, with `--enable-unsafe-webgpu`
//! in webdriver.json), the px/mm that native `lise estimate` gives
//! (`tests/fixtures/estimate/expected.json`, kept honest by
//! `tests/native/estimate_fixture.rs`).
//!
//! `CHROMEDRIVER=/usr/bin/chromedriver cargo test --target wasm32-unknown-unknown --test browser estimate`

use burn::tensor::Device;
use lise::estimate::{EstimateError, EstimateOptions};
use lise::inference::{BackendName, Engine, Prefer, ScaleEstimate, estimate};
use lise::marker::{DetectorConfig, detect};
use lise::model_file::{self, ModelFileError};
use std::ops::ControlFlow;
use wasm_bindgen_test::*;

const MODEL: &[u8] = include_bytes!("../../static/models/demo.lise");
const PHOTO: &[u8] = include_bytes!("../fixtures/estimate/photo.png");
const EXPECTED: &str = include_str!("../fixtures/estimate/expected.json");

/// Agreement asked of the browser with native, relative.
const TOLERANCE: f64 = 1e-3;

async fn engine(prefer: Prefer) -> Engine {
    let model = model_file::from_bytes(MODEL, "demo.lise", &Device::flex()).unwrap();
    Engine::start(model, prefer).await
}

/// The fixture photo estimated as `lise estimate` does: markers detected
/// and kept clear, default options.
async fn estimate_fixture(engine: &mut Engine) -> ScaleEstimate {
    let photo = lise::photo::decode_gray(PHOTO).unwrap();
    let markers = detect(&photo, &DetectorConfig::default());
    assert_eq!(markers.len(), 1, "the fixture shows one marker");
    let mut batches = 0;
    let got = estimate(&photo, &[], &markers, engine, &EstimateOptions::default(), |_| {
        batches += 1;
        ControlFlow::Continue(())
    })
    .await
    .unwrap();
    assert_eq!(batches, 4, "50 patches in batches of 16");
    got
}

fn assert_matches_native(got: &ScaleEstimate) {
    let want: serde_json::Value = serde_json::from_str(EXPECTED).unwrap();
    assert_eq!(got.estimate.patches as u64, want["patches"].as_u64().unwrap());
    let e = &got.estimate;
    for (field, value) in [("px_per_mm", e.px_per_mm), ("mean", e.mean), ("p25", e.p25), ("p75", e.p75)] {
        let native = want[field].as_f64().unwrap();
        let rel = (value / native - 1.0).abs();
        assert!(rel <= TOLERANCE, "{field}: {value} in the browser on {}, {native} native ({rel:.2e})", got.backend);
    }
    web_sys::console::log_1(
        &format!("{}: {:.5} px/mm in {:.0} ms (native {})", got.backend, e.px_per_mm, got.ms, want["px_per_mm"]).into(),
    );
}

#[wasm_bindgen_test]
async fn the_cpu_path_gives_the_native_answer() {
    let mut engine = engine(Prefer::Cpu).await;
    let got = estimate_fixture(&mut engine).await;
    assert_eq!(got.backend, BackendName::Cpu);
    assert_eq!(got.fallback, None);
    assert_matches_native(&got);
}

#[wasm_bindgen_test]
async fn the_webgpu_path_gives_the_native_answer() {
    let mut engine = engine(Prefer::Gpu).await;
    assert_eq!(engine.backend(), BackendName::WebGpu, "WebGPU did not start: {:?}", engine.fallback());
    let got = estimate_fixture(&mut engine).await;
    assert_eq!(got.backend, BackendName::WebGpu, "fell back: {:?}", got.fallback);
    assert_matches_native(&got);
}

#[wasm_bindgen_test]
async fn the_automatic_choice_runs_the_faster_backend_and_gives_the_native_answer() {
    let mut engine = engine(Prefer::Fastest).await;
    if engine.backend() == BackendName::Cpu {
        // SwiftShader, a CPU emulation of a GPU, loses to the CPU itself.
        let why = engine.fallback().unwrap_or_default();
        assert!(why.starts_with("the CPU was faster than this WebGPU adapter"), "{why}");
    }
    let got = estimate_fixture(&mut engine).await;
    assert_matches_native(&got);
}

#[wasm_bindgen_test]
async fn a_damaged_model_file_is_refused_by_name() {
    let err = model_file::from_bytes(&MODEL[..MODEL.len() - 1000], "demo-cut.lise", &Device::flex()).unwrap_err();
    assert!(err.to_string().starts_with("demo-cut.lise: "), "{err}");
    let err = model_file::from_bytes(PHOTO, "photo.png", &Device::flex()).unwrap_err();
    assert!(matches!(err, ModelFileError::NotAModel { .. }), "{err}");
}

#[wasm_bindgen_test]
async fn a_photo_with_no_room_for_patches_is_refused_plainly() {
    let mut engine = engine(Prefer::Cpu).await;
    // Smaller than one of the demo model's 300 px patches.
    let photo = image::GrayImage::from_pixel(300, 200, image::Luma([128]));
    let err = estimate(&photo, &[], &[], &mut engine, &EstimateOptions::default(), |_| ControlFlow::Continue(()))
        .await
        .unwrap_err();
    assert!(matches!(err, EstimateError::NoRoom { placed: 0, .. }), "{err}");
    assert!(err.to_string().starts_with("no room for texture patches"), "{err}");
}
