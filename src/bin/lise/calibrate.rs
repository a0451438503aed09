//! `lise calibrate`: sets a model file's output scale from its dataset's
//! validation patches (see `ModelMeta::output_scale`), for a model trained
//! before `lise train` did so itself, or checks the one it has.

use anyhow::{Context, Result, bail};
use lise::dataset::{Manifest, Split};
use lise::model::Backend;
use lise::model_file::{self, calibration_factor};
use lise::train::{PatchSet, predict};
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct Args {
    /// The model file, rewritten in place with its new output scale.
    #[arg(long)]
    pub model: PathBuf,
    /// The dataset folder written by `lise patches`; its validation split is used (never the test split).
    #[arg(long, default_value = "patches")]
    pub patches: PathBuf,
    /// Backend: cpu, or wgpu / vulkan / cuda in builds with that feature.
    #[arg(long, default_value = "cpu")]
    pub backend: Backend,
}

pub fn run(args: Args) -> Result<()> {
    let device = args.backend.device().map_err(anyhow::Error::msg)?;
    let name = args.model.display().to_string();
    let bytes = std::fs::read(&args.model).with_context(|| format!("cannot read {name}"))?;
    let loaded = model_file::from_bytes(&bytes, &name, &device)?;
    let manifest = Manifest::read(&args.patches.join("manifest.json"))?;
    if manifest.out_px as usize != loaded.meta.network.input_px {
        bail!(
            "{name} reads {} px inputs but the patches in {} are {} px",
            loaded.meta.network.input_px,
            args.patches.display(),
            manifest.out_px
        );
    }
    let set = PatchSet::load(&manifest, &args.patches, Split::Validation)?;
    if set.is_empty() {
        bail!("{} has no validation patches to calibrate on", args.patches.display());
    }
    let raw = predict(&loaded.net.with_output_scale(1.0), &set, &device);
    let labels: Vec<f64> = set.labels.iter().map(|&l| f64::from(l)).collect();
    let factor = calibration_factor(&raw, &labels).context("no usable validation prediction")?;
    let mut meta = loaded.meta;
    let was = meta.output_scale;
    meta.output_scale = factor;
    let rewritten = model_file::replace_meta(&bytes, &name, &meta)?;
    lise::fsutil::write_atomically(&args.model, &rewritten).with_context(|| format!("cannot write {name}"))?;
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

fn bias(predicted: &[f64], labels: &[f64], factor: f64) -> f64 {
    let n = predicted.len().max(1) as f64;
    predicted.iter().zip(labels).map(|(p, l)| 100.0 * (p * factor - l) / l).sum::<f64>() / n
}

fn mape(predicted: &[f64], labels: &[f64], factor: f64) -> f64 {
    let n = predicted.len().max(1) as f64;
    predicted.iter().zip(labels).map(|(p, l)| 100.0 * (p * factor - l).abs() / l).sum::<f64>() / n
}
