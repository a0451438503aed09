//! The statistics of the thesis's Table 6.1: the absolute percentage error
//! of the predicted scale, per patch and per image, each image's patches
//! aggregated by median and by mean, and the same for a no-skill model.

use super::{EvaluateError, PatchPrediction};
use crate::stats::quantile;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// Errors at most this (in %) count as "within 10 %", and so on.
pub const BANDS_PCT: [f64; 2] = [10.0, 20.0];

/// The signed percentage error of a prediction: positive when the scale is
/// overestimated. Its absolute value is the thesis's error measure (and the
/// training loss, MAPE).
pub fn percent_error(predicted: f64, truth: f64) -> f64 {
    100.0 * (predicted - truth) / truth
}

/// The summary of a set of percentage errors: one row of the table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ErrorStats {
    pub count: usize,
    /// Mean absolute % error, the thesis's headline number.
    pub mean_abs_pct: f64,
    /// Its standard deviation, over the population (divides by `count`), so
    /// that a single image gives 0 rather than no number.
    pub sd_abs_pct: f64,
    pub median_abs_pct: f64,
    /// Share (0–1) of errors at most 10 %: the thesis's inner band.
    pub share_within_10_pct: f64,
    /// Share (0–1) of errors at most 20 %: the outer band.
    pub share_within_20_pct: f64,
    /// Mean signed % error: a systematic over- (positive) or
    /// underestimate, which the absolute error hides.
    pub mean_signed_pct: f64,
}

impl ErrorStats {
    /// Summarises signed % errors; `None` when there are none.
    pub fn from_signed_errors(signed: &[f64]) -> Option<ErrorStats> {
        if signed.is_empty() {
            return None;
        }
        let abs: Vec<f64> = signed.iter().map(|e| e.abs()).collect();
        let mean_abs = mean(&abs);
        let share_within = |band: f64| abs.iter().filter(|&&e| e <= band).count() as f64 / abs.len() as f64;
        Some(ErrorStats {
            count: signed.len(),
            mean_abs_pct: mean_abs,
            sd_abs_pct: population_sd(&abs, mean_abs),
            median_abs_pct: median(&abs),
            share_within_10_pct: share_within(BANDS_PCT[0]),
            share_within_20_pct: share_within(BANDS_PCT[1]),
            mean_signed_pct: mean(signed),
        })
    }
}

/// One photo's patches, aggregated: the scale the estimator would report
/// for the photo.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ImagePrediction {
    pub photo: String,
    pub scene: String,
    pub true_px_per_mm: f64,
    /// How many patches were aggregated.
    pub patches: usize,
    /// The median of the patch predictions: the estimator's answer.
    pub median_px_per_mm: f64,
    /// The mean of the patch predictions, reported beside it as in the thesis.
    pub mean_px_per_mm: f64,
}

impl ImagePrediction {
    pub fn median_error_pct(&self) -> f64 {
        percent_error(self.median_px_per_mm, self.true_px_per_mm)
    }

    pub fn mean_error_pct(&self) -> f64 {
        percent_error(self.mean_px_per_mm, self.true_px_per_mm)
    }
}

/// Aggregates the patches of each photo, photos in name order. Refuses
/// predictions that cannot be scored.
pub fn per_image(predictions: &[PatchPrediction]) -> Result<Vec<ImagePrediction>, EvaluateError> {
    let mut by_photo: BTreeMap<&str, Vec<&PatchPrediction>> = BTreeMap::new();
    for p in predictions {
        p.check().map_err(|reason| EvaluateError::BadPrediction { photo: p.photo.clone(), reason })?;
        by_photo.entry(p.photo.as_str()).or_default().push(p);
    }
    Ok(by_photo.into_values().map(|patches| aggregate_photo(&patches)).collect())
}

/// One photo's patches (at least one) to its aggregate. Its truth is the
/// median of its patches' truths: the photo's one scale when patches carry
/// the photo's label, and, when they carry the local scale of a tilted
/// surface, the scale the median of their predictions aims at.
fn aggregate_photo(patches: &[&PatchPrediction]) -> ImagePrediction {
    let first = patches[0];
    let truths: Vec<f64> = patches.iter().map(|p| p.true_px_per_mm).collect();
    let predicted: Vec<f64> = patches.iter().map(|p| p.predicted_px_per_mm).collect();
    ImagePrediction {
        photo: first.photo.clone(),
        scene: first.scene.clone(),
        true_px_per_mm: median(&truths),
        patches: patches.len(),
        median_px_per_mm: median(&predicted),
        mean_px_per_mm: mean(&predicted),
    }
}

/// The row names, shared by the tables and the box plot.
pub const ROW_NAMES: [&str; 3] = ["per patch", "per image (median of patches)", "per image (mean of patches)"];

/// The three rows of Table 6.1 for one model.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AccuracyTable {
    pub per_patch: ErrorStats,
    pub per_image_median: ErrorStats,
    pub per_image_mean: ErrorStats,
}

impl AccuracyTable {
    /// The table of a model's predictions.
    pub fn from_predictions(predictions: &[PatchPrediction]) -> Result<AccuracyTable, EvaluateError> {
        let images = per_image(predictions)?;
        Self::from_parts(predictions, &images)
    }

    /// The table of a model that ignores the texture and always predicts
    /// `constant` (the mean training label): the floor a trained model must
    /// clear to have learned anything. The truths are those of `predictions`.
    pub fn no_skill(predictions: &[PatchPrediction], constant: f64) -> Result<AccuracyTable, EvaluateError> {
        check_constant(constant)?;
        let constant_predictions: Vec<PatchPrediction> =
            predictions.iter().map(|p| PatchPrediction { predicted_px_per_mm: constant, ..p.clone() }).collect();
        Self::from_predictions(&constant_predictions)
    }

    /// From checked predictions and their per-image aggregates.
    fn from_parts(predictions: &[PatchPrediction], images: &[ImagePrediction]) -> Result<AccuracyTable, EvaluateError> {
        let [patches, medians, means] = signed_errors_by_row(predictions, images);
        let stats = |errors: &[f64]| ErrorStats::from_signed_errors(errors).ok_or(EvaluateError::NoPredictions);
        Ok(AccuracyTable {
            per_patch: stats(&patches)?,
            per_image_median: stats(&medians)?,
            per_image_mean: stats(&means)?,
        })
    }

    /// The rows with their names, in table order.
    pub fn rows(&self) -> [(&'static str, &ErrorStats); 3] {
        [(ROW_NAMES[0], &self.per_patch), (ROW_NAMES[1], &self.per_image_median), (ROW_NAMES[2], &self.per_image_mean)]
    }
}

/// Everything `accuracy.md` and `accuracy.json` say.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AccuracyReport {
    pub model: AccuracyTable,
    pub no_skill_constant_px_per_mm: f64,
    pub no_skill: AccuracyTable,
    /// Every photo's aggregate, to find the worst ones.
    pub images: Vec<ImagePrediction>,
}

impl AccuracyReport {
    pub fn new(predictions: &[PatchPrediction], no_skill_constant: f64) -> Result<AccuracyReport, EvaluateError> {
        check_constant(no_skill_constant)?;
        let images = per_image(predictions)?;
        Ok(AccuracyReport {
            model: AccuracyTable::from_parts(predictions, &images)?,
            no_skill_constant_px_per_mm: no_skill_constant,
            no_skill: AccuracyTable::no_skill(predictions, no_skill_constant)?,
            images,
        })
    }

    /// The absolute % errors behind each row of the model's table, named
    /// as its rows: what the box plot shows. `predictions` are those the
    /// report was made from.
    pub fn abs_error_groups(&self, predictions: &[PatchPrediction]) -> [(&'static str, Vec<f64>); 3] {
        let rows = signed_errors_by_row(predictions, &self.images);
        let mut named = ROW_NAMES.map(|name| (name, Vec::new()));
        for ((_, abs), signed) in named.iter_mut().zip(rows) {
            *abs = signed.iter().map(|e| e.abs()).collect();
        }
        named
    }
}

fn check_constant(constant: f64) -> Result<(), EvaluateError> {
    if constant.is_finite() && constant > 0.0 { Ok(()) } else { Err(EvaluateError::BadConstant(constant)) }
}

/// Signed % errors per patch, per image by median, per image by mean.
fn signed_errors_by_row(predictions: &[PatchPrediction], images: &[ImagePrediction]) -> [Vec<f64>; 3] {
    [
        predictions.iter().map(|p| percent_error(p.predicted_px_per_mm, p.true_px_per_mm)).collect(),
        images.iter().map(ImagePrediction::median_error_pct).collect(),
        images.iter().map(ImagePrediction::mean_error_pct).collect(),
    ]
}

fn mean(values: &[f64]) -> f64 {
    values.iter().sum::<f64>() / values.len() as f64
}

fn population_sd(values: &[f64], mean: f64) -> f64 {
    (values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / values.len() as f64).sqrt()
}

/// The median, the mean of the middle two for an even count; NaN when empty.
pub(super) fn median(values: &[f64]) -> f64 {
    quantile(&sorted(values), 0.5).unwrap_or(f64::NAN)
}

pub(super) fn sorted(values: &[f64]) -> Vec<f64> {
    let mut sorted = values.to_vec();
    sorted.sort_by(f64::total_cmp);
    sorted
}

#[cfg(test)]
mod tests {
    use super::*;

    fn patch(photo: &str, truth: f64, predicted: f64) -> PatchPrediction {
        PatchPrediction {
            photo: photo.into(),
            scene: photo.split('/').next().unwrap().into(),
            true_px_per_mm: truth,
            predicted_px_per_mm: predicted,
        }
    }

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() < 1e-9
    }

    #[test]
    fn percent_error_is_signed_and_relative_to_the_truth() {
        assert!(close(percent_error(2.2, 2.0), 10.0));
        assert!(close(percent_error(1.5, 2.0), -25.0));
        assert_eq!(percent_error(4.0, 4.0), 0.0);
    }

    #[test]
    fn errors_of_5_15_and_25_percent_summarise_by_hand() {
        let stats = ErrorStats::from_signed_errors(&[5.0, -15.0, 25.0]).unwrap();
        assert_eq!(stats.count, 3);
        assert!(close(stats.mean_abs_pct, 15.0));
        // Population sd of 5, 15, 25: sqrt((100 + 0 + 100) / 3).
        assert!(close(stats.sd_abs_pct, (200.0f64 / 3.0).sqrt()));
        assert!(close(stats.median_abs_pct, 15.0));
        assert!(close(stats.share_within_10_pct, 1.0 / 3.0));
        assert!(close(stats.share_within_20_pct, 2.0 / 3.0));
        assert!(close(stats.mean_signed_pct, 5.0));
    }

    #[test]
    fn the_band_edges_count_as_within() {
        let truth = 100.0;
        let errors: Vec<f64> = [110.0, 80.0].iter().map(|&p| percent_error(p, truth)).collect();
        let stats = ErrorStats::from_signed_errors(&errors).unwrap();
        assert_eq!(stats.share_within_10_pct, 0.5);
        assert_eq!(stats.share_within_20_pct, 1.0);
    }

    #[test]
    fn no_errors_give_no_stats_and_one_gives_zero_spread() {
        assert!(ErrorStats::from_signed_errors(&[]).is_none());
        let one = ErrorStats::from_signed_errors(&[-7.0]).unwrap();
        assert_eq!((one.mean_abs_pct, one.sd_abs_pct, one.mean_signed_pct), (7.0, 0.0, -7.0));
    }

    #[test]
    fn medians_take_the_middle_or_the_mean_of_the_middle_two() {
        assert_eq!(median(&[3.0, 1.0, 2.0]), 2.0);
        assert_eq!(median(&[4.0, 1.0, 3.0, 2.0]), 2.5);
        assert_eq!(median(&[7.0]), 7.0);
        let s = sorted(&[1.0, 2.0, 3.0, 4.0, 5.0]);
        assert_eq!((quantile(&s, 0.25), quantile(&s, 0.75)), (Some(2.0), Some(4.0)));
    }

    #[test]
    fn each_photo_is_aggregated_by_median_and_mean_of_its_own_patches() {
        let predictions = vec![
            patch("b/2.jpg", 4.0, 4.4),
            patch("a/1.jpg", 2.0, 1.0),
            patch("a/1.jpg", 2.0, 2.2),
            patch("a/1.jpg", 2.0, 2.3),
            patch("b/2.jpg", 4.0, 3.6),
        ];
        let images = per_image(&predictions).unwrap();
        assert_eq!(images.len(), 2);
        let (a, b) = (&images[0], &images[1]);
        assert_eq!((a.photo.as_str(), a.scene.as_str(), a.patches), ("a/1.jpg", "a", 3));
        assert_eq!(a.median_px_per_mm, 2.2);
        assert!(close(a.mean_px_per_mm, 5.5 / 3.0));
        assert!(close(a.median_error_pct(), 10.0));
        assert_eq!((b.photo.as_str(), b.patches), ("b/2.jpg", 2));
        assert!(close(b.median_px_per_mm, 4.0) && close(b.mean_px_per_mm, 4.0));
    }

    #[test]
    fn the_median_row_shrugs_off_an_outlier_patch_the_mean_row_does_not() {
        let mut predictions: Vec<_> = (0..4).map(|_| patch("s/1.jpg", 2.0, 2.0)).collect();
        predictions.push(patch("s/1.jpg", 2.0, 12.0));
        let table = AccuracyTable::from_predictions(&predictions).unwrap();
        assert_eq!(table.per_patch.count, 5);
        assert_eq!(table.per_image_median.count, 1);
        assert_eq!(table.per_image_median.mean_abs_pct, 0.0);
        assert!(close(table.per_image_mean.mean_abs_pct, 100.0));
        assert!(close(table.per_patch.share_within_10_pct, 0.8));
    }

    #[test]
    fn a_photo_labelled_locally_is_scored_at_the_median_of_its_patches_truths() {
        let predictions = vec![patch("s/1.jpg", 2.0, 2.2), patch("s/1.jpg", 2.5, 2.2), patch("s/1.jpg", 3.5, 2.4)];
        let image = &per_image(&predictions).unwrap()[0];
        assert!(close(image.true_px_per_mm, 2.5) && close(image.median_px_per_mm, 2.2));
        assert!(close(image.median_error_pct(), -12.0));
    }

    #[test]
    fn a_prediction_that_cannot_be_scored_is_named() {
        let err = AccuracyTable::from_predictions(&[patch("s/1.jpg", 0.0, 2.0)]).unwrap_err().to_string();
        assert!(err.starts_with("s/1.jpg:") && err.contains("true_px_per_mm"), "{err}");
        assert!(matches!(AccuracyTable::from_predictions(&[]), Err(EvaluateError::NoPredictions)));
    }

    #[test]
    fn the_no_skill_model_predicts_the_constant_everywhere() {
        let predictions = vec![patch("s/1.jpg", 2.0, 2.1), patch("s/2.jpg", 4.0, 3.9), patch("s/2.jpg", 4.0, 4.0)];
        let table = AccuracyTable::no_skill(&predictions, 3.0).unwrap();
        // Per patch: +50 %, -25 %, -25 %; per image: +50 %, -25 %.
        assert!(close(table.per_patch.mean_abs_pct, 100.0 / 3.0));
        assert!(close(table.per_patch.mean_signed_pct, 0.0));
        assert!(close(table.per_image_median.mean_abs_pct, 37.5));
        assert_eq!(table.per_image_median, table.per_image_mean);
        assert!(AccuracyTable::no_skill(&predictions, 0.0).is_err());
    }

    #[test]
    fn a_report_holds_both_tables_and_the_box_plot_groups() {
        let predictions = vec![patch("s/1.jpg", 2.0, 2.2), patch("s/1.jpg", 2.0, 1.9), patch("s/2.jpg", 4.0, 3.0)];
        let report = AccuracyReport::new(&predictions, 3.0).unwrap();
        assert_eq!(report.images.len(), 2);
        assert!(report.model.per_image_median.mean_abs_pct < report.no_skill.per_image_median.mean_abs_pct);
        let groups = report.abs_error_groups(&predictions);
        assert_eq!(groups.each_ref().map(|(_, e)| e.len()), [3, 2, 2]);
        assert_eq!(groups[1].0, ROW_NAMES[1]);
        assert!(groups.iter().all(|(_, e)| e.iter().all(|&v| v >= 0.0)));
        assert!(close(groups[2].1[1], 25.0));
    }
}
