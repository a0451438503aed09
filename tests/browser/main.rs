//! The library in headless Chromium (wasm-bindgen-test), one binary so that
//! the wasm is built and started once: marker detection, the network and
//! its kernels, the estimator on both backends and its fallback from WebGPU
//! to the CPU. The page's own tests, built without the network, are
//! `tests/wasm_app.rs`.
//!
//! `CHROMEDRIVER=/usr/bin/chromedriver cargo test --target wasm32-unknown-unknown --test browser`
#![cfg(target_arch = "wasm32")]

wasm_bindgen_test::wasm_bindgen_test_configure!(run_in_browser);

mod detect;
mod estimate;
mod fallback;
mod kernels;
mod model;
