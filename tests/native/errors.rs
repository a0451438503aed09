//! How a failure reads: `lise` names the file and says each cause once.

use crate::common::lise;

/// Runs `lise` expecting a failure; returns what it printed on stderr.
fn failure(args: &[&str]) -> String {
    let out = lise(args);
    assert!(!out.status.success(), "lise {args:?} succeeded");
    String::from_utf8_lossy(&out.stderr).into_owned()
}

#[test]
fn a_missing_file_is_named_and_its_cause_said_once() {
    let dir = tempfile::tempdir().unwrap();
    let labels = dir.path().join("missing-labels.csv");
    let model = dir.path().join("missing-model.lise");
    let out = dir.path().join("patches");
    let cases = [
        vec!["patches", "--labels", labels.to_str().unwrap(), "--out", out.to_str().unwrap()],
        vec!["estimate", "--model", model.to_str().unwrap(), "photo.jpg"],
    ];
    for args in cases {
        let stderr = failure(&args);
        let named = if args[0] == "patches" { "missing-labels.csv" } else { "missing-model.lise" };
        assert!(stderr.starts_with("lise: error: "), "{args:?}: {stderr}");
        assert!(stderr.contains(named), "{args:?} does not name {named}: {stderr}");
        assert_eq!(stderr.matches("No such file or directory").count(), 1, "{args:?}: {stderr}");
        assert_eq!(stderr.lines().count(), 1, "{args:?}: {stderr}");
    }
}
