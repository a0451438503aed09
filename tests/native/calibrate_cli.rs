//! `lise calibrate --photos`: the quick correction of a model for one
//! structure from the inspector's marker photos, without a dataset — the
//! same correction as the app fits on those photos.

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

/// The correction the app fits for the same photos: the library's examples
/// and fit, with the photo's file name as the app names it.
fn correction_as_the_app_fits_it(site: &Path, examples: usize) -> lise::site::Correction {
    use lise::site::{Correction, ExampleSpec, cut_examples};
    let loaded =
        lise::model_file::from_bytes(&std::fs::read(DEMO).unwrap(), DEMO, &burn::tensor::Device::flex()).unwrap();
    let spec = ExampleSpec {
        patch_px: loaded.meta.patch_px,
        input_px: loaded.meta.network.input_px as u32,
        count: examples,
        seed: ExampleSpec::DEFAULT_SEED,
    };
    let detector = lise::marker::DetectorConfig::with_dictionaries(vec![
        lise::marker::Dictionary::by_name("ARUCO_ORIGINAL").unwrap(),
    ]);
    let mut predictor = lise::model::NetPredictor::new(&loaded.net, spec.input_px, burn::tensor::Device::flex());
    let mut readings = Vec::new();
    for path in walk_photos(site) {
        let Ok(gray) = lise::photo::decode_gray(&std::fs::read(&path).unwrap()) else { continue };
        let found = lise::marker::detect(&gray, &detector);
        let name = path.file_name().unwrap().to_str().unwrap();
        let examples = cut_examples(name, &gray, &found, 30.0, &spec).unwrap();
        readings.push(examples.read_by(&mut predictor, 30.0).unwrap());
    }
    Correction::fit(&readings).unwrap()
}

#[test]
fn marker_photos_calibrate_a_model_as_the_app_does() {
    let dir = tempfile::tempdir().unwrap();
    let site = site_photos(dir.path());
    let model = dir.path().join("site.lise");
    std::fs::copy(DEMO, &model).unwrap();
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
        "--examples",
        "12",
        "--photo-patches",
        "12",
        "--force",
    ];
    let out = lise(&args);
    let stdout = ok(out.clone(), "calibrate --photos");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stdout.contains("6 of 7 photos in"), "{stdout}");
    assert!(stderr.contains("notes.jpg left out: unreadable"), "the broken file is named: {stderr}");
    assert!(stdout.contains("on this structure") && stdout.contains("output scale"), "{stdout}");
    let was = output_scale(Path::new(DEMO));
    let fitted = output_scale(&model);
    assert_ne!(fitted, was, "the output scale was fitted");

    // The app's fit on the same photos with the same seed.
    let app = correction_as_the_app_fits_it(&site, 12);
    assert_eq!((app.photos, app.examples), (6, 72), "{app:?}");
    assert!((fitted / was - app.factor).abs() < 1e-9, "CLI ×{} against the app's ×{}", fitted / was, app.factor);
    assert!(stdout.contains(&app.summary()), "the CLI says what the app says: {stdout}");

    // Without --force, a correction is written only when it beat the model on the photos left out.
    let again = dir.path().join("again.lise");
    std::fs::copy(DEMO, &again).unwrap();
    let mut plain: Vec<&str> = args.iter().copied().filter(|a| *a != "--force").collect();
    plain[2] = again.to_str().unwrap();
    let stdout = ok(lise(&plain), "calibrate --photos without --force");
    if app.is_used() {
        assert!((output_scale(&again) - fitted).abs() < 1e-12, "{stdout}");
    } else {
        assert!(stdout.contains("is left as it was"), "{stdout}");
        assert_eq!(std::fs::read(&again).unwrap(), std::fs::read(DEMO).unwrap(), "the model is untouched");
    }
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
    assert!(stderr.contains("wall.png left out: no marker was found on it"), "{stderr}");
    assert!(stderr.contains("none of the 1 photos in") && stderr.contains("nothing to calibrate on"), "{stderr}");
    assert_eq!(std::fs::read(&model).unwrap(), std::fs::read(DEMO).unwrap(), "the model is untouched");

    let no_mm = lise(&["calibrate", "--model", m, "--photos", s]);
    assert!(String::from_utf8_lossy(&no_mm.stderr).contains("--marker-mm"), "{:?}", no_mm);
    let both = lise(&["calibrate", "--model", m, "--photos", s, "--marker-mm", "30", "--patches", "p"]);
    assert!(!both.status.success());
    assert!(String::from_utf8_lossy(&both.stderr).contains("--patches"), "{:?}", both);
}
