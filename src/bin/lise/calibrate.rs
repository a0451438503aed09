//! `lise calibrate`: sets a model file's output scale from its dataset's
//! validation patches (see `ModelMeta::output_scale`), then estimates each
//! validation photo as `lise estimate` would and keeps how far those
//! estimates were from the truth (`ModelMeta::reliability`), which every
//! later estimate's interval is scaled by.

use super::estimate::{EstimateFlags, estimate_photo};
use crate::ranges::within;
use anyhow::{Context, Result, bail};
use lise::dataset::cut::photo_path;
use lise::dataset::{Manifest, Split};
use lise::estimate::Reliability;
use lise::estimate::confidence::{COVERAGE, Outcome};
use lise::marker::DetectorConfig;
use lise::model::{Backend, NetPredictor};
use lise::model_file::{self, calibration_factor};
use lise::train::{PatchSet, predict};
use std::path::{Path, PathBuf};

#[derive(clap::Args)]
pub struct Args {
    /// The model file, rewritten in place with its new output scale.
    #[arg(long)]
    pub model: PathBuf,
    /// The dataset folder written by `lise patches`; its validation split is used (never the test split).
    #[arg(long, default_value = "patches")]
    pub patches: PathBuf,
    /// Folder the manifest's relative photo paths start from (default: the current folder).
    #[arg(long, value_name = "DIR")]
    pub photos_from: Option<PathBuf>,
    /// Patches per validation photo, as `lise estimate --patches` will take (1–1000).
    #[arg(long, default_value_t = 50, value_name = "N", value_parser = within(1usize, 1000))]
    pub photo_patches: usize,
    /// How the validation photos are estimated: as `lise estimate` will be.
    #[command(flatten)]
    pub estimate: EstimateFlags,
    /// Backend: cpu, or wgpu / vulkan / cuda in builds with that feature.
    #[arg(long, default_value = "cpu")]
    pub backend: Backend,
}

pub fn run(args: Args) -> Result<()> {
    let device = args.backend.device().map_err(anyhow::Error::msg)?;
    let how = Calibration { photos_from: args.photos_from, photo_patches: args.photo_patches, estimate: args.estimate };
    calibrate(&args.model, &args.patches, &how, device)
}

/// How the validation photos are estimated when a model is calibrated.
pub struct Calibration {
    pub photos_from: Option<PathBuf>,
    pub photo_patches: usize,
    pub estimate: EstimateFlags,
}

impl Default for Calibration {
    /// As `lise calibrate` does by default.
    fn default() -> Self {
        Calibration { photos_from: None, photo_patches: 50, estimate: EstimateFlags::default() }
    }
}

/// Rewrites `model` with the output scale its validation patches in
/// `patches` ask for, and the reliability of its estimates of their photos.
pub fn calibrate(model: &Path, patches: &Path, how: &Calibration, device: burn::tensor::Device) -> Result<()> {
    let name = model.display().to_string();
    let bytes = lise::fsutil::read_file(model, lise::fsutil::MAX_MODEL_FILE_BYTES)
        .with_context(|| format!("cannot read {name}"))?;
    let loaded = model_file::from_bytes(&bytes, &name, &device)?;
    let manifest = Manifest::read(&patches.join("manifest.json"))?;
    if manifest.out_px as usize != loaded.meta.network.input_px {
        bail!(
            "{name} reads {} px inputs but the patches in {} are {} px",
            loaded.meta.network.input_px,
            patches.display(),
            manifest.out_px
        );
    }
    let set = PatchSet::load(&manifest, patches, Split::Validation)?;
    if set.is_empty() {
        bail!("{} has no validation patches to calibrate on", patches.display());
    }
    let net = loaded.net.with_output_scale(1.0);
    let raw = predict(&net, &set, &device);
    let labels: Vec<f64> = set.labels.iter().map(|&l| f64::from(l)).collect();
    let factor = calibration_factor(&raw, &labels).context("no usable validation prediction")?;
    if !(0.5..=2.0).contains(&factor) {
        let (way, times) = if factor > 1.0 { ("low", factor) } else { ("high", 1.0 / factor) };
        bail!(
            "{name} reads the validation patches of {} {times:.3}× too {way} (the median of label / prediction): \
             a calibration corrects up to 2×, so this model has not learnt these photos' scales; train it on them",
            patches.display()
        );
    }
    let mut meta = loaded.meta;
    let was = meta.output_scale;
    meta.output_scale = factor;
    let net = net.with_output_scale(factor);
    meta.reliability = fit_reliability(how, &manifest, &net, &meta, device.clone())?;
    let rewritten = model_file::replace_meta(&bytes, &name, &meta)?;
    lise::fsutil::write_atomically(model, &rewritten).with_context(|| format!("cannot write {name}"))?;
    println!(
        "{name}: output scale {was:.4} → {factor:.4}; on {} validation patches the bias is {:+.2} % → {:+.2} %, MAPE {:.2} % → {:.2} %",
        raw.len(),
        bias(&raw, &labels, 1.0),
        bias(&raw, &labels, factor),
        mape(&raw, &labels, 1.0),
        mape(&raw, &labels, factor)
    );
    Ok(())
}

/// The reliability of `net`'s photo estimates on the manifest's validation
/// photos, each against its marker's scale; `None` (said on stderr) when
/// too few photos could be estimated.
fn fit_reliability(
    how: &Calibration,
    manifest: &Manifest,
    net: &lise::model::ScaleNet,
    meta: &model_file::ModelMeta,
    device: burn::tensor::Device,
) -> Result<Option<Reliability>> {
    let options = how.estimate.options(how.photo_patches, meta);
    let mut predictor = NetPredictor::new(net, meta.network.input_px as u32, device);
    let detector = DetectorConfig::default();
    let photos: Vec<_> = manifest.photos.iter().filter(|p| p.split == Split::Validation).collect();
    let mut outcomes = Vec::new();
    for photo in &photos {
        let path = photo_path(how.photos_from.as_deref(), &photo.path);
        match estimate_photo(&path, &[], &options, &detector, true, &mut predictor) {
            Ok((e, _)) => outcomes.push(Outcome::of(&e, photo.px_per_mm)),
            Err(e) => eprintln!("lise: {} (left out of the interval's calibration)", crate::report::once(e.as_ref())),
        }
    }
    let Some(reliability) = Reliability::fit(&outcomes, COVERAGE) else {
        eprintln!(
            "lise: only {} validation photos could be estimated, too few to calibrate the interval; estimates will \
             say so",
            outcomes.len()
        );
        return Ok(None);
    };
    let errors: Vec<f64> = outcomes.iter().map(|o| 100.0 * (o.estimate / o.truth - 1.0).abs()).collect();
    println!(
        "interval: fitted on {} validation photos ({} patches each, mean error {:.2} %): the truth lies within \
         ×exp({:+.2}…{:+.2} · s/√n) of an estimate {:.0} % of the time",
        reliability.photos,
        options.patches,
        errors.iter().sum::<f64>() / errors.len().max(1) as f64,
        reliability.lower,
        reliability.upper,
        100.0 * reliability.coverage
    );
    Ok(Some(reliability))
}

fn bias(predicted: &[f64], labels: &[f64], factor: f64) -> f64 {
    let n = predicted.len().max(1) as f64;
    predicted.iter().zip(labels).map(|(p, l)| 100.0 * (p * factor - l) / l).sum::<f64>() / n
}

fn mape(predicted: &[f64], labels: &[f64], factor: f64) -> f64 {
    let n = predicted.len().max(1) as f64;
    predicted.iter().zip(labels).map(|(p, l)| 100.0 * (p * factor - l).abs() / l).sum::<f64>() / n
}
