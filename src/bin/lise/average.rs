//! `lise average`: one model file whose weights are the mean of several
//! models' (`lise::model_file::average`), such as one structure's model
//! fine-tuned from the same start with different seeds, with its batch norms'
//! statistics measured afresh on the training patches when they are named.
//! The result is to be calibrated again (`lise calibrate`): its interval is
//! dropped.

use anyhow::{Context, Result, bail};
use lise::dataset::{Manifest, Split};
use lise::fsutil::{MAX_MODEL_FILE_BYTES, read_file, write_atomically};
use lise::model_file;
use lise::train::{PatchSet, refresh_running_statistics};
use std::path::{Path, PathBuf};

#[derive(clap::Args)]
pub struct Args {
    /// The model files, of one network (2 or more; fine-tuned from the same start, or the mean means nothing).
    #[arg(required = true, num_args = 2.., value_name = "MODEL")]
    pub models: Vec<PathBuf>,
    /// The model file to write.
    #[arg(long)]
    pub out: PathBuf,
    /// The dataset folder (written by `lise patches`) the models were trained on: the mean's batch-norm
    /// statistics are measured afresh on its training patches (else they are the models' mean, which reads a
    /// few % off).
    #[arg(long, value_name = "DIR")]
    pub patches: Option<PathBuf>,
}

pub fn run(args: Args) -> Result<()> {
    if args.models.contains(&args.out) {
        bail!("{}: is one of the models to average; write the mean to another file", args.out.display());
    }
    write_mean(&args.models, &args.out, args.patches.as_deref())?;
    println!(
        "{}: the mean of the weights of {} models; calibrate it (lise calibrate) before use",
        args.out.display(),
        args.models.len()
    );
    Ok(())
}

/// Writes the model whose weights are the mean of `models`' to `out`, with
/// its batch norms' statistics measured on the training patches of the
/// dataset `patches` if one is given.
pub fn write_mean(models: &[PathBuf], out: &Path, patches: Option<&Path>) -> Result<()> {
    let files: Vec<(String, Vec<u8>)> = models
        .iter()
        .map(|path| {
            let name = path.display().to_string();
            read_file(path, MAX_MODEL_FILE_BYTES).with_context(|| name.clone()).map(|bytes| (name, bytes))
        })
        .collect::<Result<_>>()?;
    let named: Vec<(&str, &[u8])> = files.iter().map(|(name, bytes)| (name.as_str(), bytes.as_slice())).collect();
    let mut mean = model_file::average(&named)?;
    if let Some(dir) = patches {
        let manifest = Manifest::read(&dir.join("manifest.json"))?;
        let set = PatchSet::load(&manifest, dir, Split::Train)?;
        let device = burn::tensor::Device::flex();
        mean = refresh_running_statistics(&mean, &out.display().to_string(), &set, BATCH, 1, &device)?;
    }
    write_atomically(out, &mean).with_context(|| out.display().to_string())
}

/// Patches a batch when the statistics are measured: `lise train`'s default batch.
const BATCH: usize = 32;
