//! The reference the browser tests compare with: what native `lise
//! estimate --json` says of a committed synthetic photo with the bundled
//! demo model. `tests/browser/estimate.rs` asks the same of the CPU and the
//! WebGPU paths in headless Chromium; this test keeps the committed answer
//! honest, so the two sides cannot drift apart unnoticed.
//!
//! After changing the model, the sampler or the network, rewrite both files:
//! `LISE_WRITE_FIXTURE=1 cargo test --test native estimate_fixture`.

use std::path::Path;
use std::process::Command;

const DIR: &str = "tests/fixtures/estimate";
const PHOTO: &str = "tests/fixtures/estimate/photo.png";
const EXPECTED: &str = "tests/fixtures/estimate/expected.json";
const MODEL: &str = "static/models/demo.lise";

fn lise(args: &[&str]) -> String {
    let out =
        Command::new(env!("CARGO_BIN_EXE_lise")).current_dir(env!("CARGO_MANIFEST_DIR")).args(args).output().unwrap();
    assert!(out.status.success(), "lise {args:?}: {}", String::from_utf8_lossy(&out.stderr));
    String::from_utf8(out.stdout).unwrap()
}

/// One synthetic photo (a marker on textured concrete, 4 px/mm), stored as
/// an 8-bit grayscale PNG so that every platform decodes the same levels.
fn write_photo() {
    let dir = tempfile::tempdir().unwrap();
    let survey = dir.path().join("s");
    lise(&[
        "synth",
        survey.to_str().unwrap(),
        "--seed",
        "4242",
        "--scenes",
        "1",
        "--images-per-scene",
        "1",
        "--size",
        "960x720",
        "--px-per-mm",
        "4",
        "--marker-mm",
        "40",
        "--texture",
        "concrete",
        "--format",
        "png",
    ]);
    let png = survey.join("scene_000/img_000.png");
    let gray = lise::photo::decode_gray(&std::fs::read(&png).unwrap()).unwrap();
    std::fs::create_dir_all(Path::new(env!("CARGO_MANIFEST_DIR")).join(DIR)).unwrap();
    gray.save(Path::new(env!("CARGO_MANIFEST_DIR")).join(PHOTO)).unwrap();
}

fn native_estimate() -> serde_json::Value {
    let line = lise(&["estimate", "--json", "--model", MODEL, PHOTO]);
    serde_json::from_str(line.trim()).unwrap()
}

#[test]
fn native_lise_estimate_gives_the_committed_reference() {
    let expected_path = Path::new(env!("CARGO_MANIFEST_DIR")).join(EXPECTED);
    if std::env::var_os("LISE_WRITE_FIXTURE").is_some() {
        write_photo();
        let value = native_estimate();
        std::fs::write(&expected_path, format!("{value}\n")).unwrap();
    }
    let expected: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&expected_path).unwrap()).unwrap();
    let got = native_estimate();
    assert_eq!(got["image"], PHOTO);
    assert_eq!(got["patches"], expected["patches"]);
    for field in ["px_per_mm", "mean", "p25", "p75"] {
        let (g, w) = (got[field].as_f64().unwrap(), expected[field].as_f64().unwrap());
        assert!((g / w - 1.0).abs() < 1e-6, "{field}: {g} now, {w} committed (rewrite: LISE_WRITE_FIXTURE=1)");
    }
    // A whole estimate (the default 50 patches), so that the browser tests
    // compare every patch's path, not a shortcut. It claims no accuracy: the
    // photo's truth is 4 px/mm, and how near the demo model comes is the
    // accuracy benchmarks' business (docs/accuracy.md), not this test's.
    assert_eq!(expected["patches"], 50);
}
