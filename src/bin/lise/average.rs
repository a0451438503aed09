//! `lise average`: one model file whose weights are the mean of several
//! models' (`lise::model_file::average`), such as one structure's model
//! fine-tuned from the same start with different seeds. The result is to be
//! calibrated again (`lise calibrate`): its interval is dropped.

use anyhow::{Context, Result, bail};
use lise::fsutil::{MAX_MODEL_FILE_BYTES, read_file, write_atomically};
use lise::model_file;
use std::path::{Path, PathBuf};

#[derive(clap::Args)]
pub struct Args {
    /// The model files, of one network (2 or more; fine-tuned from the same start, or the mean means nothing).
    #[arg(required = true, num_args = 2.., value_name = "MODEL")]
    pub models: Vec<PathBuf>,
    /// The model file to write.
    #[arg(long)]
    pub out: PathBuf,
}

pub fn run(args: Args) -> Result<()> {
    if args.models.contains(&args.out) {
        bail!("{}: is one of the models to average; write the mean to another file", args.out.display());
    }
    write_mean(&args.models, &args.out)?;
    println!(
        "{}: the mean of the weights of {} models; calibrate it (lise calibrate) before use",
        args.out.display(),
        args.models.len()
    );
    Ok(())
}

/// Writes the model whose weights are the mean of `models`' to `out`.
pub fn write_mean(models: &[PathBuf], out: &Path) -> Result<()> {
    let files: Vec<(String, Vec<u8>)> = models
        .iter()
        .map(|path| {
            let name = path.display().to_string();
            read_file(path, MAX_MODEL_FILE_BYTES).with_context(|| name.clone()).map(|bytes| (name, bytes))
        })
        .collect::<Result<_>>()?;
    let named: Vec<(&str, &[u8])> = files.iter().map(|(name, bytes)| (name.as_str(), bytes.as_slice())).collect();
    let mean = model_file::average(&named)?;
    write_atomically(out, &mean).with_context(|| out.display().to_string())
}
