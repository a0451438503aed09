//! The bundled demo model on photos it has never seen: a synthetic survey
//! of three structures whose mixes it never saw (those the previous demo
//! model was made for; it was trained on a mix per scene of other seeds),
//! estimated through the same path as `lise estimate` (decode, markers
//! excluded, ~50 patches, median). It must beat a constant guess by a clear
//! margin (a quarter of its error).

use lise::estimate::{EstimateOptions, estimate};
use lise::marker::{DetectorConfig, detect};
use lise::model::NetPredictor;
use lise::model_file;
use lise::model_file::Integrity::Verified;
use std::path::Path;
use std::process::Command;

const DEMO: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/static/models/demo.lise");
/// Structures the demo model never saw (`scripts/make-demo-model.sh` scores it on them too).
const DEMO_STRUCTURES: &str = "2027";

#[test]
fn the_demo_model_loads_and_says_what_it_is() {
    let bytes = std::fs::read(DEMO).unwrap();
    assert!(bytes.len() <= 8 * 1024 * 1024, "{} bytes", bytes.len());
    let meta = model_file::read_meta(&bytes, DEMO).unwrap();
    assert!(meta.trained_on.contains("synthetic"), "{}", meta.trained_on);
    assert!(meta.validation_mape.is_some() && meta.test_error.is_some());
    assert!(meta.half_precision);
    // The bundled file carries its weights' checksum (LISE_WRITE_FIXTURES=1
    // gives a file from before checksums its own, keeping every weight).
    if std::env::var_os("LISE_WRITE_FIXTURES").is_some() && model_file::verify(&bytes, DEMO).unwrap().1 != Verified {
        std::fs::write(DEMO, model_file::replace_meta(&bytes, DEMO, &meta).unwrap()).unwrap();
    }
    let (meta, integrity) = model_file::verify(&std::fs::read(DEMO).unwrap(), DEMO).unwrap();
    assert_eq!((integrity, meta.format_version), (Verified, model_file::FORMAT_VERSION));
}

#[test]
fn the_demo_model_beats_a_constant_on_unseen_photos() {
    let dir = tempfile::tempdir().unwrap();
    let survey = dir.path().join("survey");
    let out = Command::new(env!("CARGO_BIN_EXE_lise"))
        .args(["synth", survey.to_str().unwrap(), "--seed", "777", "--scenes", "8", "--images-per-scene", "2"])
        .args(["--size", "2000x1500", "--px-per-mm", "2:10", "--marker-mm", "50", "--texture", "mixed"])
        .args(["--structures", "3", "--structure-seed", DEMO_STRUCTURES])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));

    let device = burn::tensor::Device::flex();
    let model = model_file::read(Path::new(DEMO), &device).unwrap();
    let options = EstimateOptions { patch: model.meta.patch_spec(), ..EstimateOptions::default() };
    let mut predictor = NetPredictor::new(&model.net, model.meta.network.input_px as u32, device);
    // The constant a model without skill would give: the middle of its range.
    let [lo, hi] = model.meta.scale_range;
    let constant = (lo * hi).sqrt();
    let (mut model_err, mut constant_err) = (Vec::new(), Vec::new());
    for scene in std::fs::read_dir(&survey).unwrap().map(|e| e.unwrap().path()).filter(|p| p.is_dir()) {
        for photo in std::fs::read_dir(&scene).unwrap().map(|e| e.unwrap().path()) {
            if photo.extension().is_none_or(|e| e != "jpg") {
                continue;
            }
            let truth: serde_json::Value =
                serde_json::from_slice(&std::fs::read(photo.with_extension("json")).unwrap()).unwrap();
            let truth = truth["px_per_mm"].as_f64().unwrap();
            let img = lise::photo::decode_gray(&std::fs::read(&photo).unwrap()).unwrap();
            let markers = detect(&img, &DetectorConfig::default());
            let e = estimate(&img, &[], &markers, &options, &mut predictor).unwrap();
            model_err.push((e.px_per_mm / truth - 1.0).abs() * 100.0);
            constant_err.push((constant / truth - 1.0).abs() * 100.0);
        }
    }
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    let (m, c) = (mean(&model_err), mean(&constant_err));
    eprintln!("demo model: {m:.1} % mean abs error over {} photos; constant {c:.1} %", model_err.len());
    assert_eq!(model_err.len(), 16);
    assert!(m < 0.75 * c, "model {m:.1} % vs constant {c:.1} %: {model_err:?}");
}
