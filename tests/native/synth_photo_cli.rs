//! `lise synth --texture-image` end to end: a survey on a small generated
//! photo that `lise label` labels, a marker-free survey of the photo's other
//! part, and a file that is no photo refused with its name.

use crate::common::lise;
use image::{GrayImage, Luma};
use std::path::Path;

/// A 512 × 320 "surface": blotches of a few sizes from an integer hash, so it
/// has texture at several scales and no two spots alike.
fn write_surface_photo(path: &Path) {
    let hash = |x: u32, y: u32, size: u32| {
        let h = (x / size).wrapping_mul(0x9E37_79B1)
            ^ (y / size).wrapping_mul(0x85EB_CA77)
            ^ size.wrapping_mul(0xC2B2_AE3D);
        (h ^ (h >> 15)).wrapping_mul(0x2C1B_3C6D) >> 24
    };
    let photo = GrayImage::from_fn(512, 320, |x, y| {
        let sum: u32 = [3, 7, 17].iter().map(|&s| hash(x, y, s)).sum();
        Luma([(sum / 3) as u8])
    });
    photo.save(path).unwrap();
}

fn synth(out: &Path, extra: &[&str]) -> std::process::Output {
    let mut args = vec![
        "synth",
        out.to_str().unwrap(),
        "--size",
        "800x600",
        "--px-per-mm",
        "1:2",
        "--tilt-deg",
        "0:15",
        "--scenes",
        "1",
        "--images-per-scene",
        "2",
    ];
    args.extend_from_slice(extra);
    lise(&args)
}

fn truth(image: &Path) -> serde_json::Value {
    serde_json::from_slice(&std::fs::read(image.with_extension("json")).unwrap()).unwrap()
}

#[test]
fn a_photo_survey_is_labelled_and_its_test_part_is_another_region() {
    let dir = tempfile::tempdir().unwrap();
    let photo = dir.path().join("surface.png");
    write_surface_photo(&photo);
    let photo = photo.to_str().unwrap();

    let train = dir.path().join("train");
    let run = synth(&train, &["--texture-image", photo, "--texture-part", "train", "--seed", "2"]);
    assert!(run.status.success(), "synth failed: {}", String::from_utf8_lossy(&run.stderr));
    let csv_path = dir.path().join("labels.csv");
    let run = lise(&["label", train.to_str().unwrap(), "--marker-mm", "94", "--out", csv_path.to_str().unwrap()]);
    let stdout = String::from_utf8_lossy(&run.stdout);
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    assert!(stdout.contains("2 photos in 1 scenes: 2 labelled"), "{stdout}");
    let first = truth(&train.join("scene_000/img_000.jpg"));
    assert_eq!(first["texture"], "photo");
    assert_eq!(first["photo"]["columns"], serde_json::json!([0, 358]));

    let test = dir.path().join("test");
    let run = synth(&test, &["--texture-image", photo, "--texture-part", "test", "--markers", "0", "--seed", "3"]);
    assert!(run.status.success(), "synth failed: {}", String::from_utf8_lossy(&run.stderr));
    let other = truth(&test.join("scene_000/img_001.jpg"));
    assert_eq!(other["photo"]["columns"], serde_json::json!([358, 512]));
    assert_eq!(other["px_per_mm_source"], "centre");
    assert_eq!(other["photo"]["px_per_mm"], first["photo"]["px_per_mm"], "one default resolution for both parts");
}

#[test]
fn a_file_that_is_no_photo_is_refused_by_name() {
    let dir = tempfile::tempdir().unwrap();
    let notes = dir.path().join("notes.jpg");
    std::fs::write(&notes, "field notes, not a photo").unwrap();
    let run = synth(&dir.path().join("out"), &["--texture-image", notes.to_str().unwrap()]);
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(!run.status.success());
    assert!(stderr.contains("notes.jpg") && stderr.contains("not an image"), "{stderr}");
}
