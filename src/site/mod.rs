//! Calibration at the site: the marker photos an inspector takes of one
//! structure, each a labelled example of that structure's texture, and the
//! correction of a model's output they give, checked on photos it was not
//! fitted on before it is used.
//!
//! The app (in its worker and on its page) and `lise calibrate --photos`
//! both call this, so the same photos with the same seed give the same
//! examples and the same correction on either face.

pub mod correction;
pub mod examples;

pub use correction::{Correction, CorrectionError, PhotoReadings, Verdict, correction_factor};
pub use examples::{ExampleError, ExampleSpec, PhotoExamples, cut_examples, primary_marker, usable_marker};
