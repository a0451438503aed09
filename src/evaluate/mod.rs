//! The accuracy report of a trained scale estimator (native only).
//!
//! This module owns everything between "the model has predicted a scale for
//! every test patch" and "here is how good it is": the files those
//! predictions and the per-epoch training metrics live in
//! ([`predictions`], [`metrics`]), the statistics of the thesis's Table 6.1
//! ([`stats`]: absolute percentage error per patch and per image, the image's
//! patches aggregated by median and by mean, beside a no-skill baseline), and
//! the figures of its chapter 6 ([`plot`]: Actual-to-Predicted scatter with
//! 10 % and 20 % bands, loss curves, error box plots). [`write_report`] writes
//! them all into one folder.
//!
//! It takes a list of predictions, not a model, so that it stays plain
//! arithmetic and drawing, testable without a network, and usable on
//! predictions made anywhere (another backend, another program). It is
//! native only because it writes files and embeds a font for its plots.

pub mod at_marker;
mod csv_file;
pub mod metrics;
pub mod plot;
pub mod predictions;
pub mod stats;
mod table;

pub use at_marker::{AtMarkerReport, MarkerPhoto};
pub use metrics::{EpochMetrics, parse_metrics, read_metrics, write_metrics};
pub use predictions::{PatchPrediction, parse_predictions, read_predictions, write_predictions};
pub use stats::{AccuracyReport, AccuracyTable, ErrorStats, ImagePrediction, per_image, percent_error};

use std::path::{Path, PathBuf};

/// Why predictions or metrics could not be read, judged or drawn.
#[derive(Debug, thiserror::Error)]
pub enum EvaluateError {
    #[error("cannot read {}: {source}", path.display())]
    Read { path: PathBuf, source: std::io::Error },
    #[error("cannot write {}: {source}", path.display())]
    Write { path: PathBuf, source: std::io::Error },
    #[error("{}: {reason}", path.display())]
    Csv { path: PathBuf, reason: String },
    #[error("{}, line {line}: {reason}", path.display())]
    BadRow { path: PathBuf, line: u64, reason: String },
    #[error("there are no predictions to evaluate")]
    NoPredictions,
    #[error("{photo}: {reason}")]
    BadPrediction { photo: String, reason: String },
    #[error("the no-skill constant must be a positive number of px/mm, not {0}")]
    BadConstant(f64),
    #[error("cannot draw {}: {reason}", path.display())]
    Plot { path: PathBuf, reason: String },
    #[error("cannot encode {}: {source}", path.display())]
    Encode { path: PathBuf, source: image::ImageError },
}

/// The files [`write_report`] wrote.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ReportFiles {
    /// The tables in markdown: the model's and the no-skill baseline's.
    pub accuracy_md: PathBuf,
    /// The same tables and the per-image results, for programs.
    pub accuracy_json: PathBuf,
    /// Actual-to-Predicted scatter of every patch.
    pub atp_patches: PathBuf,
    /// Actual-to-Predicted scatter of every image (median of its patches).
    pub atp_images: PathBuf,
    /// Train and validation MAPE per epoch, log scale.
    pub loss: PathBuf,
    /// Box plots of the absolute % error per patch and per image.
    pub errors_box: PathBuf,
}

impl ReportFiles {
    fn in_dir(dir: &Path) -> ReportFiles {
        ReportFiles {
            accuracy_md: dir.join("accuracy.md"),
            accuracy_json: dir.join("accuracy.json"),
            atp_patches: dir.join("atp_patches.png"),
            atp_images: dir.join("atp_images.png"),
            loss: dir.join("loss.png"),
            errors_box: dir.join("errors_box.png"),
        }
    }

    /// Every file, in the order above.
    pub fn all(&self) -> [&Path; 6] {
        [&self.accuracy_md, &self.accuracy_json, &self.atp_patches, &self.atp_images, &self.loss, &self.errors_box]
            .map(PathBuf::as_path)
    }
}

/// Writes the whole accuracy report of `predictions` (test patches, as a
/// rule) into `dir`, creating it: the tables beside those of a no-skill
/// model that always predicts `no_skill_constant` (the mean training label),
/// the two Actual-to-Predicted plots, the loss curves of `metrics` (an empty
/// slice draws empty axes) and the error box plots.
pub fn write_report(
    dir: &Path,
    predictions: &[PatchPrediction],
    metrics: &[EpochMetrics],
    no_skill_constant: f64,
) -> Result<ReportFiles, EvaluateError> {
    let report = AccuracyReport::new(predictions, no_skill_constant)?;
    std::fs::create_dir_all(dir).map_err(|source| EvaluateError::Write { path: dir.into(), source })?;
    let files = ReportFiles::in_dir(dir);
    write_atomically(&files.accuracy_md, report.to_markdown().as_bytes())?;
    write_atomically(&files.accuracy_json, report_json(&report).as_bytes())?;
    let patch_points: Vec<_> = predictions.iter().map(|p| (p.true_px_per_mm, p.predicted_px_per_mm)).collect();
    let image_points: Vec<_> = report.images.iter().map(|i| (i.true_px_per_mm, i.median_px_per_mm)).collect();
    plot::plot_atp(&files.atp_patches, "Actual to predicted scale, every patch", &patch_points)?;
    plot::plot_atp(&files.atp_images, "Actual to predicted scale, per image (median of patches)", &image_points)?;
    plot::plot_loss(&files.loss, metrics)?;
    plot::plot_error_boxes(&files.errors_box, &report.abs_error_groups(predictions))?;
    Ok(files)
}

fn report_json(report: &AccuracyReport) -> String {
    // Only finite numbers reach a report (rows are validated), so this cannot fail.
    let mut json = serde_json::to_string_pretty(report).expect("a report of finite numbers serialises");
    json.push('\n');
    json
}

fn write_atomically(path: &Path, bytes: &[u8]) -> Result<(), EvaluateError> {
    crate::fsutil::write_atomically(path, bytes).map_err(|source| EvaluateError::Write { path: path.into(), source })
}

#[cfg(test)]
mod tests {
    use super::*;

    const PNG_SIGNATURE: [u8; 8] = [0x89, b'P', b'N', b'G', 0x0d, 0x0a, 0x1a, 0x0a];

    fn patch(photo: &str, truth: f64, predicted: f64) -> PatchPrediction {
        PatchPrediction {
            photo: photo.into(),
            scene: "s1".into(),
            true_px_per_mm: truth,
            predicted_px_per_mm: predicted,
        }
    }

    fn some_predictions() -> Vec<PatchPrediction> {
        let mut all = Vec::new();
        for (i, truth) in [2.0, 3.0, 4.5, 6.0].into_iter().enumerate() {
            for k in 0..5 {
                let error = (k as f64 - 2.0) * 0.06 + 0.01 * i as f64;
                all.push(patch(&format!("s1/img{i}.jpg"), truth, truth * (1.0 + error)));
            }
        }
        all
    }

    fn some_metrics() -> Vec<EpochMetrics> {
        (1..=12)
            .map(|epoch| EpochMetrics {
                epoch,
                train_mape: 60.0 / epoch as f64,
                validation_mape: 70.0 / (epoch as f64).sqrt(),
                learning_rate: 1e-3,
                seconds: 12.5,
            })
            .collect()
    }

    /// A PNG that decodes, has some size and is not one flat colour.
    fn assert_valid_png(path: &Path) {
        let bytes = std::fs::read(path).unwrap();
        assert!(bytes.starts_with(&PNG_SIGNATURE), "{} is not a PNG", path.display());
        let img = image::load_from_memory_with_format(&bytes, image::ImageFormat::Png).unwrap().to_rgb8();
        assert!(img.width() >= 400 && img.height() >= 300, "{} is too small", path.display());
        let first = img.get_pixel(0, 0);
        assert!(img.pixels().any(|p| p != first), "{} is blank", path.display());
    }

    #[test]
    fn write_report_writes_every_file_and_valid_pngs() {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("report");
        let files = write_report(&out, &some_predictions(), &some_metrics(), 3.8).unwrap();
        for path in files.all() {
            assert!(std::fs::metadata(path).unwrap().len() > 0, "{} is empty", path.display());
        }
        for png in [&files.atp_patches, &files.atp_images, &files.loss, &files.errors_box] {
            assert_valid_png(png);
        }
        let md = std::fs::read_to_string(&files.accuracy_md).unwrap();
        assert!(md.contains("per image (median of patches)") && md.contains("no-skill"), "{md}");
        let json: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&files.accuracy_json).unwrap()).unwrap();
        assert_eq!(json["model"]["per_patch"]["count"], 20);
        assert_eq!(json["images"].as_array().unwrap().len(), 4);
        let leftovers: Vec<_> =
            std::fs::read_dir(&out).unwrap().filter_map(Result::ok).map(|e| e.file_name()).collect();
        assert_eq!(leftovers.len(), 6, "temporary files left behind: {leftovers:?}");
    }

    #[test]
    fn write_report_draws_empty_loss_axes_without_metrics() {
        let dir = tempfile::tempdir().unwrap();
        let files = write_report(dir.path(), &some_predictions(), &[], 3.8).unwrap();
        assert_valid_png(&files.loss);
    }

    #[test]
    fn write_report_refuses_no_predictions_and_writes_nothing() {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("report");
        assert!(matches!(write_report(&out, &[], &[], 3.8), Err(EvaluateError::NoPredictions)));
        assert!(!out.exists());
    }

    #[test]
    fn write_report_refuses_a_meaningless_no_skill_constant() {
        let dir = tempfile::tempdir().unwrap();
        for bad in [0.0, -1.0, f64::NAN] {
            let err = write_report(dir.path(), &some_predictions(), &[], bad).unwrap_err();
            assert!(matches!(err, EvaluateError::BadConstant(_)), "{err}");
        }
    }
}
