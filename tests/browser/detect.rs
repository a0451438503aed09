//! The marker detector compiled to wasm32 and run in headless Chromium, on
//! synthetic scenes with exact ground truth (the same code path the web app
//! runs in its worker: JPEG bytes → `decode_gray` → `detect` → `MarkerScale`).
//!
//! `CHROMEDRIVER=/usr/bin/chromedriver cargo test --target wasm32-unknown-unknown --test browser detect`

use lise::geometry::Point;
use lise::marker::{Detection, DetectorConfig, MarkerScale, detect};
use lise::synth::{ImageFormat, MarkerSpec, SceneSpec, TextureKind, encode, render};
use wasm_bindgen_test::*;

struct Case {
    dictionary: &'static str,
    id: u32,
    side_mm: f64,
    px_per_mm: f64,
    rotation_deg: f64,
    tilt_deg: f64,
    texture: TextureKind,
}

/// Renders the case as a JPEG (as a phone would save it), decodes it as the
/// app does, detects, and checks id, corners and scale against the truth.
fn check(case: &Case, width: u32, height: u32) {
    let mut spec = SceneSpec {
        width,
        height,
        px_per_mm: case.px_per_mm,
        texture: case.texture,
        texture_seed: u64::from(case.id) + 1,
        seed: u64::from(case.id) + 2,
        markers: vec![MarkerSpec::code(
            case.dictionary,
            case.id,
            case.side_mm,
            Point::new(f64::from(width) * 0.45, f64::from(height) * 0.55),
            case.rotation_deg,
        )],
        ..SceneSpec::default()
    };
    spec.camera.tilt_deg = case.tilt_deg;
    spec.camera.tilt_axis_deg = 30.0;
    spec.effects.blur_sigma_px = 0.6;
    spec.effects.noise_sigma = 2.0;
    let rendered = render(&spec).expect("scene renders");
    let jpeg = encode(&rendered.image, ImageFormat::Jpeg, 92).expect("encodes");
    let gray = lise::photo::decode_gray(&jpeg).expect("decodes");
    assert_eq!(gray.dimensions(), (width, height));

    let found: Vec<Detection> = detect(&gray, &DetectorConfig::default());
    let truth = &rendered.truth.markers[0];
    assert_eq!(found.len(), 1, "{}: expected one marker, found {found:?}", case.dictionary);
    let d = &found[0];
    assert_eq!(d.dictionary, case.dictionary);
    assert_eq!(d.id, case.id);
    for (i, (got, want)) in d.corners.iter().zip(truth.corners.iter()).enumerate() {
        let err = got.distance(Point::new(want[0], want[1]));
        assert!(err < 1.0, "{} #{}: corner {i} off by {err:.2} px ({got:?} vs {want:?})", case.dictionary, case.id);
    }
    let got = MarkerScale::from_corners(&d.corners, case.side_mm).px_per_mm;
    let rel = (got - truth.px_per_mm).abs() / truth.px_per_mm;
    assert!(
        rel < 0.005,
        "{} #{}: px/mm {got:.4} vs truth {:.4} ({:.2} %)",
        case.dictionary,
        case.id,
        truth.px_per_mm,
        rel * 100.0
    );
}

#[wasm_bindgen_test]
fn aruco_original_marker_frontal() {
    let case = Case {
        dictionary: "ARUCO_ORIGINAL",
        id: 7,
        side_mm: 94.0,
        px_per_mm: 2.5,
        rotation_deg: 12.0,
        tilt_deg: 0.0,
        texture: TextureKind::Concrete,
    };
    check(&case, 960, 720);
}

#[wasm_bindgen_test]
fn aruco_original_marker_tilted_and_turned() {
    let case = Case {
        dictionary: "ARUCO_ORIGINAL",
        id: 512,
        side_mm: 94.0,
        px_per_mm: 1.8,
        rotation_deg: 200.0,
        tilt_deg: 18.0,
        texture: TextureKind::Asphalt,
    };
    check(&case, 960, 720);
}

#[wasm_bindgen_test]
fn small_4x4_marker_on_masonry() {
    let case = Case {
        dictionary: "4X4_1000",
        id: 33,
        side_mm: 50.0,
        px_per_mm: 1.6,
        rotation_deg: 95.0,
        tilt_deg: 8.0,
        texture: TextureKind::Masonry,
    };
    check(&case, 800, 600);
}

/// Garbage and truncated files are refused with an error, not a panic (a
/// panic in wasm would take the worker down).
#[wasm_bindgen_test]
fn bad_files_are_errors() {
    assert!(lise::photo::decode_gray(b"not an image at all").is_err());
    let png = encode(&render(&SceneSpec::default()).unwrap().image, ImageFormat::Png, 90).unwrap();
    assert!(lise::photo::decode_gray(&png[..png.len() / 2]).is_err());
    // A JPEG header followed by noise.
    let mut junk = vec![0xff, 0xd8, 0xff, 0xe0, 0x00, 0x10];
    junk.extend((0u32..4000).map(|i| (i.wrapping_mul(2_654_435_761) >> 13) as u8));
    assert!(lise::photo::decode_gray(&junk).is_err());
    assert!(lise::photo::decode_gray(&[]).is_err());
}
