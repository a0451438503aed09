//! `lise evaluate`: a model's accuracy on the held-out test scenes of its
//! dataset — the thesis's Table 6.1 beside a no-skill baseline, and the
//! Actual-to-Predicted, loss and error plots.

use anyhow::{Context, Result};
use lise::dataset::{Manifest, Split};
use lise::evaluate::{
    AccuracyReport, AtMarkerReport, MarkerPhoto, PatchPrediction, read_metrics, write_predictions, write_report,
};
use lise::geometry::Point;
use lise::model::Backend;
use lise::model_file::{self, TestError};
use lise::train::predict_split;
use std::collections::BTreeMap;
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct Args {
    /// The model file to evaluate (e.g. a run's `best.lise`).
    #[arg(long)]
    pub model: PathBuf,
    /// The dataset folder written by `lise patches`; its test split is used.
    #[arg(long, default_value = "patches")]
    pub patches: PathBuf,
    /// Training metrics to plot (default: `metrics.csv` beside the model, if any).
    #[arg(long)]
    pub metrics: Option<PathBuf>,
    /// Report folder: accuracy.md/.json, predictions.csv and the PNG plots.
    #[arg(long)]
    pub out: PathBuf,
    /// Also record the test error in the model file's metadata.
    #[arg(long)]
    pub record: bool,
    /// Backend: cpu, or wgpu / vulkan / cuda in builds with that feature.
    #[arg(long, default_value = "cpu")]
    pub backend: Backend,
}

pub fn run(args: Args) -> Result<()> {
    let device = args.backend.device().map_err(anyhow::Error::msg)?;
    let model = model_file::read(&args.model, &device)?;
    if let Some(warning) = model.integrity_warning(&args.model.display().to_string()) {
        eprintln!("lise: warning: {warning}");
    }
    let manifest = Manifest::read(&args.patches.join("manifest.json"))?;
    if manifest.out_px as usize != model.meta.network.input_px {
        anyhow::bail!(
            "{} reads {} px inputs but the patches in {} are {} px",
            args.model.display(),
            model.meta.network.input_px,
            args.patches.display(),
            manifest.out_px
        );
    }
    let predictions = predict_split(&model.net, &manifest, &args.patches, Split::Test, &device)?;
    let metrics_path = args.metrics.clone().or_else(|| args.model.parent().map(|d| d.join("metrics.csv")));
    let metrics = match metrics_path.filter(|p| p.exists()) {
        Some(path) => read_metrics(&path)?,
        None => Vec::new(),
    };
    let baseline = mean_training_label(&manifest);
    std::fs::create_dir_all(&args.out).with_context(|| format!("cannot create {}", args.out.display()))?;
    write_predictions(&args.out.join("predictions.csv"), &predictions)?;
    let files = write_report(&args.out, &predictions, &metrics, baseline)?;
    let report = AccuracyReport::new(&predictions, baseline)?;
    println!("{}", model.meta.summary());
    println!("{}", report.to_markdown());
    if let Some(at_marker) = AtMarkerReport::new(&marker_photos(&manifest, &predictions)) {
        let md = at_marker.to_markdown();
        println!("{md}");
        let mut text = std::fs::read_to_string(&files.accuracy_md).unwrap_or_default();
        text.push('\n');
        text.push_str(&md);
        lise::fsutil::write_atomically(&files.accuracy_md, text.as_bytes())
            .with_context(|| format!("cannot write {}", files.accuracy_md.display()))?;
        let json = serde_json::to_string_pretty(&at_marker)? + "\n";
        let path = args.out.join("at_marker.json");
        lise::fsutil::write_atomically(&path, json.as_bytes())
            .with_context(|| format!("cannot write {}", path.display()))?;
    }
    eprintln!("report: {}", files.accuracy_md.display());
    if args.record {
        record_test_error(&args.model, &report)?;
    }
    Ok(())
}

/// The test photos whose marker is known, each with its patches' centres
/// and predictions (which come in the manifest's order of test patches).
fn marker_photos(manifest: &Manifest, predictions: &[PatchPrediction]) -> Vec<MarkerPhoto> {
    let mut by_photo: BTreeMap<&str, Vec<(Point, f64)>> = BTreeMap::new();
    for ((_, patch), prediction) in manifest.patches_of(Split::Test).zip(predictions) {
        debug_assert_eq!(patch.photo, prediction.photo);
        by_photo.entry(&patch.photo).or_default().push((patch.centre, prediction.predicted_px_per_mm));
    }
    manifest
        .photos
        .iter()
        .filter_map(|entry| {
            Some(MarkerPhoto {
                photo: entry.path.clone(),
                width: entry.width,
                height: entry.height,
                marker_centre: entry.marker_centre?,
                marker_px_per_mm: entry.px_per_mm,
                patches: by_photo.remove(entry.path.as_str())?,
            })
        })
        .collect()
}

/// The constant a model without skill would predict: the mean training label.
fn mean_training_label(manifest: &Manifest) -> f64 {
    let labels: Vec<f64> = manifest.patches_of(Split::Train).map(|(_, p)| p.label_px_per_mm).collect();
    labels.iter().sum::<f64>() / labels.len().max(1) as f64
}

fn record_test_error(path: &std::path::Path, report: &AccuracyReport) -> Result<()> {
    let name = path.display().to_string();
    let bytes = lise::fsutil::read_file(path, lise::fsutil::MAX_MODEL_FILE_BYTES)
        .with_context(|| format!("cannot read {name}"))?;
    let mut meta = model_file::read_meta(&bytes, &name)?;
    let row = &report.model.per_image_median;
    meta.test_error = Some(TestError {
        images: row.count,
        median_aggregated_mean: row.mean_abs_pct,
        median_aggregated_median: row.median_abs_pct,
        within_10_percent: row.share_within_10_pct,
        within_20_percent: row.share_within_20_pct,
    });
    let updated = model_file::replace_meta(&bytes, &name, &meta)?;
    lise::fsutil::write_atomically(path, &updated).with_context(|| format!("cannot write {name}"))?;
    eprintln!("recorded the test error in {name}");
    Ok(())
}
