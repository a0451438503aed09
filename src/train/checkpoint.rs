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
        let json = serde_json::to_vec_pretty(state).expect("run state serialises");
        write(&self.state_file(), &json)?;
        self.remove_other_epochs(epoch);
        Ok(())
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
        let bytes = read(&model_path)?;
        let mut net = cfg.network.init(device).with_scale_head(state.head.unwrap_or(ScaleHead::Softplus));
        model_file::load_weights(&mut net, &bytes, &model_path.display().to_string(), false)?;
        let optim_path = self.optim_file(state.epochs_done);
        let optim = cfg
            .optimizer()
            .from_bytes(Bytes::from_bytes_vec(read(&optim_path)?))
            .map_err(|e| self.broken(&optim_path, format!("damaged optimiser state: {e}")))?;
        Ok((net, optim))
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

/// Creates the run folder and its `run.json`, refusing to overwrite a run.
pub fn start_run(run_dir: &Path, run_file: &Path, cfg: &TrainConfig) -> Result<(), TrainError> {
    if run_file.exists() {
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
