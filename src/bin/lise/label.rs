//! `lise label`: every photo of a survey labelled with its scale from its marker.

use crate::ranges::within;
use anyhow::{Context, Result, bail};
use indicatif::{ProgressBar, ProgressStyle};
use lise::marker::DetectorConfig;
use lise::survey::{CSV_HEADER, Label, LabelStatus, LabelSummary, Survey, SurveyPhoto, label_photo, list_survey};
use rayon::prelude::*;
use std::path::{Path, PathBuf};

#[derive(clap::Args)]
pub struct Args {
    /// Survey folder: one sub-folder per scene, photos (jpg/jpeg/png, any case) inside.
    pub root: PathBuf,
    /// Printed side of the marker's black square, in millimetres (1–10000).
    #[arg(long, value_name = "MM", value_parser = within(1.0, 10_000.0))]
    pub marker_mm: f64,
    /// Dictionary of the marker (default: search the common ones).
    #[arg(long = "dictionary", short = 'd', value_name = "D")]
    pub dictionaries: Vec<String>,
    /// Where to write the CSV (one row per photo).
    #[arg(long, default_value = "labels.csv")]
    pub out: PathBuf,
    /// Smallest marker side in pixels to search for (4–10000).
    #[arg(long, default_value_t = 16.0, value_name = "PX", value_parser = within(4.0, 10_000.0))]
    pub min_side: f64,
}

/// Photos decoded at the same time.
const PHOTOS_AT_ONCE: usize = 4;

pub fn run(args: Args) -> Result<()> {
    let cfg = super::detect::detector_config(&args.dictionaries, args.min_side, true)?;
    lise::fsutil::check_writable_file(&args.out).with_context(|| format!("cannot write {}", args.out.display()))?;
    let survey =
        list_survey(&args.root).with_context(|| format!("cannot read survey folder {}", args.root.display()))?;
    super::detect::refuse_names(
        &survey.not_utf8,
        "photo or scene names",
        "labels.csv and the patch manifest store paths as UTF-8 text",
    )?;
    say_left_out(&survey);
    for stray in &survey.outside_scenes {
        eprintln!("lise: skipped {}: photos must sit in a scene folder (<root>/<scene>/<photo>)", stray.display());
    }
    if survey.photos.is_empty() {
        bail!("no photos (jpg, jpeg, png) in scene folders under {}", args.root.display());
    }
    let labels = label_photos(&survey.photos, args.marker_mm, &cfg);
    write_csv(&args.out, &labels)?;
    for l in labels.iter().filter(|l| l.status != LabelStatus::Ok) {
        eprintln!("lise: {} not labelled ({}): {}", l.photo.path.display(), l.status, l.reason);
    }
    let s = LabelSummary::of(&labels);
    let scenes: std::collections::BTreeSet<&str> = labels.iter().map(|l| l.photo.scene.as_str()).collect();
    let left_out = match survey.left_out.len() + survey.outside_scenes.len() + survey.unreadable_scenes.len() {
        0 => String::new(),
        n => format!("; {n} entries left out (named above)"),
    };
    println!(
        "{} photos in {} scenes: {} labelled, {} no marker, {} several markers, {} implausible, {} unreadable{left_out}; \
         written to {}",
        s.total(),
        scenes.len(),
        s.ok,
        s.no_marker,
        s.several_markers,
        s.implausible,
        s.unreadable,
        args.out.display()
    );
    Ok(())
}

/// Names on stderr the entries of `survey` that cannot be labelled and the
/// scene folders that cannot be read, each with its reason.
pub fn say_left_out(survey: &Survey) {
    for (entry, reason) in &survey.left_out {
        eprintln!("lise: left out {}: {reason}", entry.display());
    }
    for (scene, reason) in &survey.unreadable_scenes {
        eprintln!("lise: skipped scene folder {}: cannot be read ({reason})", scene.display());
    }
}

/// Labels each photo from its marker, with a progress bar. Each photo
/// being labelled holds its decoded copy and pyramid (~150 MB at 20 MP): at
/// most PHOTOS_AT_ONCE at a time, each detected in parallel.
pub fn label_photos(photos: &[SurveyPhoto], marker_mm: f64, cfg: &DetectorConfig) -> Vec<Label> {
    let bar = ProgressBar::new(photos.len() as u64).with_style(
        ProgressStyle::with_template("{bar:40} {pos}/{len} photos  {elapsed} (eta {eta})  {msg}")
            .expect("valid template"),
    );
    let photos_at_once = rayon::current_num_threads().min(PHOTOS_AT_ONCE);
    let labels = photos
        .par_iter()
        .with_min_len(photos.len().div_ceil(photos_at_once).max(1))
        .map(|p| {
            let label = label_photo(p, marker_mm, cfg);
            bar.inc(1);
            label
        })
        .collect();
    bar.finish_and_clear();
    labels
}

/// Writes the CSV atomically, so an interrupted run never leaves a
/// half-written `labels.csv`.
pub fn write_csv(out: &Path, labels: &[Label]) -> Result<()> {
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record(CSV_HEADER)?;
    for l in labels {
        w.write_record(l.csv_record())?;
    }
    let bytes = w.into_inner().context("cannot serialise the labels")?;
    lise::fsutil::write_atomically(out, &bytes).with_context(|| format!("cannot write {}", out.display()))
}
