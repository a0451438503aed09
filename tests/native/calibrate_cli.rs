//! `lise calibrate --photos`: the quick correction of a model for one
//! structure from the inspector's marker photos, without a dataset — the
//! same correction as the app fits on those photos — and, with `--tune`,
//! its last layer tuned on them as the app tunes it.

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

/// `lise calibrate` of `model` on the marker photos in `site` (30 mm
/// markers, 12 examples and 12 patches a photo), then `more`.
fn photo_calibration<'a>(model: &'a Path, site: &'a Path, more: &[&'a str]) -> Vec<&'a str> {
    let mut args = vec!["calibrate", "--model", model.to_str().unwrap(), "--photos", site.to_str().unwrap()];
    args.extend(["--marker-mm", "30", "-d", "ARUCO_ORIGINAL", "--examples", "12", "--photo-patches", "12"]);
    args.extend_from_slice(more);
    args
}

fn output_scale(model: &Path) -> f64 {
    lise::model_file::read_meta(&std::fs::read(model).unwrap(), "model").unwrap().output_scale
}

/// The examples the app cuts from the same photos, with the photo's file
/// name as the app names it, and the model they were cut for.
fn examples_as_the_app_cuts_them(
    site: &Path,
    examples: usize,
) -> (lise::model_file::LoadedModel, Vec<lise::site::PhotoExamples>) {
    use lise::site::{ExampleSpec, cut_examples};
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
    let mut all = Vec::new();
    for path in walk_photos(site) {
        let Ok(gray) = lise::photo::decode_gray(&std::fs::read(&path).unwrap()) else { continue };
        let found = lise::marker::detect(&gray, &detector);
        let name = path.file_name().unwrap().to_str().unwrap();
        all.push(cut_examples(name, &gray, &found, 30.0, &spec).unwrap());
    }
    (loaded, all)
}

/// The correction the app fits for the same photos: the library's examples
/// and fit, with the photo's file name as the app names it.
fn correction_as_the_app_fits_it(site: &Path, examples: usize) -> lise::site::Correction {
    let (loaded, all) = examples_as_the_app_cuts_them(site, examples);
    let input_px = loaded.meta.network.input_px as u32;
    let mut predictor = lise::model::NetPredictor::new(&loaded.net, input_px, burn::tensor::Device::flex());
    let readings: Vec<_> = all.iter().map(|e| e.read_by(&mut predictor, 30.0).unwrap()).collect();
    lise::site::Correction::fit(&readings).unwrap()
}

#[test]
fn marker_photos_calibrate_a_model_as_the_app_does() {
    let dir = tempfile::tempdir().unwrap();
    let site = site_photos(dir.path());
    let model = dir.path().join("site.lise");
    std::fs::copy(DEMO, &model).unwrap();
    let args = photo_calibration(&model, &site, &["--force"]);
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
    let stdout = ok(lise(&photo_calibration(&again, &site, &[])), "calibrate --photos without --force");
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

#[test]
fn marker_photos_tune_a_models_last_layer_as_the_app_does() {
    let dir = tempfile::tempdir().unwrap();
    let site = site_photos(dir.path());
    let model = dir.path().join("tuned.lise");
    std::fs::copy(DEMO, &model).unwrap();
    let stdout = ok(lise(&photo_calibration(&model, &site, &["--tune", "--force"])), "calibrate --photos --tune");
    assert!(stdout.contains("features of 72 examples in 4 views"), "{stdout}");

    // The app's tuning of the same photos, through the library as its worker calls it.
    let (loaded, examples) = examples_as_the_app_cuts_them(&site, 12);
    let device = burn::tensor::Device::flex();
    let head = lise::tune::Head::of_model(&std::fs::read(DEMO).unwrap(), DEMO, &device).unwrap();
    let spec = lise::tune::TuneSpec::default();
    let features: Vec<_> =
        examples.iter().map(|e| head.features(&loaded.net, e, 30.0, &spec, &device).unwrap()).collect();
    let app = head.tune(&features, &spec, &device, &mut |_, _| true).unwrap();
    assert_eq!((app.summary.photos, app.summary.examples), (6, 72), "{:?}", app.summary);
    assert!(stdout.contains(&app.summary.sentence()), "the CLI says what the app says: {stdout}");

    // Written with --force: a model file whose note says what it was tuned on, which reads the
    // examples as the app's tuned model does, and better than the model did.
    let tuned = lise::model_file::from_bytes(&std::fs::read(&model).unwrap(), "tuned", &device).unwrap();
    assert!(tuned.meta.note.starts_with("last layer tuned to"), "{}", tuned.meta.note);
    assert!(tuned.meta.note.contains("on 6 photos (72 examples)"), "{}", tuned.meta.note);
    let app_bytes = lise::tune::tuned_model_bytes(&std::fs::read(DEMO).unwrap(), DEMO, &app, "site").unwrap();
    let app_model = lise::model_file::from_bytes(&app_bytes, "app", &device).unwrap();
    let input_px = loaded.meta.network.input_px as u32;
    let read = |net: &lise::model::ScaleNet, e: &lise::site::PhotoExamples| {
        e.read_by(&mut lise::model::NetPredictor::new(net, input_px, burn::tensor::Device::flex()), 30.0).unwrap()
    };
    let mean_error = |net: &lise::model::ScaleNet| {
        examples.iter().map(|e| read(net, e).error().unwrap()).sum::<f64>() / examples.len() as f64
    };
    for e in &examples {
        let (cli, app) = (read(&tuned.net, e).predicted, read(&app_model.net, e).predicted);
        assert!(cli.iter().zip(&app).all(|(a, b)| (a / b - 1.0).abs() < 1e-6), "{cli:?} against {app:?}");
    }
    let (before, after) = (mean_error(&loaded.net), mean_error(&tuned.net));
    assert!((before - app.summary.error_before).abs() < 1e-3, "{before} against {:?}", app.summary);
    assert!(after < before, "the tuned model reads its photos {after:.2} % off, the model {before:.2} %");
}
