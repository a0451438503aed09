//! The library in headless Chromium (wasm-bindgen-test), one binary so that
//! the wasm is built and started once: marker detection, the network and
//! its kernels, the estimator on both backends. The estimator's fallback
//! from WebGPU to the CPU is `tests/wasm_fallback.rs`, a page of its own,
//! since it takes WebGPU away from the page it runs in; the page's own tests,
//! built without the network, are `tests/wasm_app.rs`.
//!
//! `CHROMEDRIVER=/usr/bin/chromedriver cargo test --target wasm32-unknown-unknown --test browser`
#![cfg(target_arch = "wasm32")]

wasm_bindgen_test::wasm_bindgen_test_configure!(run_in_browser);

mod detect;
mod estimate;
mod kernels;
mod model;
