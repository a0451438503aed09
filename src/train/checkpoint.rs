//! The per-epoch checkpoint of a run and its atomic update.
//!
//! Weights and optimiser state go to files named by their epoch
//! (`model-0007.bpk`, `optim-0007.bpk`), each written beside and renamed into
//! place; `state.json`, renamed in last, is what makes them the checkpoint.
//! Files of older epochs are removed only after that, so whatever moment a
//! kill comes at, `state.json` names files that are whole.

use super::{TrainConfig, TrainError};
use crate::evaluate::EpochMetrics;
use crate::fsutil::write_atomically;
use crate::model::{ScaleHead, ScaleNet};
use crate::model_file;
use burn::module::Module;
use burn::optim::ModuleOptimizer;
use burn::store::{BurnpackStore, ModuleSnapshot};
use burn::tensor::{Bytes, Device};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// Where a run stands after its last finished epoch.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct RunState {
    pub epochs_done: usize,
    /// Optimiser steps taken (the learning-rate decay counts them).
    pub steps: u64,
    /// Epoch and validation MAPE of the best model so far.
    pub best: Option<(usize, f64)>,
    pub metrics: Vec<EpochMetrics>,
    /// How the network's last layer becomes a scale (fixed when the run
    /// starts: by the training labels' median, or by the model it started
    /// from); runs from before the field had the softplus output.
    #[serde(default)]
    pub head: Option<ScaleHead>,
    /// SHA-256 of each checkpoint file by name, checked before it is
    /// loaded; empty in checkpoints written before checksums.
    #[serde(default)]
    pub checksums: std::collections::BTreeMap<String, String>,
}

/// A run's checkpoint folder.
pub struct Checkpoint {
    dir: PathBuf,
}

impl Checkpoint {
    pub fn new(dir: PathBuf) -> Self {
        Checkpoint { dir }
    }

    fn state_file(&self) -> PathBuf {
        self.dir.join("state.json")
    }

    fn model_file(&self, epoch: usize) -> PathBuf {
        self.dir.join(format!("model-{epoch:04}.bpk"))
    }

    fn optim_file(&self, epoch: usize) -> PathBuf {
        self.dir.join(format!("optim-{epoch:04}.bpk"))
    }

    /// Saves the state after `state.epochs_done`, then drops older epochs' files.
    pub fn save(&self, net: &ScaleNet, optim: &ModuleOptimizer, state: &RunState) -> Result<(), TrainError> {
        std::fs::create_dir_all(&self.dir).map_err(|source| TrainError::Io { path: self.dir.clone(), source })?;
        let epoch = state.epochs_done;
        // Batch-norm running statistics are updated lazily; `valid` settles
        // them in place, which saving alone does not.
        let _settled = net.valid();
        let mut store = BurnpackStore::from_bytes(None);
        net.save_into(&mut store).map_err(|e| self.broken(&self.model_file(epoch), e.to_string()))?;
        let weights = store.get_bytes().map_err(|e| self.broken(&self.model_file(epoch), e.to_string()))?;
        write(&self.model_file(epoch), &weights)?;
        let optim_bytes = optim.into_bytes().map_err(|e| self.broken(&self.optim_file(epoch), e.to_string()))?;
        write(&self.optim_file(epoch), &optim_bytes)?;
        let mut state = state.clone();
        state.checksums = [(self.model_file(epoch), &weights[..]), (self.optim_file(epoch), &optim_bytes[..])]
            .into_iter()
            .map(|(path, bytes)| (file_name(&path), crate::fsutil::sha256_hex(bytes)))
            .collect();
        let json = serde_json::to_vec_pretty(&state).expect("run state serialises");
        write(&self.state_file(), &json)?;
        self.remove_other_epochs(epoch);
        Ok(())
    }

    /// Whether an epoch was ever saved here.
    pub fn has_state(&self) -> bool {
        self.state_file().exists()
    }

    /// The state of the last finished epoch.
    pub fn read_state(&self) -> Result<RunState, TrainError> {
        let path = self.state_file();
        let bytes = crate::fsutil::read_file(&path, crate::fsutil::MAX_TEXT_FILE_BYTES).map_err(|e| {
            self.broken(&path, format!("no checkpoint to resume from ({e}); start the run without --resume"))
        })?;
        serde_json::from_slice(&bytes).map_err(|e| self.broken(&path, format!("damaged checkpoint state: {e}")))
    }

    /// The network and optimiser as they were after `state.epochs_done`.
    pub fn load(
        &self,
        state: &RunState,
        cfg: &TrainConfig,
        device: &Device,
    ) -> Result<(ScaleNet, ModuleOptimizer), TrainError> {
        let model_path = self.model_file(state.epochs_done);
        let bytes = self.read_checked(&model_path, state)?;
        let mut net = cfg.network.init(device).with_scale_head(state.head.unwrap_or(ScaleHead::Softplus));
        model_file::load_weights(&mut net, &bytes, &model_path.display().to_string(), false)?;
        let optim_path = self.optim_file(state.epochs_done);
        let optim = cfg
            .optimizer()
            .from_bytes(Bytes::from_bytes_vec(self.read_checked(&optim_path, state)?))
            .map_err(|e| self.broken(&optim_path, format!("damaged optimiser state: {e}")))?;
        Ok((net, optim))
    }

    /// A checkpoint file's bytes, refused when they are not those its
    /// checksum in the state records (a disk error, an edit, a copy cut
    /// short): training on from damaged weights would only show up later
    /// as a diverged loss.
    fn read_checked(&self, path: &Path, state: &RunState) -> Result<Vec<u8>, TrainError> {
        let bytes = read(path)?;
        if let Some(expected) = state.checksums.get(&file_name(path))
            && crate::fsutil::sha256_hex(&bytes) != *expected
        {
            return Err(self.broken(
                path,
                "checkpoint damaged: its bytes do not match the checksum state.json records; start the run again \
                 (or from best.lise with --init)"
                    .into(),
            ));
        }
        Ok(bytes)
    }

    fn remove_other_epochs(&self, keep: usize) {
        let keep = [self.model_file(keep), self.optim_file(keep), self.state_file()];
        let Ok(entries) = std::fs::read_dir(&self.dir) else { return };
        for entry in entries.flatten() {
            let path = entry.path();
            if !keep.contains(&path) {
                // Leftovers are harmless; failing to remove one is no reason to stop training.
                let _ = std::fs::remove_file(&path);
            }
        }
    }

    fn broken(&self, path: &Path, reason: String) -> TrainError {
        TrainError::Run { path: path.into(), reason }
    }
}

fn file_name(path: &Path) -> String {
    path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default()
}

/// Creates the run folder and its `run.json`, refusing to overwrite a run
/// that finished an epoch (one that did not has nothing to lose).
pub fn start_run(run_dir: &Path, run_file: &Path, cfg: &TrainConfig, ckpt: &Checkpoint) -> Result<(), TrainError> {
    if run_file.exists() && ckpt.has_state() {
        return Err(TrainError::Run {
            path: run_dir.into(),
            reason: "holds a run already: pass --resume to continue it, or choose another folder".into(),
        });
    }
    std::fs::create_dir_all(run_dir).map_err(|source| TrainError::Io { path: run_dir.into(), source })?;
    let json = serde_json::to_vec_pretty(cfg).expect("settings serialise");
    write(run_file, &json)
}

/// The settings of the run being resumed.
pub fn read_run_config(run_file: &Path) -> Result<TrainConfig, TrainError> {
    let bytes = crate::fsutil::read_file(run_file, crate::fsutil::MAX_TEXT_FILE_BYTES)
        .map_err(|e| TrainError::Run { path: run_file.into(), reason: format!("no run to resume here ({e})") })?;
    serde_json::from_slice(&bytes)
        .map_err(|e| TrainError::Run { path: run_file.into(), reason: format!("damaged run settings: {e}") })
}

/// Rewrites `metrics.csv` whole from the run state, so it always matches the checkpoint.
pub fn write_metrics(path: &Path, metrics: &[EpochMetrics]) -> Result<(), TrainError> {
    crate::evaluate::write_metrics(path, metrics)
        .map_err(|e| TrainError::Run { path: path.into(), reason: e.to_string() })
}

fn write(path: &Path, bytes: &[u8]) -> Result<(), TrainError> {
    write_atomically(path, bytes).map_err(|source| TrainError::Io { path: path.into(), source })
}

fn read(path: &Path) -> Result<Vec<u8>, TrainError> {
    crate::fsutil::read_file(path, crate::fsutil::MAX_MODEL_FILE_BYTES)
        .map_err(|source| TrainError::Io { path: path.into(), source })
}
