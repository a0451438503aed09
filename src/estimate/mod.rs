//! A photo's scale from its background texture: the model-agnostic half of
//! the estimator.
//!
//! This module owns everything between a photo and a network except the
//! network itself:
//! - [`exclusion`]: where patches must not go — every ROI and every detected
//!   marker, grown by a safety margin;
//! - [`estimator`]: the step-wise [`Estimator`] that samples the background
//!   patches, hands them out in batches of normalised inputs, checks the
//!   predictions it is given back and, when all are in, aggregates them;
//! - [`confidence`]: the estimate's interval, calibrated on validation
//!   photos, and warnings when a photo is unlike them.
//!
//! The patch scales' median and spread are [`crate::stats`]'s; the scale
//! across a photo taken at a tilt, fitted to them, is
//! [`crate::measure::ScaleField`], which measurements use.
//!
//! Any backend plugs in through [`PatchPredictor`] (one synchronous call per
//! batch), driven by [`estimate`] or [`Estimator::run`]. A backend that can
//! only read its results asynchronously (WebGPU in the browser) drives the
//! same [`Estimator`] itself — `next_batch`, await the prediction, `accept` —
//! so it gets per-batch progress and cancellation (stop asking, drop the
//! estimator) with no second copy of the logic.
//!
//! Nothing here touches the file system or spawns threads: the same code runs
//! natively and in wasm32, so both give the same patches for the same seed.

pub mod confidence;
pub mod estimator;
pub mod exclusion;

pub use confidence::{Confidence, ModelLimits, Reliability, judge};
pub use estimator::{Batch, BatchId, BatchPlan, Estimator, Progress, View, cut_views};
pub use exclusion::{exclusions, marker_exclusion, roi_exclusion};

use crate::marker::Detection;
use crate::measure::Roi;
use crate::patches::{Patch, PatchError, PatchSpec};
use image::GrayImage;
use serde::{Deserialize, Serialize};
use std::ops::ControlFlow;

/// Fewest patches an estimate is made from: below this the median of the
/// patch scales says too little to be worth reporting.
pub const MIN_PATCHES: usize = 5;

/// How an estimate samples and batches its patches.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct EstimateOptions {
    /// Patches wanted from the photo's background.
    pub patches: usize,
    /// Their side in source pixels and the network's input side.
    pub patch: PatchSpec,
    /// Seeds the placement of the patches, so that an estimate repeats.
    pub seed: u64,
    /// Clearance around every ROI, in image pixels.
    pub roi_margin_px: f64,
    /// Clearance around every detected marker, as a share of its mean side.
    pub marker_margin: f64,
    /// Patches per call of the predictor.
    pub batch: usize,
    /// Candidate placements drawn in all before the photo counts as full.
    pub max_tries: usize,
    /// How each patch is read (several sizes, mirrored): test-time augmentation.
    pub views: Views,
}

/// The views of one patch the network reads: the patch at several sizes
/// around the trained one, each optionally mirrored. This is the method's
/// zoom (thesis, § 6): a square of `k·L` source pixels read at the network's
/// input looks like the surface at `1/k` of its scale, so its prediction
/// times `k` is another reading of the same scale, averaged with the others
/// in log units. On the real-texture benchmark neither sizes nor mirroring
/// moved the mean error by more than 0.3 points (docs/accuracy.md: the
/// error there is each texture's bias, not the patches' noise), so one view
/// at the trained size, the cheapest, is the default.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct Views {
    /// Sizes per patch (1: the trained size only), spaced evenly in log
    /// scale from `1 / zoom_span` to `zoom_span` times the trained size.
    pub zooms: u32,
    pub zoom_span: f64,
    /// Each size read mirrored as well.
    pub mirror: bool,
}

impl Views {
    /// One view per patch, at the trained size: the method as published.
    pub const SINGLE: Views = Views { zooms: 1, zoom_span: 1.0, mirror: false };

    /// Views per patch.
    pub fn count(&self) -> usize {
        self.zooms as usize * if self.mirror { 2 } else { 1 }
    }

    /// The size factor of view `j` (of [`Views::count`]) and whether it is mirrored.
    pub fn view(&self, j: usize) -> (f64, bool) {
        let zooms = self.zooms.max(1) as usize;
        let step = j % zooms;
        let factor = if zooms == 1 { 1.0 } else { self.zoom_span.powf(2.0 * step as f64 / (zooms - 1) as f64 - 1.0) };
        (factor, j >= zooms)
    }

    /// The largest size factor.
    pub fn largest(&self) -> f64 {
        if self.zooms > 1 { self.zoom_span } else { 1.0 }
    }

    fn validate(&self) -> Result<(), String> {
        if !(1..=16).contains(&self.zooms) {
            return Err(format!("views need 1–16 sizes per patch, not {}", self.zooms));
        }
        if !(self.zoom_span.is_finite() && (1.0..=2.0).contains(&self.zoom_span)) {
            return Err(format!("the zoom span must be 1–2 (× the trained patch size), not {}", self.zoom_span));
        }
        Ok(())
    }
}

impl Default for Views {
    fn default() -> Self {
        Views::SINGLE
    }
}

impl Default for EstimateOptions {
    /// The method's numbers: 50 patches of 850 px read at 299 px. The marker
    /// margin is the training set's (half a marker side, for the quiet zone
    /// and the sheet it is printed on); the ROI margin keeps patches off the
    /// few pixels by which a drawn outline misses the defect's true edge.
    fn default() -> Self {
        EstimateOptions {
            patches: 50,
            patch: PatchSpec::default(),
            seed: 1,
            roi_margin_px: 32.0,
            marker_margin: 0.5,
            batch: 16,
            max_tries: 100_000,
            views: Views::default(),
        }
    }
}

impl EstimateOptions {
    /// These options with patches cut to a model's input side, which the
    /// model file, not the caller, decides.
    pub fn with_input_px(self, out_px: u32) -> Self {
        EstimateOptions { patch: PatchSpec { out_px, ..self.patch }, ..self }
    }

    /// Refuses settings no estimate can be made with, naming the setting.
    pub fn validate(&self) -> Result<(), EstimateError> {
        let bad = |m: String| Err(EstimateError::Options(m));
        self.patch.validate()?;
        if self.patches == 0 {
            return bad("at least one patch must be asked for".into());
        }
        if self.batch == 0 {
            return bad("the batch must hold at least one patch".into());
        }
        if self.max_tries == 0 {
            return bad("max_tries must be at least 1".into());
        }
        if !(self.roi_margin_px.is_finite() && self.roi_margin_px >= 0.0) {
            return bad(format!("the ROI margin must be 0 or more px, not {}", self.roi_margin_px));
        }
        if !(self.marker_margin.is_finite() && self.marker_margin >= 0.0) {
            return bad(format!("the marker margin must be 0 or more marker sides, not {}", self.marker_margin));
        }
        self.views.validate().map_err(EstimateError::Options)
    }
}

/// Why a backend could not predict a batch (its own words).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("the model could not predict: {0}")]
pub struct PredictError(pub String);

/// A network that reads square patches and gives each one scale in px/mm.
///
/// Inputs are row-major `input_px × input_px` gray levels normalised to
/// `[−1, 1]` by [`normalise`](crate::patches::normalise), as in training.
pub trait PatchPredictor {
    /// The side of the square input the network reads.
    fn input_px(&self) -> u32;

    /// One px/mm per input, in the order given.
    fn predict(&mut self, batch: &[Vec<f32>]) -> Result<Vec<f32>, PredictError>;
}

/// One background patch and the scale the network read from it (the
/// geometric mean of its views' readings).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PatchEstimate {
    pub patch: Patch,
    pub px_per_mm: f32,
}

/// A photo's scale from its patches: the median, with the spread around it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Estimate {
    /// The median of the patch scales: the estimate.
    pub px_per_mm: f64,
    pub mean: f64,
    /// First and third quartiles of the patch scales (see [`crate::stats::quantile`]).
    pub p25: f64,
    pub p75: f64,
    /// The mean of the middle 60 % of the patch scales.
    pub trimmed_mean: f64,
    /// Patches the estimate is made from.
    pub patches: usize,
    /// Every patch with its own scale, in sampling order.
    pub per_patch: Vec<PatchEstimate>,
}

/// Why a photo's scale could not be estimated.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum EstimateError {
    #[error("invalid estimate options: {0}")]
    Options(String),
    #[error(transparent)]
    Patch(#[from] PatchError),
    #[error(
        "no room for texture patches: only {placed} of {wanted} patches of {size_px:.0} px fit outside the ROIs \
         and the marker in this {width}×{height} photo (at least {needed} are needed)"
    )]
    NoRoom { placed: usize, wanted: usize, needed: usize, size_px: f64, width: u32, height: u32 },
    #[error("the model reads {model_px} px inputs but the patches are cut to {patch_px} px")]
    InputSize { model_px: u32, patch_px: u32 },
    #[error(transparent)]
    Predict(#[from] PredictError),
    #[error("the model returned {got} scales for a batch of {expected} patches (from patch {first})")]
    PredictionCount { first: usize, expected: usize, got: usize },
    #[error("the model returned {value} for patch {index}; a scale must be a positive, finite px/mm")]
    BadPrediction { index: usize, value: f32 },
    #[error("no batch of {len} patches starts at patch {first} of this estimate")]
    UnknownBatch { first: usize, len: usize },
    #[error("patch {index} already has a scale; each batch is accepted once")]
    AlreadyPredicted { index: usize },
    #[error("the estimate is incomplete: {done} of {total} patches have a scale")]
    Incomplete { done: usize, total: usize },
    #[error("the estimate was cancelled after {done} of {total} patches")]
    Cancelled { done: usize, total: usize },
}

/// The scale of `photo` from `predictor`, away from `rois` and `markers`:
/// [`Estimator::new`] then [`Estimator::run`] without progress reports.
pub fn estimate(
    photo: &GrayImage,
    rois: &[Roi],
    markers: &[Detection],
    options: &EstimateOptions,
    predictor: &mut dyn PatchPredictor,
) -> Result<Estimate, EstimateError> {
    Estimator::new(photo, rois, markers, options)?.run(predictor, |_| ControlFlow::Continue(()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_options_are_the_methods_and_valid() {
        let o = EstimateOptions::default();
        assert_eq!(o.patches, 50);
        assert_eq!(o.patch, PatchSpec { size_px: 850.0, out_px: 299 });
        assert!(o.validate().is_ok());
        assert_eq!(o.with_input_px(160).patch, PatchSpec { size_px: 850.0, out_px: 160 });
    }

    #[test]
    fn bad_options_are_refused_by_name() {
        let d = EstimateOptions::default;
        let msg = |o: EstimateOptions| o.validate().unwrap_err().to_string();
        assert!(msg(EstimateOptions { patches: 0, ..d() }).contains("patch"));
        assert!(msg(EstimateOptions { batch: 0, ..d() }).contains("batch"));
        assert!(msg(EstimateOptions { max_tries: 0, ..d() }).contains("max_tries"));
        assert!(msg(EstimateOptions { roi_margin_px: -1.0, ..d() }).contains("ROI margin"));
        assert!(msg(EstimateOptions { marker_margin: f64::NAN, ..d() }).contains("marker margin"));
        assert!(msg(d().with_input_px(0)).contains("out_px"));
    }

    #[test]
    fn a_bad_prediction_names_the_patch_and_the_value() {
        let e = EstimateError::BadPrediction { index: 12, value: f32::NAN };
        assert!(e.to_string().starts_with("the model returned NaN for patch 12"), "{e}");
    }
}
