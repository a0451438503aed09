//! Patch labels against the synthetic ground truth: on photos taken at a
//! tilt, the local scale that `lise patches` reads off the detected
//! marker's perspective must match the surface's true scale where each
//! patch lies, and be much closer to it than the photo's one scale.

use crate::common::{lise, ok};
use lise::geometry::{Homography, Point};
use std::path::Path;

fn json(path: &Path) -> serde_json::Value {
    serde_json::from_slice(&std::fs::read(path).unwrap()).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// The true px/mm at photo pixel `p` of the ground truth's plane mm → photo
/// px homography: one over the root of the area the photo → plane map
/// gives a pixel, by central differences.
fn true_scale_at(plane_to_photo: &Homography, p: Point) -> f64 {
    let to_plane = plane_to_photo.inverse().unwrap();
    let d = 0.01;
    let dx = to_plane.apply(Point::new(p.x + d, p.y)).sub(to_plane.apply(Point::new(p.x - d, p.y))).scale(0.5 / d);
    let dy = to_plane.apply(Point::new(p.x, p.y + d)).sub(to_plane.apply(Point::new(p.x, p.y - d))).scale(0.5 / d);
    1.0 / dx.cross(dy).abs().sqrt()
}

/// Mean absolute % error of the local and the photo labels of every patch in
/// the manifest, against the truth.
fn label_errors(dir: &Path, manifest: &serde_json::Value) -> (f64, f64, usize) {
    let (mut local, mut photo, mut n) = (0.0, 0.0, 0);
    for patch in manifest["patches"].as_array().unwrap() {
        let truth = json(&dir.join(patch["photo"].as_str().unwrap().replace(".jpg", ".json")));
        let h: Vec<f64> = truth["homography"].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect();
        let centre = Point::new(patch["centre"]["x"].as_f64().unwrap(), patch["centre"]["y"].as_f64().unwrap());
        let t = true_scale_at(&Homography(h.try_into().unwrap()), centre);
        let pct = |v: &serde_json::Value| (v.as_f64().unwrap() - t).abs() / t * 100.0;
        local += pct(&patch["local_px_per_mm"]);
        photo += pct(&patch["photo_px_per_mm"]);
        n += 1;
    }
    (local / n as f64, photo / n as f64, n)
}

#[test]
fn patches_of_tilted_photos_carry_the_surfaces_true_local_scale() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let survey = d.join("survey");
    ok(
        lise(&[
            "synth",
            survey.to_str().unwrap(),
            "--scenes",
            "5",
            "--images-per-scene",
            "3",
            "--size",
            "1600x1200",
            "--px-per-mm",
            "2:6",
            "--marker-mm",
            "50",
            "--texture",
            "concrete",
            "--tilt-deg",
            "15:25",
            "--seed",
            "31",
        ]),
        "synth",
    );
    let labels = d.join("labels.csv");
    ok(
        lise(&[
            "label",
            survey.to_str().unwrap(),
            "--marker-mm",
            "50",
            "-d",
            "ARUCO_ORIGINAL",
            "--out",
            labels.to_str().unwrap(),
        ]),
        "label",
    );
    let labels = labels.to_str().unwrap();
    fn patch_args<'a>(labels: &'a str, out: &'a str) -> Vec<&'a str> {
        vec![
            "patches",
            "--labels",
            labels,
            "--out",
            out,
            "--out-px",
            "64",
            "--patch-px",
            "200",
            "--train-per-bin",
            "30",
            "--validation-per-bin",
            "10",
            "--test-per-photo",
            "10",
            // The labels are under test, not the balance: the bins that
            // gave the patch count below.
            "--bin-spacing",
            "linear",
            "--manifest-only",
        ]
    }

    let local_dir = d.join("local");
    ok(lise(&patch_args(labels, local_dir.to_str().unwrap())), "patches");
    let manifest = json(&local_dir.join("manifest.json"));
    assert_eq!(manifest["config"]["patch_label"], "local");
    let (local_err, photo_err, n) = label_errors(d, &manifest);
    assert!(n >= 200, "{n} patches");
    eprintln!("{n} patches: local labels {local_err:.3} % off the truth, photo labels {photo_err:.3} %");
    assert!(local_err < 1.0, "local labels {local_err:.2} % off the truth over {n} patches");
    assert!(photo_err > 4.0 * local_err && photo_err > 3.0, "photo labels {photo_err:.2} % vs local {local_err:.2} %");
    for p in manifest["patches"].as_array().unwrap() {
        let want = p["local_px_per_mm"].as_f64().unwrap() / p["zoom"].as_f64().unwrap();
        assert!((p["label_px_per_mm"].as_f64().unwrap() - want).abs() < 1e-9 * want);
    }

    let photo_dir = d.join("photo");
    let mut args = patch_args(labels, photo_dir.to_str().unwrap());
    args.push("--photo-labels");
    ok(lise(&args), "patches --photo-labels");
    let manifest = json(&photo_dir.join("manifest.json"));
    assert_eq!(manifest["config"]["patch_label"], "photo");
    for p in manifest["patches"].as_array().unwrap() {
        assert!(p.get("local_px_per_mm").is_none());
        let want = p["photo_px_per_mm"].as_f64().unwrap() / p["zoom"].as_f64().unwrap();
        assert!((p["label_px_per_mm"].as_f64().unwrap() - want).abs() < 1e-9 * want);
    }
}
