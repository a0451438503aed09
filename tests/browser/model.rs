//! The model file and the network in wasm32, in headless Chromium: the same
//! bytes the native binary writes load here, are checked the same way, and
//! run on Burn's CPU backend.
//!
//! `CHROMEDRIVER=/usr/bin/chromedriver cargo test --target wasm32-unknown-unknown --test browser model`

use burn::module::Module;
use burn::tensor::{Device, Tensor};
use lise::model::ScaleNetConfig;
use lise::model_file::{self, ModelFileError, ModelMeta};
use wasm_bindgen_test::*;

fn tiny_meta() -> ModelMeta {
    let network = ScaleNetConfig::new().with_width(0.35).with_input_px(64).with_head_width(16);
    ModelMeta::new(network, 200.0, [2.0, 10.0], "wasm test")
}

#[wasm_bindgen_test]
fn a_model_file_round_trips_and_runs_in_the_browser() {
    let device = Device::flex();
    let meta = tiny_meta();
    let net = meta.network.init(&device).with_scale_head(meta.head).with_output_bias(4.0);
    let bytes = model_file::to_bytes(&net, &meta).unwrap();
    let loaded = model_file::from_bytes(&bytes, "tiny.lise", &device).unwrap();
    assert_eq!(loaded.meta, meta);
    let x = Tensor::<4>::zeros([2, 1, 64, 64], &device);
    let got: Vec<f32> = loaded.net.forward(x.clone()).into_data().try_to_vec().unwrap();
    let want: Vec<f32> = net.valid().forward(x).into_data().try_to_vec().unwrap();
    for (g, w) in got.iter().zip(&want) {
        assert!((g - w).abs() <= 1e-4 * w.abs().max(1.0), "{got:?} vs {want:?}");
    }
}

#[wasm_bindgen_test]
fn damaged_and_foreign_files_are_refused_in_the_browser() {
    let device = Device::flex();
    let meta = tiny_meta();
    let bytes = model_file::to_bytes(&meta.network.init(&device), &meta).unwrap();
    let err = model_file::from_bytes(&bytes[..bytes.len() / 2], "cut.lise", &device).unwrap_err();
    assert!(err.to_string().starts_with("cut.lise: "), "{err}");
    let err = model_file::from_bytes(b"GIF89a", "a.gif", &device).unwrap_err();
    assert!(matches!(err, ModelFileError::NotAModel { .. }), "{err}");
}
