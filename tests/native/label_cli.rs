//! `lise label` and `lise detect` end to end, on a synthetic survey with a
//! corrupt photo, a photo without a marker, one with two markers and a photo
//! outside any scene folder.

use crate::common::lise;
use std::path::Path;

fn synth(out: &Path, extra: &[&str]) {
    let mut args =
        vec!["synth", out.to_str().unwrap(), "--size", "800x600", "--px-per-mm", "1:2", "--tilt-deg", "0:15"];
    args.extend_from_slice(extra);
    let run = lise(&args);
    assert!(run.status.success(), "synth failed: {}", String::from_utf8_lossy(&run.stderr));
}

fn truth_px_per_mm(image: &Path) -> f64 {
    let json: serde_json::Value =
        serde_json::from_slice(&std::fs::read(image.with_extension("json")).unwrap()).unwrap();
    json["px_per_mm"].as_f64().unwrap()
}

#[test]
fn label_reports_every_photo_with_its_scale_or_the_reason() {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path().join("survey");
    synth(&root, &["--scenes", "2", "--images-per-scene", "2", "--seed", "3"]);
    // Odd photos: no marker, two markers, a corrupt file, one outside any scene.
    let odd = dir.path().join("odd");
    synth(&odd.join("none"), &["--scenes", "1", "--images-per-scene", "1", "--markers", "0", "--seed", "4"]);
    synth(
        &odd.join("two"),
        &["--scenes", "1", "--images-per-scene", "1", "--markers", "2", "--seed", "5", "--marker-mm", "40"],
    );
    let scene = root.join("scene_001");
    std::fs::copy(odd.join("none/scene_000/img_000.jpg"), scene.join("blank.JPG")).unwrap();
    std::fs::copy(odd.join("two/scene_000/img_000.jpg"), scene.join("two.jpeg")).unwrap();
    std::fs::write(scene.join("broken.jpg"), b"\xff\xd8\xff\xe0 truncated").unwrap();
    std::fs::copy(odd.join("none/scene_000/img_000.jpg"), root.join("stray.jpg")).unwrap();

    let csv_path = dir.path().join("labels.csv");
    let run = lise(&["label", root.to_str().unwrap(), "--marker-mm", "94", "--out", csv_path.to_str().unwrap()]);
    let stdout = String::from_utf8_lossy(&run.stdout);
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(run.status.success(), "{stderr}");
    assert!(
        stdout
            .contains("7 photos in 2 scenes: 4 labelled, 1 no marker, 1 several markers, 0 implausible, 1 unreadable"),
        "{stdout}"
    );
    assert!(stderr.contains("stray.jpg") && stderr.contains("scene folder"), "{stderr}");
    assert!(stderr.contains("broken.jpg") && stderr.contains("unreadable"), "{stderr}");

    let mut reader = csv::Reader::from_path(&csv_path).unwrap();
    let headers = reader.headers().unwrap().clone();
    let column = |name: &str| headers.iter().position(|h| h == name).unwrap();
    let rows: Vec<csv::StringRecord> = reader.records().map(Result::unwrap).collect();
    assert_eq!(rows.len(), 7);
    for row in &rows {
        let path = Path::new(&row[column("path")]);
        let status = &row[column("status")];
        let name = path.file_name().unwrap().to_str().unwrap();
        match name {
            "blank.JPG" => assert_eq!(status, "no_marker"),
            "two.jpeg" => assert_eq!(status, "several_markers"),
            "broken.jpg" => {
                assert_eq!(status, "unreadable");
                assert!(!row[column("reason")].is_empty());
            }
            _ => {
                assert_eq!(status, "ok", "{row:?}");
                let got: f64 = row[column("px_per_mm")].parse().unwrap();
                let want = truth_px_per_mm(path);
                assert!((got / want - 1.0).abs() < 0.005, "{name}: {got} vs {want}");
                assert!(row[column("scene")].starts_with("scene_"));
            }
        }
    }
}

#[test]
fn detect_json_has_the_documented_shape() {
    let dir = tempfile::tempdir().unwrap();
    synth(dir.path(), &["--scenes", "1", "--images-per-scene", "1", "--seed", "8", "--dictionary", "4X4_50"]);
    let image = dir.path().join("scene_000/img_000.jpg");
    let run = lise(&["detect", "--json", "--dictionary", "4X4_50", image.to_str().unwrap()]);
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    let line: serde_json::Value = serde_json::from_slice(&run.stdout).unwrap();
    let keys: Vec<&str> = line.as_object().unwrap().keys().map(String::as_str).collect();
    assert_eq!(keys.len(), 5, "{keys:?}");
    assert_eq!(line["image"], image.to_str().unwrap());
    assert_eq!((line["width"].as_u64(), line["height"].as_u64()), (Some(800), Some(600)));
    assert!(line["ms"].as_f64().unwrap() >= 0.0);
    let detections = line["detections"].as_array().unwrap();
    assert_eq!(detections.len(), 1);
    assert_eq!(detections[0]["dictionary"], "4X4_50");
    let truth: serde_json::Value =
        serde_json::from_slice(&std::fs::read(image.with_extension("json")).unwrap()).unwrap();
    assert_eq!(detections[0]["id"], truth["markers"][0]["id"]);
    for (got, want) in
        detections[0]["corners"].as_array().unwrap().iter().zip(truth["markers"][0]["corners"].as_array().unwrap())
    {
        let d = (got[0].as_f64().unwrap() - want[0].as_f64().unwrap())
            .hypot(got[1].as_f64().unwrap() - want[1].as_f64().unwrap());
        assert!(d < 0.5, "corner off by {d} px");
    }
}

#[test]
fn bad_arguments_get_clear_errors() {
    let run = lise(&["detect", "--dictionary", "9X9_1", "x.jpg"]);
    assert!(!run.status.success());
    let err = String::from_utf8_lossy(&run.stderr);
    assert!(err.contains("unknown dictionary '9X9_1'") && err.contains("ARUCO_ORIGINAL"), "{err}");
    let run = lise(&["detect", "/no/such/photo.jpg"]);
    assert!(!run.status.success());
    assert!(String::from_utf8_lossy(&run.stderr).contains("/no/such/photo.jpg"));
    let run = lise(&["label", "/no/such/survey", "--marker-mm", "94"]);
    assert!(!run.status.success());
    assert!(String::from_utf8_lossy(&run.stderr).contains("cannot read survey folder /no/such/survey"));
}

#[test]
fn patches_cuts_a_labelled_survey_into_a_balanced_split_dataset() {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path().join("survey");
    synth(&root, &["--scenes", "5", "--images-per-scene", "2", "--seed", "6"]);
    let labels = dir.path().join("labels.csv");
    let run = lise(&["label", root.to_str().unwrap(), "--marker-mm", "94", "--out", labels.to_str().unwrap()]);
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    let out = dir.path().join("ds");
    let run = lise(&[
        "patches",
        "--labels",
        labels.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--out-px",
        "64",
        "--train-per-bin",
        "6",
        "--validation-per-bin",
        "2",
        "--test-per-photo",
        "3",
    ]);
    let stdout = String::from_utf8_lossy(&run.stdout);
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    assert!(stdout.contains("patches cut from 10 photos"), "{stdout}");
    let manifest: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("manifest.json")).unwrap()).unwrap();
    let patches = manifest["patches"].as_array().unwrap();
    let scene_of_split = |split: &str| -> std::collections::BTreeSet<String> {
        patches.iter().filter(|p| p["split"] == split).map(|p| p["scene"].as_str().unwrap().to_owned()).collect()
    };
    let (train, validation, test) = (scene_of_split("train"), scene_of_split("validation"), scene_of_split("test"));
    assert!(!train.is_empty() && !validation.is_empty() && !test.is_empty());
    assert!(train.is_disjoint(&validation) && train.is_disjoint(&test) && validation.is_disjoint(&test));
    for (i, p) in patches.iter().enumerate() {
        let file = out.join(p["split"].as_str().unwrap()).join(format!("{i:06}.png"));
        let img = image::open(&file).unwrap_or_else(|e| panic!("{}: {e}", file.display()));
        assert_eq!((img.width(), img.height()), (64, 64));
    }
}

/// `lise label` of a fresh survey: its printed summary line.
fn label_summary(root: &Path, marker_mm: &str) -> String {
    let csv_path = root.with_extension("csv");
    let run = lise(&["label", root.to_str().unwrap(), "--marker-mm", marker_mm, "--out", csv_path.to_str().unwrap()]);
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    String::from_utf8_lossy(&run.stdout).lines().last().unwrap_or_default().to_string()
}

fn synth_photos(root: &Path, args: &[&str]) {
    let mut all = vec!["synth", root.to_str().unwrap(), "--images-per-scene", "1", "--size", "1600x1200"];
    all.extend_from_slice(args);
    let run = lise(&all);
    assert!(run.status.success(), "synth failed: {}", String::from_utf8_lossy(&run.stderr));
}

#[test]
fn texture_is_not_taken_for_a_small_4x4_marker_and_real_ones_still_are() {
    // Surfaces on which the default search once read the texture as
    // `4X4_1000` markers of 19–24 px: a false scale on a marker-free photo
    // (asphalt scene 41), and two too oblique to use (concrete scenes 7, 23).
    let dir = tempfile::tempdir().unwrap();
    for (texture, scenes) in [("asphalt", "42"), ("concrete", "24")] {
        let root = dir.path().join(texture);
        synth_photos(
            &root,
            &["--texture", texture, "--scenes", scenes, "--px-per-mm", "2:10", "--markers", "0", "--seed", "71"],
        );
        let summary = label_summary(&root, "40");
        let expected = format!("{scenes} photos in {scenes} scenes: 0 labelled, {scenes} no marker, 0 several markers");
        assert!(summary.starts_with(&expected), "{summary}");
    }
    // Real ones of 16–40 px: scenes 1 and 29 once showed a second, false,
    // marker beside the real one.
    let small = dir.path().join("small");
    let marker = ["--dictionary", "4X4_1000", "--marker-side-px", "16:40", "--px-per-mm", "1:10"];
    synth_photos(&small, &[&marker[..], &["--scenes", "30", "--seed", "73"]].concat());
    assert!(label_summary(&small, "40").starts_with("30 photos in 30 scenes: 30 labelled"), "small markers");
    // Blurred by 1.5–3 px, where the real markers' cells read least surely.
    let blurred = dir.path().join("blurred");
    let blur = ["--blur-px", "1.5:3", "--noise", "2:6", "--scenes", "30", "--seed", "74"];
    synth_photos(&blurred, &[&marker[..], &blur[..]].concat());
    let summary = label_summary(&blurred, "40");
    assert!(summary.starts_with("30 photos in 30 scenes: 17 labelled"), "{summary}");
}
