//! `lise patches`: a labelled survey to a patch dataset — the manifest of
//! every patch (balanced by scale, split by scene) and, unless asked not to,
//! the patch images themselves.

use crate::ranges::within;
use anyhow::{Context, Result, bail};
use indicatif::{ProgressBar, ProgressStyle};
use lise::dataset::cut::write_patch_images;
use lise::dataset::{BinSpacing, DatasetConfig, Manifest, PatchLabel, PatchSizeRule, plan_dataset, read_labels};
use std::path::{Path, PathBuf};

#[derive(clap::Args)]
pub struct Args {
    /// The labels CSV written by `lise label`.
    #[arg(long, default_value = "labels.csv")]
    pub labels: PathBuf,
    /// Output folder: `manifest.json`, and the patches as `<split>/<index>.png`.
    #[arg(long, default_value = "patches")]
    pub out: PathBuf,
    /// Folder that relative photo paths in the labels are taken from
    /// (default: the current folder, where `lise label` ran).
    #[arg(long, value_name = "DIR")]
    pub photos_from: Option<PathBuf>,
    /// Seed of the split, the shares and every patch.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Patch side in source pixels; default: the largest that fits beside
    /// the marker in the closest photo (the method's rule), with headroom (8–10000).
    #[arg(long, value_name = "PX", value_parser = within(8.0, 10_000.0))]
    pub patch_px: Option<f64>,
    /// Side of the cut patches, the network input, in pixels (32–1024, the inputs `lise train` takes).
    #[arg(long, default_value_t = 299, value_name = "PX", value_parser = within(32u32, 1024))]
    pub out_px: u32,
    /// How the 10 scale bins divide the photos' range: log (bins of equal
    /// ratio) or linear (of equal width, as the method's authors binned).
    #[arg(long, value_enum, default_value_t = BinSpacing::default(), hide_possible_values = true)]
    pub bin_spacing: BinSpacing,
    /// Training patches per scale bin (every bin gets exactly this many; 1–20000).
    #[arg(long, default_value_t = 400, value_name = "N", value_parser = within(1usize, 20_000))]
    pub train_per_bin: usize,
    /// Validation patches per scale bin (1–20000).
    #[arg(long, default_value_t = 100, value_name = "N", value_parser = within(1usize, 20_000))]
    pub validation_per_bin: usize,
    /// Test patches per held-out photo (1–1000).
    #[arg(long, default_value_t = 50, value_name = "N", value_parser = within(1usize, 1000))]
    pub test_per_photo: usize,
    /// No zoom augmentation of training patches.
    #[arg(long)]
    pub no_zoom: bool,
    /// Label every patch with its photo's scale read at the marker, as the
    /// method's authors did, instead of the surface's scale where the patch
    /// lies (which the marker's perspective gives, and which differs across
    /// a photo taken at a tilt).
    #[arg(long)]
    pub photo_labels: bool,
    /// Write the manifest only (the patches can be cut from it later).
    #[arg(long)]
    pub manifest_only: bool,
}

pub fn run(args: Args) -> Result<()> {
    let defaults = DatasetConfig::default();
    let cfg = DatasetConfig {
        seed: args.seed,
        patch_size: match args.patch_px {
            Some(px) => PatchSizeRule::Fixed { px },
            None => defaults.patch_size,
        },
        out_px: args.out_px,
        bin_spacing: args.bin_spacing,
        train_patches_per_bin: args.train_per_bin,
        validation_patches_per_bin: args.validation_per_bin,
        test_patches_per_photo: args.test_per_photo,
        zoom: if args.no_zoom { None } else { defaults.zoom },
        patch_label: if args.photo_labels { PatchLabel::Photo } else { PatchLabel::Local },
        ..defaults
    };
    let manifest = plan(&args.labels, &cfg, &args.out)?;
    if args.manifest_only {
        return Ok(());
    }
    cut(&manifest, args.photos_from.as_deref(), &args.out)
}

/// Plans the dataset of the photos in `labels` and writes its manifest into
/// `out`, saying how the patch size was chosen and how the bins filled.
pub fn plan(labels: &Path, cfg: &DatasetConfig, out: &Path) -> Result<Manifest> {
    let manifest = plan_from(labels, cfg)?;
    write_manifest(&manifest, out)?;
    Ok(manifest)
}

/// Plans the dataset of the photos in `labels`, naming those left out.
pub fn plan_from(labels: &Path, cfg: &DatasetConfig) -> Result<Manifest> {
    let rows = read_labels(labels)?;
    let mut manifest =
        plan_dataset(&rows, cfg).with_context(|| format!("planning patches from {}", labels.display()))?;
    manifest.labels_file = Some(labels.display().to_string());
    for skipped in &manifest.skipped {
        eprintln!("lise: {} not used ({}): {}", skipped.path, skipped.status, skipped.reason);
    }
    Ok(manifest)
}

/// Writes `manifest` into `out`, saying how the patch size was chosen and
/// how the bins filled.
pub fn write_manifest(manifest: &Manifest, out: &Path) -> Result<()> {
    std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
    let manifest_path = out.join("manifest.json");
    manifest.write(&manifest_path)?;
    println!("{}", manifest.patch_size_note);
    println!("{}", manifest.balance);
    println!(
        "{} patches from {} photos planned; manifest written to {}",
        manifest.patches.len(),
        manifest.photos.len(),
        manifest_path.display()
    );
    Ok(())
}

/// Cuts the manifest's patches into `out`, with a progress bar.
pub fn cut(manifest: &Manifest, photos_from: Option<&Path>, out: &Path) -> Result<()> {
    if manifest.patches.is_empty() {
        bail!("no patches to cut");
    }
    let bar = ProgressBar::new(manifest.patches.len() as u64).with_style(
        ProgressStyle::with_template("{bar:40} {pos}/{len} patches  {elapsed} (eta {eta})").expect("valid template"),
    );
    let summary = write_patch_images(manifest, photos_from, out, &|n| bar.inc(n as u64))?;
    bar.finish_and_clear();
    println!("{} patches cut from {} photos into {}", summary.patches, summary.photos, out.display());
    Ok(())
}
