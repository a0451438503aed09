//! `lise calibrate --photos`: the quick correction of a model for one
//! structure from the inspector's marker photos, without a dataset — and
//! the same correction as calibrating on those photos' patches cut by hand.

use crate::common::{lise, ok};
use std::path::Path;

const DEMO: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/static/models/demo.lise");

/// A structure's marker photos as an inspector keeps them: four directly in
/// `site`, two in a scene folder, and one file that is no photo at all.
fn site_photos(dir: &Path) -> std::path::PathBuf {
    let synth = dir.join("synth");
    ok(
        lise(&[
            "synth",
            synth.to_str().unwrap(),
            "--scenes",
            "3",
            "--images-per-scene",
            "2",
            "--size",
            "1000x750",
            "--px-per-mm",
            "3:5",
            "--marker-mm",
            "30",
            "--texture",
            "concrete",
            "--structures",
            "1",
            "--seed",
            "47",
        ]),
        "synth",
    );
    let site = dir.join("site");
    std::fs::create_dir_all(site.join("pier-2")).unwrap();
    let mut photos: Vec<_> = walk_photos(&synth);
    photos.sort();
    assert_eq!(photos.len(), 6, "{photos:?}");
    for (i, photo) in photos.iter().enumerate() {
        let to = if i < 4 { site.join(format!("{i}.png")) } else { site.join("pier-2").join(format!("{i}.png")) };
        std::fs::copy(photo, to).unwrap();
    }
    std::fs::write(site.join("notes.jpg"), b"not a photo").unwrap();
    site
}

fn walk_photos(dir: &Path) -> Vec<std::path::PathBuf> {
    let mut out = Vec::new();
    for entry in std::fs::read_dir(dir).unwrap().map(|e| e.unwrap().path()) {
        if entry.is_dir() {
            out.extend(walk_photos(&entry));
        } else if entry.extension().is_some_and(|e| e == "png" || e == "jpg") {
            out.push(entry);
        }
    }
    out
}

fn output_scale(model: &Path) -> f64 {
    lise::model_file::read_meta(&std::fs::read(model).unwrap(), "model").unwrap().output_scale
}

#[test]
fn marker_photos_calibrate_a_model_as_their_patches_do() {
    let dir = tempfile::tempdir().unwrap();
    let site = site_photos(dir.path());
    let model = dir.path().join("site.lise");
    std::fs::copy(DEMO, &model).unwrap();
    let kept = dir.path().join("kept");
    let args = [
        "calibrate",
        "--model",
        model.to_str().unwrap(),
        "--photos",
        site.to_str().unwrap(),
        "--marker-mm",
        "30",
        "-d",
        "ARUCO_ORIGINAL",
        "--per-bin",
        "8",
        "--photo-patches",
        "12",
        "--keep",
        kept.to_str().unwrap(),
    ];
    let out = lise(&args);
    let stdout = ok(out.clone(), "calibrate --photos");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stdout.contains("6 of 7 photos in"), "{stdout}");
    assert!(stderr.contains("notes.jpg left out (unreadable)"), "the broken file is named: {stderr}");
    assert!(stdout.contains("output scale"), "{stdout}");
    let fitted = output_scale(&model);
    assert_ne!(fitted, output_scale(Path::new(DEMO)), "the output scale was fitted");

    let manifest: serde_json::Value =
        serde_json::from_slice(&std::fs::read(kept.join("patches/manifest.json")).unwrap()).unwrap();
    let init = lise::model_file::read_meta(&std::fs::read(DEMO).unwrap(), DEMO).unwrap();
    assert_eq!(manifest["patch_size_px"].as_f64().unwrap(), init.patch_px, "cut at the model's patch size");
    let photos = manifest["photos"].as_array().unwrap();
    assert_eq!(photos.len(), 6);
    assert!(photos.iter().all(|p| p["split"] == "validation"), "every photo calibrates: {photos:?}");
    assert!(manifest["patches"].as_array().unwrap().iter().all(|p| p["zoom"] == 1.0), "no zoom");

    // The same patches through the dataset route give the same correction.
    let again = dir.path().join("again.lise");
    std::fs::copy(DEMO, &again).unwrap();
    let patches = kept.join("patches");
    ok(
        lise(&[
            "calibrate",
            "--model",
            again.to_str().unwrap(),
            "--patches",
            patches.to_str().unwrap(),
            "--photo-patches",
            "12",
        ]),
        "calibrate --patches",
    );
    assert_eq!(output_scale(&again), fitted);
}

#[test]
fn photos_without_a_readable_marker_are_refused_by_name() {
    let dir = tempfile::tempdir().unwrap();
    let model = dir.path().join("m.lise");
    std::fs::copy(DEMO, &model).unwrap();
    let site = dir.path().join("site");
    std::fs::create_dir_all(&site).unwrap();
    let blank = image::GrayImage::from_pixel(400, 300, image::Luma([128]));
    blank.save(site.join("wall.png")).unwrap();
    let m = model.to_str().unwrap();
    let s = site.to_str().unwrap();
    let out = lise(&["calibrate", "--model", m, "--photos", s, "--marker-mm", "30"]);
    assert!(!out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("wall.png left out (no_marker)"), "{stderr}");
    assert!(stderr.contains("none of the 1 photos in") && stderr.contains("nothing to calibrate on"), "{stderr}");
    assert_eq!(std::fs::read(&model).unwrap(), std::fs::read(DEMO).unwrap(), "the model is untouched");

    let no_mm = lise(&["calibrate", "--model", m, "--photos", s]);
    assert!(String::from_utf8_lossy(&no_mm.stderr).contains("--marker-mm"), "{:?}", no_mm);
    let both = lise(&["calibrate", "--model", m, "--photos", s, "--marker-mm", "30", "--patches", "p"]);
    assert!(!both.status.success());
    assert!(String::from_utf8_lossy(&both.stderr).contains("--patches"), "{:?}", both);
}
