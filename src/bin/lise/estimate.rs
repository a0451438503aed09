//! `lise estimate`: each photo's scale from its background texture, with a
//! trained model — patches away from any marker and the ROIs given, each
//! read at several sizes, the median of their scales, the spread, the
//! interval the model's calibration gives and warnings where the photo is
//! unlike its validation photos.

use crate::ranges::within;
use anyhow::{Context, Result, bail};
use indicatif::{ProgressBar, ProgressStyle};
use lise::estimate::{Confidence, Estimate, EstimateOptions, Views, estimate, judge};
use lise::geometry::Point;
use lise::marker::{DetectorConfig, detect};
use lise::measure::Roi;
use lise::measure::ScaleField;
use lise::model::{Backend, NetPredictor};
use lise::model_file;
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
    /// Patches per photo (1–1000).
    #[arg(long, default_value_t = 50, value_parser = within(1usize, 1000))]
    pub patches: usize,
    #[command(flatten)]
    pub flags: EstimateFlags,
    /// Do not look for markers to keep patches off them.
    #[arg(long)]
    pub no_marker_search: bool,
    /// Read and search each photo only once the previous one is estimated, instead of while the network runs on
    /// it: one photo in memory at a time instead of two, and slower.
    #[arg(long)]
    pub one_at_a_time: bool,
    /// Backend: cpu, or wgpu / vulkan / cuda in builds with that feature.
    #[arg(long, default_value = "cpu")]
    pub backend: Backend,
}

/// How each photo's patches are placed and read (the patch count is the caller's flag).
#[derive(clap::Args)]
pub struct EstimateFlags {
    /// Seed of the patch placement.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Sizes each patch is read at (test-time zoom; 1: the trained size only; 1–9).
    #[arg(long, default_value_t = Views::default().zooms, value_parser = within(1u32, 9))]
    pub zooms: u32,
    /// The largest size as a multiple of the trained patch (and its inverse the smallest; 1–4).
    #[arg(long, default_value_t = Views::default().zoom_span, value_parser = within(1.0, 4.0))]
    pub zoom_span: f64,
    /// Read each size mirrored as well.
    #[arg(long, default_value_t = Views::default().mirror, action = clap::ArgAction::Set, value_name = "BOOL")]
    pub mirror: bool,
}

impl Default for EstimateFlags {
    /// The flags' defaults.
    fn default() -> Self {
        let views = Views::default();
        EstimateFlags { seed: 1, zooms: views.zooms, zoom_span: views.zoom_span, mirror: views.mirror }
    }
}

impl EstimateFlags {
    /// The estimator's options for `patches` patches per photo with a
    /// model with `meta`: the patch size is the model's.
    pub fn options(&self, patches: usize, meta: &model_file::ModelMeta) -> EstimateOptions {
        EstimateOptions {
            patches,
            seed: self.seed,
            patch: meta.patch_spec(),
            views: Views { zooms: self.zooms, zoom_span: self.zoom_span, mirror: self.mirror },
            ..EstimateOptions::default()
        }
    }
}

pub fn run(args: Args) -> Result<()> {
    super::detect::refuse_names_that_are_not_utf8(&args.photos)?;
    let device = args.backend.device().map_err(anyhow::Error::msg)?;
    let model = model_file::read(&args.model, &device)?;
    if let Some(warning) = model.integrity_warning(&args.model.display().to_string()) {
        eprintln!("lise: warning: {warning}");
    }
    let rois = match &args.exclude {
        Some(path) => read_exclusions(path)?,
        None => Vec::new(),
    };
    let options = args.flags.options(args.patches, &model.meta);
    let input_px = model.meta.network.input_px as u32;
    let mut predictor = NetPredictor::new(&model.net, input_px, device);
    let detector = DetectorConfig::default();
    if !args.json {
        eprintln!("model: {}", model.meta.summary());
        println!(
            "{:<40} {:>9} {:>19} {:>9} {:>9} {:>9} {:>7}  across the photo (a tilt the patches show)",
            "photo", "px/mm", "interval", "mean", "p25", "p75", "patches"
        );
    }
    let search_markers = !args.no_marker_search;
    let bar = photos_bar(args.photos.len());
    let mut failures = 0;
    let mut report = |path: &Path, prepared: Result<Prepared>| {
        let result = prepared.and_then(|p| estimate_prepared(path, p, &rois, &options, &mut predictor));
        bar.inc(1);
        match result.map(|(e, size)| (judge(&e, model.meta.limits(), options.patches), e, size)) {
            Ok((c, e, _)) if args.json => bar.suspend(|| println!("{}", json_line(path, &e, &c))),
            Ok((c, e, size)) => {
                bar.suspend(|| println!("{}", table_line(path, &e, &c, size)));
                for warning in &c.warnings {
                    bar.suspend(|| eprintln!("lise: {}: warning: {warning}", path.display()));
                }
            }
            Err(e) => {
                bar.suspend(|| eprintln!("lise: {}", crate::report::once(e.as_ref())));
                failures += 1;
            }
        }
    };
    if args.one_at_a_time {
        for path in &args.photos {
            report(path, prepare(path, &detector, search_markers));
        }
    } else {
        // The next photo is read, decoded and searched for markers on a
        // thread of its own while the network reads this one's patches:
        // decoding is serial, and the network's kernels would leave the
        // other core idle for it.
        std::thread::scope(|scope| {
            let (next, prepared) = std::sync::mpsc::sync_channel(1);
            let photos = &args.photos;
            let detector = &detector;
            scope.spawn(move || {
                for path in photos {
                    if next.send(prepare(path, detector, search_markers)).is_err() {
                        break;
                    }
                }
            });
            for (path, photo) in args.photos.iter().zip(prepared) {
                report(path, photo);
            }
        });
    }
    bar.finish_and_clear();
    if failures > 0 {
        bail!("{failures} of {} photos could not be estimated", args.photos.len());
    }
    Ok(())
}

/// A progress bar over several photos on a terminal's stderr; hidden for one
/// photo, and by indicatif wherever stderr is not a terminal.
fn photos_bar(photos: usize) -> ProgressBar {
    if photos < 2 {
        return ProgressBar::hidden();
    }
    ProgressBar::new(photos as u64).with_style(
        ProgressStyle::with_template("{bar:40} {pos}/{len} photos  {per_sec}  {elapsed} (eta {eta})")
            .expect("valid template"),
    )
}

fn table_line(path: &Path, e: &Estimate, c: &Confidence, size: (u32, u32)) -> String {
    format!(
        "{:<40} {:>9.4} {:>19} {:>9.4} {:>9.4} {:>9.4} {:>7}  {}",
        path.display(),
        e.px_per_mm,
        interval_text(c),
        e.mean,
        e.p25,
        e.p75,
        e.patches,
        across(e, size)
    )
}

/// "3.812–4.207 (80 %)", or "(quartiles)" when uncalibrated.
fn interval_text(c: &Confidence) -> String {
    let [lo, hi] = c.interval;
    match c.coverage {
        Some(p) => format!("{lo:.3}–{hi:.3} ({:.0} %)", 100.0 * p),
        None => format!("{lo:.3}–{hi:.3} (quartiles)"),
    }
}

/// A photo read, decoded and searched for markers: what the network's part
/// of an estimate starts from.
pub struct Prepared {
    photo: image::GrayImage,
    markers: Vec<lise::marker::Detection>,
}

pub fn prepare(path: &Path, detector: &DetectorConfig, search_markers: bool) -> Result<Prepared> {
    let bytes = lise::fsutil::read_file(path, lise::fsutil::MAX_PHOTO_FILE_BYTES)
        .with_context(|| format!("cannot read {}", path.display()))?;
    let photo = lise::photo::decode_gray(&bytes).with_context(|| path.display().to_string())?;
    let markers = if search_markers { detect(&photo, detector) } else { Vec::new() };
    Ok(Prepared { photo, markers })
}

fn estimate_prepared(
    path: &Path,
    prepared: Prepared,
    rois: &[Roi],
    options: &EstimateOptions,
    predictor: &mut NetPredictor,
) -> Result<(Estimate, (u32, u32))> {
    let Prepared { photo, markers } = prepared;
    let e = estimate(&photo, rois, &markers, options, predictor).with_context(|| path.display().to_string())?;
    Ok((e, photo.dimensions()))
}

pub fn estimate_photo(
    path: &Path,
    rois: &[Roi],
    options: &EstimateOptions,
    detector: &DetectorConfig,
    search_markers: bool,
    predictor: &mut NetPredictor,
) -> Result<(Estimate, (u32, u32))> {
    estimate_prepared(path, prepare(path, detector, search_markers)?, rois, options, predictor)
}

/// The scale at the photo's corners by the field its patches fit, when
/// they show a tilt: "2.71–3.90 px/mm"; "flat" otherwise.
fn across(e: &Estimate, (w, h): (u32, u32)) -> String {
    let points: Vec<(Point, f64)> = e.per_patch.iter().map(|p| (p.patch.centre, f64::from(p.px_per_mm))).collect();
    match ScaleField::tilt_shown(&points, w, h) {
        Some(field) => {
            let (lo, hi) = field.range_over(w, h);
            format!("{lo:.2}–{hi:.2} px/mm ({:.1} σ)", field.tilt_sigmas)
        }
        None => "flat".into(),
    }
}

/// The specified output line, fields in this order.
#[derive(serde::Serialize)]
struct JsonLine<'a> {
    image: String,
    px_per_mm: f64,
    mean: f64,
    p25: f64,
    p75: f64,
    patches: usize,
    trimmed_mean: f64,
    /// Lower and upper px/mm; `coverage` the share of photos like the
    /// validation ones it holds the truth for (null: the quartiles, uncalibrated).
    interval: [f64; 2],
    coverage: Option<f64>,
    warnings: &'a [String],
}

fn json_line(path: &Path, e: &Estimate, c: &Confidence) -> String {
    let line = JsonLine {
        image: path.display().to_string(),
        px_per_mm: e.px_per_mm,
        mean: e.mean,
        p25: e.p25,
        p75: e.p75,
        patches: e.patches,
        trimmed_mean: e.trimmed_mean,
        interval: c.interval,
        coverage: c.coverage,
        warnings: &c.warnings,
    };
    serde_json::to_string(&line).expect("numbers and a string serialise")
}

/// Polygons from `[[[x, y], ...], ...]`, each as a polygon ROI.
fn read_exclusions(path: &Path) -> Result<Vec<Roi>> {
    let bytes = lise::fsutil::read_file(path, lise::fsutil::MAX_TEXT_FILE_BYTES)
        .with_context(|| format!("cannot read {}", path.display()))?;
    let text = String::from_utf8(bytes).with_context(|| format!("{}: not UTF-8 text", path.display()))?;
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
