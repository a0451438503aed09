//! The CPU fallback in headless Chromium: when the page has no usable
//! WebGPU, the engine runs on the CPU and says why. Two ways WebGPU goes
//! missing on real phones are staged here by hiding what the browser
//! offers: an adapter request that finds nothing, and no `navigator.gpu` at
//! all. (A file of its own: the page's WebGPU stays hidden afterwards.)
//!
//! `CHROMEDRIVER=/usr/bin/chromedriver cargo test --target wasm32-unknown-unknown --test wasm_fallback`

#![cfg(target_arch = "wasm32")]

use burn::module::Module;
use burn::tensor::Device;
use lise::estimate::EstimateOptions;
use lise::inference::{BackendName, Engine, Prefer, estimate};
use lise::model::ScaleNetConfig;
use lise::model_file::{LoadedModel, ModelMeta};
use std::ops::ControlFlow;
use wasm_bindgen::{JsCast, JsValue};
use wasm_bindgen_test::*;

wasm_bindgen_test_configure!(run_in_browser);

fn tiny_model() -> LoadedModel {
    let network = ScaleNetConfig::new().with_width(0.25).with_input_px(32).with_head_width(8);
    let meta = ModelMeta::new(network.clone(), 100.0, [2.0, 10.0], "wasm fallback test");
    let net = network.init(&Device::flex()).with_output_bias(4.0).valid().fold_for_inference();
    LoadedModel { net, meta, integrity: lise::model_file::Integrity::Verified }
}

fn navigator() -> JsValue {
    js_sys::Reflect::get(&js_sys::global(), &"navigator".into()).unwrap()
}

/// Shadows `target[name]` with `value` (an own property over the
/// prototype's getter, as a browser without the feature would have).
fn shadow(target: &JsValue, name: &str, value: &JsValue) {
    let descriptor = js_sys::Object::new();
    js_sys::Reflect::set(&descriptor, &"value".into(), value).unwrap();
    js_sys::Reflect::set(&descriptor, &"configurable".into(), &true.into()).unwrap();
    let target: &js_sys::Object = target.unchecked_ref();
    js_sys::Object::define_property(target, &name.into(), &descriptor);
}

#[wasm_bindgen_test]
async fn without_webgpu_the_cpu_runs_and_says_why() {
    let photo = image::GrayImage::from_fn(500, 400, |x, y| image::Luma([((x * 7 + y * 3) % 256) as u8]));
    let options = EstimateOptions { patches: 10, ..Default::default() };

    // WebGPU is offered, but no adapter is found.
    let gpu = js_sys::Reflect::get(&navigator(), &"gpu".into()).unwrap();
    assert!(!gpu.is_undefined(), "this test needs a browser that offers WebGPU (see webdriver.json)");
    let no_adapter = js_sys::Function::new_no_args("return Promise.resolve(null);");
    shadow(&gpu, "requestAdapter", &no_adapter);
    let mut engine = Engine::start(tiny_model(), Prefer::Gpu).await;
    assert_eq!(engine.backend(), BackendName::Cpu);
    let why = engine.fallback().unwrap().to_owned();
    assert!(why.starts_with("WebGPU could not start"), "{why}");
    let got = estimate(&photo, &[], &[], &mut engine, &options, |_| ControlFlow::Continue(())).await.unwrap();
    assert_eq!(
        (got.backend, got.fallback.as_deref(), got.estimate.patches),
        (BackendName::Cpu, Some(why.as_str()), 10)
    );

    // No WebGPU at all.
    shadow(&navigator(), "gpu", &JsValue::UNDEFINED);
    let mut engine = Engine::start(tiny_model(), Prefer::Gpu).await;
    assert_eq!(engine.backend(), BackendName::Cpu);
    assert_eq!(engine.fallback(), Some("this browser offers no WebGPU (navigator.gpu is missing)"));
    let got = estimate(&photo, &[], &[], &mut engine, &options, |_| ControlFlow::Continue(())).await.unwrap();
    assert_eq!(got.backend, BackendName::Cpu);
    assert!(got.estimate.px_per_mm > 0.0);
}
