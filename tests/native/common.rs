//! What the tests share: running the `lise` binary and insisting it worked.

use std::process::{Command, Output};

/// `lise` with `args`, run to its end.
pub fn lise(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_lise")).args(args).output().expect("lise runs")
}

/// Fails the test with `what` and both streams unless `out` succeeded;
/// returns its standard output.
pub fn ok(out: Output, what: &str) -> String {
    assert!(
        out.status.success(),
        "{what} failed:\n{}\n{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}
