//! `lise estimate` over several photos: the next photo is prepared while the
//! network reads this one, and that must change nothing but the time — the
//! same estimates, in the order given, a bad photo named and skipped without
//! losing the others.

use crate::common::{lise, ok};

#[test]
fn pipelined_estimates_match_one_at_a_time_in_order_and_a_bad_photo_is_named() {
    let dir = tempfile::tempdir().unwrap();
    let survey = dir.path().join("s");
    ok(
        lise(&[
            "synth",
            survey.to_str().unwrap(),
            "--scenes",
            "3",
            "--images-per-scene",
            "1",
            "--size",
            "900x700",
            "--px-per-mm",
            "3:6",
            "--marker-mm",
            "40",
            "--seed",
            "8",
        ]),
        "synth",
    );
    let broken = dir.path().join("broken.jpg");
    std::fs::write(&broken, b"\xff\xd8 not really a JPEG").unwrap();
    let photo = |scene: usize| survey.join(format!("scene_{scene:03}/img_000.jpg")).display().to_string();
    let photos = [photo(0), photo(1), broken.display().to_string(), photo(2)];
    let demo = concat!(env!("CARGO_MANIFEST_DIR"), "/static/models/demo.lise");
    let run = |extra: &[&str]| {
        let mut args = vec!["estimate", "--json", "--model", demo, "--patches", "12"];
        args.extend_from_slice(extra);
        args.extend(photos.iter().map(String::as_str));
        lise(&args)
    };
    let (piped, one) = (run(&[]), run(&["--one-at-a-time"]));
    for out in [&piped, &one] {
        assert!(!out.status.success(), "one photo of four could not be estimated");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains("broken.jpg") && err.contains("1 of 4 photos could not be estimated"), "{err}");
    }
    let images = |out: &std::process::Output| -> Vec<String> {
        String::from_utf8_lossy(&out.stdout)
            .lines()
            .map(|l| serde_json::from_str::<serde_json::Value>(l).unwrap()["image"].as_str().unwrap().to_owned())
            .collect()
    };
    assert_eq!(images(&piped), [photos[0].as_str(), photos[1].as_str(), photos[3].as_str()]);
    assert_eq!(piped.stdout, one.stdout, "the same estimates either way");
}
