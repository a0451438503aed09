//! `lise estimate`: each photo's scale from its background texture, with a
//! trained model — patches away from any marker and the ROIs given, the
//! median of their scales, and the spread.

use anyhow::{Context, Result, bail};
use lise::estimate::{Estimate, EstimateOptions, ScaleField, estimate};
use lise::geometry::Point;
use lise::marker::{DetectorConfig, detect};
use lise::measure::Roi;
use lise::model::{Backend, NetPredictor};
use lise::model_file;
use lise::patches::PatchSpec;
use std::path::{Path, PathBuf};

#[derive(clap::Args)]
pub struct Args {
    /// The model file (`best.lise` of a run, or an exported model).
    #[arg(long)]
    pub model: PathBuf,
    /// Photos to estimate (JPEG or PNG).
    #[arg(required = true)]
    pub photos: Vec<PathBuf>,
    /// One JSON object per line per photo instead of a table.
    #[arg(long)]
    pub json: bool,
    /// JSON file of polygons to keep patches away from (the ROIs): a list of
    /// polygons, each a list of [x, y] image points. Applies to every photo.
    #[arg(long, value_name = "FILE")]
    pub exclude: Option<PathBuf>,
    /// Patches per photo.
    #[arg(long, default_value_t = 50)]
    pub patches: usize,
    /// Seed of the patch placement.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Do not look for markers to keep patches off them.
    #[arg(long)]
    pub no_marker_search: bool,
    /// Backend: cpu, or wgpu / vulkan / cuda in builds with that feature.
    #[arg(long, default_value = "cpu")]
    pub backend: Backend,
}

pub fn run(args: Args) -> Result<()> {
    let device = args.backend.device().map_err(anyhow::Error::msg)?;
    let model = model_file::read(&args.model, &device)?;
    let rois = match &args.exclude {
        Some(path) => read_exclusions(path)?,
        None => Vec::new(),
    };
    let options = EstimateOptions {
        patches: args.patches,
        seed: args.seed,
        patch: PatchSpec { size_px: model.meta.patch_px, out_px: model.meta.network.input_px as u32 },
        ..EstimateOptions::default()
    };
    let input_px = model.meta.network.input_px as u32;
    let mut predictor = NetPredictor::new(&model.net, input_px, device);
    let detector = DetectorConfig::default();
    if !args.json {
        eprintln!("model: {}", model.meta.summary());
        println!(
            "{:<40} {:>9} {:>9} {:>9} {:>9} {:>7}  {}",
            "photo", "px/mm", "mean", "p25", "p75", "patches", "across the photo (a tilt the patches show)"
        );
    }
    let mut failures = 0;
    for path in &args.photos {
        let result = estimate_photo(path, &rois, &options, &detector, !args.no_marker_search, &mut predictor);
        match result {
            Ok((e, _)) if args.json => println!("{}", json_line(path, &e)),
            Ok((e, size)) => println!(
                "{:<40} {:>9.4} {:>9.4} {:>9.4} {:>9.4} {:>7}  {}",
                path.display(),
                e.px_per_mm,
                e.mean,
                e.p25,
                e.p75,
                e.patches,
                across(&e, size)
            ),
            Err(e) => {
                eprintln!("lise: {e:#}");
                failures += 1;
            }
        }
    }
    if failures > 0 {
        bail!("{failures} of {} photos could not be estimated", args.photos.len());
    }
    Ok(())
}

fn estimate_photo(
    path: &Path,
    rois: &[Roi],
    options: &EstimateOptions,
    detector: &DetectorConfig,
    search_markers: bool,
    predictor: &mut NetPredictor,
) -> Result<(Estimate, (u32, u32))> {
    let bytes = std::fs::read(path).with_context(|| format!("cannot read {}", path.display()))?;
    let photo = lise::photo::decode_gray(&bytes).with_context(|| path.display().to_string())?;
    let markers = if search_markers { detect(&photo, detector) } else { Vec::new() };
    let e = estimate(&photo, rois, &markers, options, predictor).with_context(|| path.display().to_string())?;
    Ok((e, photo.dimensions()))
}

/// The scale at the photo's corners by the field its patches fit, when
/// they show a tilt: "2.71–3.90 px/mm"; "flat" otherwise.
fn across(e: &Estimate, (w, h): (u32, u32)) -> String {
    let points: Vec<(Point, f64)> = e.per_patch.iter().map(|p| (p.patch.centre, f64::from(p.px_per_mm))).collect();
    match ScaleField::fit(&points, w, h) {
        Some(field) if field.is_tilted() => {
            let (lo, hi) = field.range_over(w, h);
            format!("{lo:.2}–{hi:.2} px/mm ({:.1} σ)", field.tilt_sigmas)
        }
        _ => "flat".into(),
    }
}

/// The specified output line, fields in this order.
#[derive(serde::Serialize)]
struct JsonLine {
    image: String,
    px_per_mm: f64,
    mean: f64,
    p25: f64,
    p75: f64,
    patches: usize,
}

fn json_line(path: &Path, e: &Estimate) -> String {
    let line = JsonLine {
        image: path.display().to_string(),
        px_per_mm: e.px_per_mm,
        mean: e.mean,
        p25: e.p25,
        p75: e.p75,
        patches: e.patches,
    };
    serde_json::to_string(&line).expect("numbers and a string serialise")
}

/// Polygons from `[[[x, y], ...], ...]`, each as a polygon ROI.
fn read_exclusions(path: &Path) -> Result<Vec<Roi>> {
    let text = std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
    let polygons: Vec<Vec<[f64; 2]>> = serde_json::from_str(&text)
        .with_context(|| format!("{}: expected a list of polygons, each a list of [x, y] points", path.display()))?;
    polygons
        .into_iter()
        .enumerate()
        .map(|(i, points)| {
            if points.len() < 3 || points.iter().flatten().any(|v| !v.is_finite()) {
                bail!("{}: polygon {i} needs at least 3 finite points", path.display());
            }
            Ok(Roi::Polygon { points: points.into_iter().map(|[x, y]| Point::new(x, y)).collect() })
        })
        .collect()
}
