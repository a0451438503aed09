//! The engineer's pipeline end to end on a tiny synthetic survey: `lise
//! synth` → `label` → `patches` → `train` (killed with SIGKILL mid-run and
//! resumed, which must match an uninterrupted run) → `evaluate` → `estimate`.

use crate::common::{lise, ok};
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

/// A survey of concrete photographed from two distances (2–2.5 and 7–8.5
/// px/mm, scenes of each), cut into 64 px patches.
fn dataset(dir: &Path) -> PathBuf {
    let survey = dir.join("survey");
    for (name, scales, seed) in [("near", "7:8.5", "12"), ("far", "2:2.5", "11")] {
        let out = dir.join(name);
        ok(
            lise(&[
                "synth",
                out.to_str().unwrap(),
                "--scenes",
                "5",
                "--images-per-scene",
                "4",
                "--size",
                "640x480",
                "--px-per-mm",
                scales,
                "--marker-mm",
                "20",
                "--texture",
                "concrete",
                "--tilt-deg",
                "0:10",
                "--seed",
                seed,
            ]),
            "synth",
        );
        for scene in std::fs::read_dir(&out).unwrap().map(|e| e.unwrap().path()).filter(|p| p.is_dir()) {
            let to = survey.join(format!("{name}_{}", scene.file_name().unwrap().to_str().unwrap()));
            std::fs::create_dir_all(&survey).unwrap();
            std::fs::rename(&scene, to).unwrap();
        }
    }
    let s = survey.to_str().unwrap();
    let labels = dir.join("labels.csv");
    ok(lise(&["label", s, "--marker-mm", "20", "-d", "ARUCO_ORIGINAL", "--out", labels.to_str().unwrap()]), "label");
    let patches = dir.join("patches");
    ok(
        lise(&[
            "patches",
            "--labels",
            labels.to_str().unwrap(),
            "--out",
            patches.to_str().unwrap(),
            "--out-px",
            "64",
            "--train-per-bin",
            "40",
            "--validation-per-bin",
            "10",
            "--test-per-photo",
            "12",
            "--seed",
            "2",
        ]),
        "patches",
    );
    patches
}

fn train_args<'a>(patches: &'a str, out: &'a str, epochs: &'a str) -> Vec<&'a str> {
    vec![
        "train",
        "--patches",
        patches,
        "--out",
        out,
        "--epochs",
        epochs,
        "--width",
        "0.35",
        "--head-width",
        "64",
        "--lr",
        "3e-4",
        "--lr-decay",
        "0",
        "--seed",
        "5",
    ]
}

fn metrics(run: &Path) -> Vec<Vec<f64>> {
    let text = std::fs::read_to_string(run.join("metrics.csv")).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let at = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let (train, val) = (at("train_mape"), at("validation_mape"));
    lines
        .map(|l| {
            let cells: Vec<f64> = l.split(',').map(|c| c.parse().unwrap()).collect();
            vec![cells[train], cells[val]]
        })
        .collect()
}

fn epochs_done(run: &Path) -> usize {
    std::fs::read(run.join("checkpoint/state.json"))
        .ok()
        .and_then(|b| serde_json::from_slice::<serde_json::Value>(&b).ok())
        .and_then(|v| v["epochs_done"].as_u64())
        .unwrap_or(0) as usize
}

#[test]
fn train_survives_sigkill_resumes_exactly_then_evaluates_and_estimates() {
    let dir = tempfile::tempdir().unwrap();
    let patches = dataset(dir.path());
    let p = patches.to_str().unwrap();

    // The reference: 4 epochs uninterrupted.
    let straight = dir.path().join("straight");
    ok(lise(&train_args(p, straight.to_str().unwrap(), "4")), "train");

    // Killed once the second epoch's checkpoint is written, mid third epoch.
    let killed = dir.path().join("killed");
    let mut child = Command::new(env!("CARGO_BIN_EXE_lise"))
        .args(train_args(p, killed.to_str().unwrap(), "4"))
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let deadline = Instant::now() + Duration::from_secs(600);
    while epochs_done(&killed) < 2 {
        assert!(child.try_wait().unwrap().is_none(), "the run ended before it could be killed");
        assert!(Instant::now() < deadline, "no checkpoint after 600 s");
        std::thread::sleep(Duration::from_millis(10));
    }
    // While it runs, the folder is its own: a second run on it is refused by the lock.
    let rival = lise(&["train", "--resume", "--out", killed.to_str().unwrap()]);
    let rival_err = String::from_utf8_lossy(&rival.stderr);
    assert!(!rival.status.success() && rival_err.contains(&format!("in use by process {}", child.id())), "{rival_err}");
    child.kill().unwrap(); // SIGKILL on Unix
    child.wait().unwrap();
    let at_kill = epochs_done(&killed);
    assert!((2..4).contains(&at_kill), "killed after {at_kill} epochs");

    // A new run in the same folder is refused; --resume continues it, to more epochs if asked.
    let again = lise(&train_args(p, killed.to_str().unwrap(), "4"));
    assert!(!again.status.success());
    assert!(String::from_utf8_lossy(&again.stderr).contains("--resume"));
    ok(lise(&["train", "--resume", "--patches", p, "--out", killed.to_str().unwrap()]), "resume");
    let (a, b) = (metrics(&straight), metrics(&killed));
    assert_eq!((a.len(), b.len()), (4, 4));
    for (epoch, (x, y)) in a.iter().zip(&b).enumerate() {
        for (u, v) in x.iter().zip(y) {
            assert!((u - v).abs() <= 1e-3 * u.abs().max(1.0), "epoch {}: {x:?} vs {y:?}", epoch + 1);
        }
    }
    ok(lise(&["train", "--resume", "--epochs", "5", "--patches", p, "--out", killed.to_str().unwrap()]), "resume");
    assert_eq!(metrics(&killed).len(), 5);

    // A checkpoint damaged on disk is refused as such, not trained on.
    let weights = killed.join("checkpoint/model-0005.bpk");
    let mut bytes = std::fs::read(&weights).unwrap();
    let middle = bytes.len() / 2;
    bytes[middle..middle + 64].iter_mut().for_each(|b| *b ^= 0x5a);
    std::fs::write(&weights, &bytes).unwrap();
    let damaged = lise(&["train", "--resume", "--epochs", "6", "--out", killed.to_str().unwrap()]);
    let damaged_err = String::from_utf8_lossy(&damaged.stderr);
    assert!(!damaged.status.success() && damaged_err.contains("checkpoint damaged"), "{damaged_err}");

    // Killed before its first epoch ended: resumed (from its saved settings,
    // no --patches needed) or started afresh, without hand work.
    for (name, how) in [("early-resumed", "resume"), ("early-restarted", "restart")] {
        let early = dir.path().join(name);
        let mut child = Command::new(env!("CARGO_BIN_EXE_lise"))
            .args(train_args(p, early.to_str().unwrap(), "1"))
            .stderr(std::process::Stdio::null())
            .spawn()
            .unwrap();
        while !early.join("run.json").exists() {
            assert!(child.try_wait().unwrap().is_none(), "the run ended before it could be killed");
            std::thread::sleep(Duration::from_millis(5));
        }
        child.kill().unwrap();
        child.wait().unwrap();
        assert_eq!(epochs_done(&early), 0, "{name}: killed too late");
        let out = early.to_str().unwrap();
        match how {
            "resume" => ok(lise(&["train", "--resume", "--out", out]), name),
            _ => ok(lise(&train_args(p, out, "1")), name),
        };
        assert_eq!(epochs_done(&early), 1, "{name}");
    }

    // Evaluate on the held-out scenes. Five epochs of a tiny network learn
    // little (the demo model's test, tests/native/demo_model.rs, checks skill);
    // here the report must be complete and honest about the baseline.
    let report = dir.path().join("report");
    let model = killed.join("best.lise");
    let table = ok(
        lise(&[
            "evaluate",
            "--model",
            model.to_str().unwrap(),
            "--patches",
            p,
            "--out",
            report.to_str().unwrap(),
            "--record",
        ]),
        "evaluate",
    );
    assert!(table.contains("per image (median of patches)") && table.contains("no-skill"), "{table}");
    let acc: serde_json::Value = serde_json::from_slice(&std::fs::read(report.join("accuracy.json")).unwrap()).unwrap();
    assert_eq!(acc["model"]["per_patch"]["count"], acc["no_skill"]["per_patch"]["count"]);
    assert!(acc["model"]["per_image_median"]["count"].as_u64().unwrap() >= 4, "{acc}");
    for plot in ["atp_patches.png", "atp_images.png", "loss.png", "errors_box.png"] {
        assert!(std::fs::metadata(report.join(plot)).unwrap().len() > 1000, "{plot}");
    }

    // The model estimates a photo, in the specified JSON line.
    let photo = dir.path().join("survey/near_scene_000/img_000.jpg");
    let line =
        ok(lise(&["estimate", "--json", "--model", model.to_str().unwrap(), photo.to_str().unwrap()]), "estimate");
    let v: serde_json::Value = serde_json::from_str(line.trim()).unwrap();
    assert_eq!(v.as_object().unwrap().len(), 10, "{line}");
    let [lo, hi] = [v["interval"][0].as_f64().unwrap(), v["interval"][1].as_f64().unwrap()];
    assert!(lo <= v["px_per_mm"].as_f64().unwrap() && v["px_per_mm"].as_f64().unwrap() <= hi, "{line}");
    assert!(v["warnings"].is_array(), "{line}");
    assert_eq!(v["image"], photo.to_str().unwrap());
    assert!(v["px_per_mm"].as_f64().unwrap() > 0.0 && v["patches"].as_u64().unwrap() >= 5, "{line}");
    assert!(line.starts_with("{\"image\":"), "{line}");
}

#[test]
fn bad_model_files_are_refused_by_name() {
    let dir = tempfile::tempdir().unwrap();
    let fake = dir.path().join("fake.lise");
    std::fs::write(&fake, b"not a model").unwrap();
    let photo = dir.path().join("p.jpg");
    std::fs::write(&photo, b"").unwrap();
    let out = lise(&["estimate", "--model", fake.to_str().unwrap(), photo.to_str().unwrap()]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("fake.lise") && err.contains("not a model file"), "{err}");
}

/// Validation MAPE (%) of the best constant guess in MAPE's sense for the
/// manifest's validation labels, searched on a grid between the extremes.
fn constant_guess_mape(patches: &Path) -> f64 {
    let manifest: serde_json::Value =
        serde_json::from_slice(&std::fs::read(patches.join("manifest.json")).unwrap()).unwrap();
    let labels: Vec<f64> = manifest["patches"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|p| p["split"] == "validation")
        .map(|p| p["label_px_per_mm"].as_f64().unwrap())
        .collect();
    let mape = |c: f64| labels.iter().map(|l| (c - l).abs() / l * 100.0).sum::<f64>() / labels.len() as f64;
    let (lo, hi) = labels.iter().fold((f64::MAX, 0f64), |(a, b), &l| (a.min(l), b.max(l)));
    (0..=200).map(|i| mape(lo * (hi / lo).powf(i as f64 / 200.0))).fold(f64::MAX, f64::min)
}

/// The default recipe, untuned, learns on a survey at 2–20 px/mm, and on
/// the very same photos labelled at 0.3–3 px/mm (the marker declared 100 mm
/// instead of 15, every label × 0.15) it takes the very same steps: the
/// scale-free output and the log loss make training blind to the units,
/// where the method's recipe needed another learning rate for each range
/// and collapsed at the small one.
#[test]
fn the_default_recipe_learns_and_does_not_care_about_units() {
    let dir = tempfile::tempdir().unwrap();
    let survey = dir.path().join("survey");
    let s = survey.to_str().unwrap();
    let synth = [
        "synth",
        s,
        "--scenes",
        "6",
        "--images-per-scene",
        "4",
        "--size",
        "800x600",
        "--px-per-mm",
        "2:20",
        "--marker-mm",
        "15",
        "--texture",
        "concrete",
        "--tilt-deg",
        "0:5",
        "--seed",
        "21",
    ];
    ok(lise(&synth), "synth");
    let mut runs = Vec::new();
    for marker_mm in ["15", "100"] {
        let labels = dir.path().join(format!("labels-{marker_mm}.csv"));
        let l = labels.to_str().unwrap();
        ok(lise(&["label", s, "--marker-mm", marker_mm, "-d", "ARUCO_ORIGINAL", "--out", l]), "label");
        let patches = dir.path().join(format!("patches-{marker_mm}"));
        let p = patches.to_str().unwrap();
        let cut = [
            "patches",
            "--labels",
            l,
            "--out",
            p,
            "--out-px",
            "48",
            "--train-per-bin",
            "80",
            "--validation-per-bin",
            "16",
            "--test-per-photo",
            "4",
            "--seed",
            "3",
        ];
        ok(lise(&cut), "patches");
        let run = dir.path().join(format!("run-{marker_mm}"));
        let train = ["train", "--patches", p, "--out", run.to_str().unwrap(), "--epochs", "10", "--width", "0.35"];
        ok(lise(&[&train[..], &["--head-width", "64"]].concat()), &format!("train with a {marker_mm} mm marker"));
        runs.push((metrics(&run), constant_guess_mape(&patches)));
    }
    let (near, far) = (&runs[0], &runs[1]);
    assert_eq!(near.0.len(), 10);
    for (epoch, (a, b)) in near.0.iter().zip(&far.0).enumerate() {
        for (u, v) in a.iter().zip(b) {
            assert!((u - v).abs() <= 1e-4 * u.abs(), "epoch {}: {a:?} at 2–20 px/mm, {b:?} at 0.3–3", epoch + 1);
        }
    }
    // It learns: the training error falls by a quarter or more (a collapsed
    // or stuck network stays near its first epoch's), and the best epoch
    // beats the best constant on the validation patches (64 of them, so a
    // loose bar: seen 0.69 of the constant's in a release build, 0.93 in a
    // debug one).
    let first = near.0[0][0];
    let late = near.0[7..].iter().map(|m| m[0]).fold(f64::MAX, f64::min);
    assert!(late < 0.75 * first, "train MAPE {first:.1} % at epoch 1, at best {late:.1} % in epochs 8–10");
    let best = near.0.iter().map(|m| m[1]).fold(f64::MAX, f64::min);
    assert!(best < near.1, "best validation MAPE {best:.1} %, a constant's {:.1} %", near.1);
}

/// A structure's marker photos straight to a model for it, in one command:
/// `lise train --init M --labels labels.csv` cuts the patches itself, at the
/// starting model's patch size and input, keeps no test split (the
/// structure's marker-free photos are its test), fine-tunes (here with two
/// seeds, whose weights it averages) and calibrates.
#[test]
fn train_from_a_labels_file_cuts_patches_like_the_init_model_averages_seeds_and_calibrates() {
    let dir = tempfile::tempdir().unwrap();
    let survey = dir.path().join("structure");
    let s = survey.to_str().unwrap();
    ok(
        lise(&[
            "synth",
            s,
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
            "asphalt",
            "--structures",
            "1",
            "--seed",
            "31",
        ]),
        "synth",
    );
    let labels = dir.path().join("labels.csv");
    ok(lise(&["label", s, "--marker-mm", "30", "-d", "ARUCO_ORIGINAL", "--out", labels.to_str().unwrap()]), "label");
    let demo = concat!(env!("CARGO_MANIFEST_DIR"), "/static/models/demo.lise");
    let run = dir.path().join("run");
    let args = [
        "train",
        "--init",
        demo,
        "--labels",
        labels.to_str().unwrap(),
        "--out",
        run.to_str().unwrap(),
        "--epochs",
        "1",
        "--train-per-bin",
        "6",
        // Either head of the bundled model (the method's softplus one fine-tunes with its loss), kept
        // near its weights: this test is about the plumbing; docs/accuracy.md measures what tuning gains.
        "--loss",
        "mape",
        "--lr",
        "1e-5",
        "--validation-per-bin",
        "3",
        "--seeds",
        "2",
    ];
    let out = ok(lise(&args), "train --labels");
    assert!(out.contains("output scale"), "calibrated after training: {out}");
    // 3 scenes leave one for validation: its 2 photos alone are too few to set the scale by.
    assert!(
        out.contains("calibrating on the training photos too") && out.contains("training and validation patches"),
        "a split of a few photos is calibrated on all of them: {out}"
    );
    let seed_of = |k: usize| -> u64 {
        let cfg: serde_json::Value =
            serde_json::from_slice(&std::fs::read(run.join(format!("seed-{k}/run.json"))).unwrap()).unwrap();
        cfg["seed"].as_u64().unwrap()
    };
    assert_eq!((seed_of(1), seed_of(2)), (1, 2), "one run per seed, from --seed on");

    let manifest: serde_json::Value =
        serde_json::from_slice(&std::fs::read(run.join("patches/manifest.json")).unwrap()).unwrap();
    let init = lise::model_file::read_meta(&std::fs::read(demo).unwrap(), demo).unwrap();
    assert_eq!(manifest["patch_size_px"].as_f64().unwrap(), init.patch_px);
    assert_eq!(manifest["out_px"].as_u64().unwrap(), init.network.input_px as u64);
    let splits: Vec<&str> =
        manifest["photos"].as_array().unwrap().iter().map(|p| p["split"].as_str().unwrap()).collect();
    assert!(splits.contains(&"train") && splits.contains(&"validation") && !splits.contains(&"test"), "{splits:?}");

    let tuned = std::fs::read(run.join("best.lise")).unwrap();
    let meta = lise::model_file::read_meta(&tuned, "best.lise").unwrap();
    assert_ne!(meta.output_scale, 1.0, "the output scale was fitted");
    assert_eq!((meta.patch_px, meta.network.width), (init.patch_px, init.network.width));
    assert!(meta.note.contains("mean of the weights of 2 models"), "{}", meta.note);
    let runs: Vec<Vec<u8>> = (1..=2).map(|k| std::fs::read(run.join(format!("seed-{k}/best.lise"))).unwrap()).collect();
    assert_ne!(runs[0], runs[1], "the seeds' runs differ");
    assert!(runs.iter().all(|r| *r != tuned), "the model written is neither run's");

    // Resumed once done, every seed's run is found and nothing is trained again.
    let again = ok(
        lise(&["train", "--resume", "--out", run.to_str().unwrap(), "--labels", labels.to_str().unwrap()]),
        "resume",
    );
    assert!(again.contains("mean of the weights of the 2 runs"), "{again}");
    let seeds_without_init = lise(&["train", "--patches", "p", "--out", "r", "--seeds", "2"]);
    assert!(!seeds_without_init.status.success());
    assert!(String::from_utf8_lossy(&seeds_without_init.stderr).contains("--init"));

    // A dataset and a labels file at once is a mistake, not a choice.
    let both = lise(&["train", "--labels", "labels.csv", "--patches", "p", "--out", "r"]);
    assert!(!both.status.success());
    assert!(String::from_utf8_lossy(&both.stderr).contains("--patches"), "{}", String::from_utf8_lossy(&both.stderr));
}
