//! The native integration tests, one binary so that `cargo test` links the
//! library once: the command line end to end, the marker detector and the
//! synthetic scenes against their truth, the bundled model, and the
//! project's own rules (the layering, the command reference).

mod common;

mod calibrate_cli;
mod cli_doc;
mod demo_model;
mod detect_synth;
mod errors;
mod estimate_cli;
mod estimate_fixture;
mod fuzz;
#[cfg(target_os = "linux")]
mod hostile;
mod label_cli;
mod layers;
mod local_labels;
mod synth;
mod synth_photo_cli;
mod train_cli;
