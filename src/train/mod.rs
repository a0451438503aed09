//! Training the scale estimator (native only): batch 32, a loss in log units
//! on the scale-free output (see [`crate::model::ScaleHead`]), AdamW with a
//! warm-up and a cosine learning rate — or the method's own recipe (MAPE,
//! SGD with momentum and time-based decay), each part switchable — with a
//! checkpoint after every epoch, exact resumption after a kill, and the best
//! model by validation MAPE kept as a model file. MAPE stays the reported
//! metric whatever the loss.
//!
//! A run lives in one folder:
//! - `run.json`: the settings, so `--resume` continues the same run;
//! - `metrics.csv`: one row per finished epoch;
//! - `checkpoint/`: weights and optimiser state of the last finished epoch,
//!   and `state.json`, written last and atomically, which names them; a kill
//!   at any moment leaves the previous epoch's checkpoint whole;
//! - `best.lise`: the model file of the epoch with the lowest validation MAPE.
//!
//! Every random choice after initialisation (epoch order, augmentation) is a
//! function of the run's seed, the epoch and the patch, so a resumed run
//! sees the batches the uninterrupted one would have.

pub mod checkpoint;
pub mod data;
pub mod replicas;
mod running_statistics;
pub use running_statistics::refresh_running_statistics;

pub use data::PatchSet;

use crate::dataset::{Manifest, Split};
use crate::evaluate::{EpochMetrics, PatchPrediction};
use crate::model::{ScaleHead, ScaleNet, ScaleNetConfig};
use crate::model_file::{self, ModelMeta};
use crate::patches::AugmentConfig;
use burn::module::Module;
use burn::optim::momentum::MomentumConfig;
use burn::optim::{AdamConfig, AdamWConfig, ModuleOptimizer, SgdConfig, decay::WeightDecayConfig};
use burn::tensor::{Device, Tensor};
use checkpoint::{Checkpoint, RunState};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Everything that decides a run; saved as `run.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrainConfig {
    /// The patch manifest written by `lise patches`, and the folder of its PNG patches.
    pub manifest: PathBuf,
    pub patches: PathBuf,
    pub network: ScaleNetConfig,
    pub epochs: usize,
    pub batch_size: usize,
    /// Peak learning rate (after the warm-up; the starting one for time decay).
    pub learning_rate: f64,
    /// How the learning rate moves over the run. Runs from before the field
    /// had time decay.
    #[serde(default = "time_decay")]
    pub schedule: Schedule,
    /// Epochs over which the learning rate climbs linearly from near 0 to
    /// its peak (cosine schedule only): the first steps of a fresh network
    /// have the largest gradients, and batch norm's statistics are not yet
    /// settled.
    #[serde(default)]
    pub warmup_epochs: f64,
    /// Time-based decay per step: `lr / (1 + decay · step)` (the "decay" of
    /// the method's SGD; time-decay schedule only).
    pub lr_decay: f64,
    pub momentum: f64,
    /// Weight decay: an L2 penalty for SGD and Adam, decoupled for AdamW (0: none).
    pub weight_decay: f64,
    /// AdamW, the method's SGD, or Adam. Runs from before AdamW had SGD by default.
    #[serde(default)]
    pub optimizer: OptimizerKind,
    /// What the weights are moved to reduce. Runs from before the field used MAPE.
    #[serde(default = "mape_loss_kind")]
    pub loss: LossKind,
    /// The scale-free output ([`ScaleHead::LogRelative`], centred on the
    /// median training label); false: the softplus output that runs from
    /// before the field had.
    #[serde(default)]
    pub log_output: bool,
    /// Copies of the network that share each batch, side by side on threads
    /// (see [`replicas`]); 1: the whole batch in one.
    #[serde(default = "one")]
    pub replicas: usize,
    /// Bottleneck blocks (with the first convolution before them) left as
    /// they start, for fine-tuning only the last layers; 0: all train.
    #[serde(default)]
    pub frozen_blocks: usize,
    /// Seeds initialisation, epoch order and augmentation.
    pub seed: u64,
    /// Per-epoch augmentation of training patches. Zoom is not redrawn here:
    /// the manifest's training patches were cut zoomed, with matching labels.
    pub augment: AugmentConfig,
    /// Store the best model's weights as 16-bit floats.
    pub half_precision: bool,
    /// What the data is, for the model file ("synthetic concrete, asphalt, masonry").
    pub trained_on: String,
    /// Start from the weights of this model file instead of random ones
    /// (fine-tuning a model for a new structure, or on relabelled patches);
    /// its network must be this run's.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub init_from: Option<PathBuf>,
}

impl TrainConfig {
    /// The method's settings for `manifest` and its `patches` folder.
    pub fn new(manifest: PathBuf, patches: PathBuf, network: ScaleNetConfig) -> Self {
        TrainConfig {
            manifest,
            patches,
            network,
            epochs: 30,
            batch_size: 32,
            learning_rate: 3e-3,
            schedule: Schedule::Cosine,
            warmup_epochs: 1.0,
            lr_decay: 1e-3,
            momentum: 0.9,
            weight_decay: 1e-4,
            optimizer: OptimizerKind::AdamW,
            loss: LossKind::LogL1,
            log_output: true,
            replicas: 1,
            frozen_blocks: 0,
            seed: 1,
            augment: AugmentConfig { zoom: None, ..AugmentConfig::default() },
            half_precision: false,
            trained_on: "a labelled survey".into(),
            init_from: None,
        }
    }

    pub fn validate(&self) -> Result<(), TrainError> {
        let bad = |m: String| Err(TrainError::Config(m));
        self.network.check().map_err(TrainError::Config)?;
        if self.epochs == 0 || self.batch_size == 0 {
            return bad("epochs and batch size must be at least 1".into());
        }
        let blocks: usize = crate::model::STAGES.iter().map(|(_, _, n, _)| n).sum();
        if self.frozen_blocks > blocks {
            return bad(format!("the network has {blocks} bottleneck blocks: {} cannot be frozen", self.frozen_blocks));
        }
        if self.replicas == 0 || self.replicas > self.batch_size {
            return bad(format!(
                "replicas must be between 1 and the batch size ({}), not {}",
                self.batch_size, self.replicas
            ));
        }
        if !(self.learning_rate.is_finite() && self.learning_rate > 0.0) {
            return bad(format!("learning rate {} must be positive", self.learning_rate));
        }
        if !(self.lr_decay >= 0.0 && self.weight_decay >= 0.0 && (0.0..1.0).contains(&self.momentum)) {
            return bad("decays must be ≥ 0 and momentum in [0, 1)".into());
        }
        if !(self.warmup_epochs.is_finite() && self.warmup_epochs >= 0.0) {
            return bad(format!("warm-up of {} epochs must be ≥ 0", self.warmup_epochs));
        }
        if self.loss == LossKind::LogL1 && !self.log_output {
            return bad("the log loss needs the scale-free output; use --loss mape with the softplus output".into());
        }
        if self.augment.zoom.is_some() {
            return bad("zoom is cut into the manifest's patches; the trainer must not zoom again".into());
        }
        Ok(())
    }

    /// The learning rate at optimiser step `step` (counted from 0 over the
    /// run) of a run with `steps_per_epoch` batches an epoch. The cosine
    /// schedule ends at 1 % of the peak at the last step of the last epoch
    /// (so raising `--epochs` on resume stretches what is left of it).
    pub fn learning_rate_at(&self, step: u64, steps_per_epoch: usize) -> f64 {
        match self.schedule {
            Schedule::TimeDecay => self.learning_rate / (1.0 + self.lr_decay * step as f64),
            Schedule::Cosine => {
                let step = step as f64;
                let warmup = (self.warmup_epochs * steps_per_epoch as f64).round();
                if step < warmup {
                    return self.learning_rate * (step + 1.0) / warmup;
                }
                let total = (self.epochs * steps_per_epoch) as f64;
                let progress = ((step - warmup) / (total - warmup - 1.0).max(1.0)).clamp(0.0, 1.0);
                let floor = 0.01 * self.learning_rate;
                floor + (self.learning_rate - floor) * 0.5 * (1.0 + (std::f64::consts::PI * progress).cos())
            }
        }
    }

    /// How the network's last layer becomes a scale for a run from random
    /// weights on `train_set`.
    fn scale_head(&self, train_set: &PatchSet) -> ScaleHead {
        if self.log_output {
            ScaleHead::LogRelative { centre_px_per_mm: train_set.median_label() }
        } else {
            ScaleHead::Softplus
        }
    }

    fn optimizer(&self) -> ModuleOptimizer {
        let decay = (self.weight_decay > 0.0).then_some(WeightDecayConfig { penalty: self.weight_decay as f32 });
        match self.optimizer {
            OptimizerKind::Adam => return AdamConfig::new().with_weight_decay(decay).init(),
            OptimizerKind::AdamW => return AdamWConfig::new().with_weight_decay(self.weight_decay as f32).init(),
            OptimizerKind::Sgd => {}
        }
        // Dampening 0, as in the method's (and PyTorch's) SGD.
        let momentum = MomentumConfig { momentum: self.momentum, dampening: 0.0, nesterov: false };
        SgdConfig::new().with_momentum((self.momentum > 0.0).then_some(momentum)).with_weight_decay(decay).init()
    }
}

fn one() -> usize {
    1
}

fn time_decay() -> Schedule {
    Schedule::TimeDecay
}

fn mape_loss_kind() -> LossKind {
    LossKind::Mape
}

/// Which optimiser updates the weights.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum OptimizerKind {
    /// SGD with momentum (dampening 0), as in the method.
    #[default]
    Sgd,
    /// Adam (β 0.9, 0.999); `momentum` is unused.
    Adam,
    /// Adam with decoupled weight decay; `momentum` is unused.
    #[value(name = "adamw")]
    AdamW,
}

/// How the learning rate moves over a run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum Schedule {
    /// A linear warm-up, then half a cosine down to 1 % of the peak.
    Cosine,
    /// `lr / (1 + decay · step)`, as in the method.
    TimeDecay,
}

/// What training minimises.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum LossKind {
    /// `100 · |ln ŷ − ln y|`: the error in log units, in percent for small
    /// errors. An over- and an under-estimate by the same factor cost the
    /// same, so its minimum is the median scale a patch could have, and its
    /// gradient does not depend on the survey's units.
    LogL1,
    /// The method's `100 · |ŷ − y| / y`, which weighs an overestimate more
    /// than an underestimate by the same factor (so a trained network reads
    /// low), and whose gradient pushes a softplus output towards 0.
    Mape,
}

/// Why a run could not go on.
#[derive(Debug, thiserror::Error)]
pub enum TrainError {
    #[error("training settings: {0}")]
    Config(String),
    #[error(transparent)]
    Dataset(#[from] crate::dataset::DatasetError),
    #[error("{path}: {reason}")]
    Patch { path: PathBuf, reason: String },
    #[error("the manifest has no {0} patches")]
    EmptySplit(Split),
    #[error("{path}: {reason}")]
    Run { path: PathBuf, reason: String },
    #[error(transparent)]
    Model(#[from] model_file::ModelFileError),
    #[error("{path}: {source}")]
    Io { path: PathBuf, source: std::io::Error },
    #[error("training diverged at epoch {epoch}: the loss is {loss}")]
    Diverged { epoch: usize, loss: f64 },
    #[error(
        "the network's output collapsed to 0 at epoch {epoch} (every validation patch read below 0.1 % of the \
         smallest label): the steps were too large for the network to recover. Start a new run with a lower --lr, or \
         with the default optimiser (adamw). {kept}"
    )]
    Collapsed { epoch: usize, kept: String },
}

/// What a run reports as it goes, for a progress display.
pub trait TrainObserver {
    /// A new epoch of `steps` batches starts (epochs count from 1).
    fn epoch_started(&mut self, _epoch: usize, _steps: usize) {}
    /// A batch is done; `train_mape` is the epoch's running mean so far.
    fn step_done(&mut self, _step: usize, _train_mape: f64) {}
    /// Validation of the epoch is running.
    fn validating(&mut self) {}
    /// The epoch is done and checkpointed.
    fn epoch_done(&mut self, _metrics: &EpochMetrics, _best: bool) {}
}

/// An observer that shows nothing.
pub struct Quiet;
impl TrainObserver for Quiet {}

/// The outcome of a run.
#[derive(Debug, Clone)]
pub struct TrainSummary {
    pub metrics: Vec<EpochMetrics>,
    pub best_epoch: usize,
    pub best_validation_mape: f64,
    pub best_model: PathBuf,
    /// Epochs this call trained (fewer than all when it resumed).
    pub epochs_run: usize,
}

pub use crate::model::mape_loss;

/// The loss of `net` on patches `x` with labels `y` (px/mm), and the
/// batch's MAPE (%), which is reported whatever the loss.
pub fn batch_loss(net: &ScaleNet, x: Tensor<4>, y: Tensor<2>, kind: LossKind) -> (Tensor<1>, f64) {
    let raw = net.forward_raw(x);
    let predicted = net.scale_from_raw(raw.clone());
    let batch_mape = || f64::from(mape_loss(predicted.clone().detach(), y.clone()).into_scalar::<f32>());
    match (kind, net.scale_head()) {
        (LossKind::LogL1, ScaleHead::LogRelative { centre_px_per_mm }) => {
            let target = y.clone().log().sub_scalar(centre_px_per_mm.ln());
            let loss = raw.sub(target).abs().mean().mul_scalar(100.0);
            (loss, batch_mape())
        }
        _ => {
            let loss = mape_loss(predicted.clone(), y.clone());
            let value = f64::from(loss.clone().into_scalar::<f32>());
            (loss, value)
        }
    }
}

/// How a call starts.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Start {
    /// A new run in an empty (or missing) folder.
    New,
    /// Continue the run in the folder with its saved settings, optionally
    /// to a different number of epochs.
    Resume { epochs: Option<usize> },
}

/// Trains a new run in `run_dir` with `cfg`, or resumes the one there.
pub fn train(
    cfg: &TrainConfig,
    run_dir: &Path,
    start: Start,
    device: &Device,
    observer: &mut dyn TrainObserver,
) -> Result<TrainSummary, TrainError> {
    let run_file = run_dir.join("run.json");
    // Held to the end: a second run on this folder is refused, not raced.
    let _lock = crate::fsutil::FolderLock::acquire(run_dir, "run.lock")
        .map_err(|e| TrainError::Run { path: run_dir.into(), reason: e.to_string() })?;
    let ckpt = Checkpoint::new(run_dir.join("checkpoint"));
    // A run killed before its first epoch ended has settings but nothing
    // trained: resuming it starts it over with those settings, and a new
    // run may take its place.
    let resume = matches!(start, Start::Resume { .. }) && ckpt.has_state();
    let cfg = match start {
        Start::New => cfg.clone(),
        Start::Resume { epochs } => {
            let saved = checkpoint::read_run_config(&run_file)?;
            TrainConfig { epochs: epochs.unwrap_or(saved.epochs), ..saved }
        }
    };
    cfg.validate()?;
    let manifest = Manifest::read(&cfg.manifest)?;
    if manifest.out_px as usize != cfg.network.input_px {
        return Err(TrainError::Config(format!(
            "the manifest's patches are {} px but the network reads {} px",
            manifest.out_px, cfg.network.input_px
        )));
    }
    let train_set = PatchSet::load(&manifest, &cfg.patches, Split::Train)?;
    let validation_set = PatchSet::load(&manifest, &cfg.patches, Split::Validation)?;
    if train_set.is_empty() {
        return Err(TrainError::EmptySplit(Split::Train));
    }
    if validation_set.is_empty() {
        return Err(TrainError::EmptySplit(Split::Validation));
    }

    let autodiff = device.clone().autodiff();
    let (net, mut optim, mut state) = if resume {
        let state = ckpt.read_state()?;
        let (net, optim) = ckpt.load(&state, &cfg, &autodiff)?;
        (net, optim, state)
    } else {
        let net = match &cfg.init_from {
            Some(model) => warm_start(model, &cfg.network, &autodiff)?,
            None => {
                autodiff.seed(cfg.seed);
                let head = cfg.scale_head(&train_set);
                cfg.network.init(&autodiff).with_scale_head(head).with_output_bias(train_set.median_label())
            }
        };
        if cfg.loss == LossKind::LogL1 && net.scale_head() == ScaleHead::Softplus {
            return Err(TrainError::Config(
                "the model to start from has the softplus output of format-1 files, which the log loss cannot \
                 train; fine-tune it with --loss mape"
                    .into(),
            ));
        }
        checkpoint::start_run(run_dir, &run_file, &cfg, &ckpt)?;
        (net.clone(), cfg.optimizer(), RunState { head: Some(net.scale_head()), ..RunState::default() })
    };
    let mut net = net.freeze_first_blocks(cfg.frozen_blocks);
    let steps_per_epoch = train_set.len().div_ceil(cfg.batch_size);

    let meta_base = ModelMeta {
        epochs: 0,
        half_precision: cfg.half_precision,
        ..ModelMeta::new(cfg.network.clone(), manifest.patch_size_px, train_set.label_range(), &cfg.trained_on)
    };
    let first_epoch = state.epochs_done + 1;
    for epoch in first_epoch..=cfg.epochs {
        let started = Instant::now();
        let train_mape;
        (net, train_mape) =
            train_epoch(net, &mut optim, &train_set, &cfg, epoch, &mut state.steps, &autodiff, observer);
        if !train_mape.is_finite() {
            return Err(TrainError::Diverged { epoch, loss: train_mape });
        }
        observer.validating();
        let predicted = predict(&net.valid(), &validation_set, device);
        if output_collapsed(&predicted, &validation_set.labels) {
            let kept = match state.best {
                Some((e, mape)) => format!("The best model so far, epoch {e} ({mape:.2} %), is kept in best.lise."),
                None => "No epoch was good enough to keep.".to_owned(),
            };
            return Err(TrainError::Collapsed { epoch, kept });
        }
        let validation_mape = mape(&predicted, &validation_set.labels);
        let metrics = EpochMetrics {
            epoch,
            train_mape,
            validation_mape,
            learning_rate: cfg.learning_rate_at(state.steps, steps_per_epoch),
            seconds: started.elapsed().as_secs_f64(),
        };
        let best = state.best.is_none_or(|(_, b)| validation_mape < b);
        if best {
            state.best = Some((epoch, validation_mape));
            let labels: Vec<f64> = validation_set.labels.iter().map(|&l| f64::from(l)).collect();
            let meta = ModelMeta {
                epochs: epoch,
                validation_mape: Some(validation_mape),
                output_scale: model_file::calibration_factor(&predicted, &labels).unwrap_or(1.0).clamp(0.5, 2.0),
                ..meta_base.clone()
            };
            model_file::write(&run_dir.join("best.lise"), &net.valid(), &meta)?;
        }
        state.epochs_done = epoch;
        state.metrics.push(metrics.clone());
        ckpt.save(&net, &optim, &state)?;
        checkpoint::write_metrics(&run_dir.join("metrics.csv"), &state.metrics)?;
        observer.epoch_done(&metrics, best);
    }
    let (best_epoch, best_validation_mape) = state.best.unwrap_or((0, f64::NAN));
    Ok(TrainSummary {
        metrics: state.metrics.clone(),
        best_epoch,
        best_validation_mape,
        best_model: run_dir.join("best.lise"),
        epochs_run: cfg.epochs.saturating_sub(first_epoch - 1),
    })
}

/// The network of the model file at `path`, to train on from its weights;
/// refused unless its shape is `network`.
fn warm_start(path: &Path, network: &ScaleNetConfig, device: &Device) -> Result<ScaleNet, TrainError> {
    let name = path.display().to_string();
    let bytes = crate::fsutil::read_file(path, crate::fsutil::MAX_MODEL_FILE_BYTES)
        .map_err(|source| TrainError::Io { path: path.into(), source })?;
    let meta = model_file::read_meta(&bytes, &name)?;
    if meta.network != *network {
        return Err(TrainError::Config(format!(
            "{name} is a network of width {}, input {} px and head {}, but this run trains width {}, input {} px and \
             head {}; start from a model of the same shape",
            meta.network.width,
            meta.network.input_px,
            meta.network.head_width,
            network.width,
            network.input_px,
            network.head_width
        )));
    }
    let mut net = network.init(device).with_scale_head(meta.head);
    model_file::load_weights(&mut net, &bytes, &name, meta.half_precision)?;
    Ok(net)
}

#[allow(clippy::too_many_arguments)]
fn train_epoch(
    mut net: ScaleNet,
    optim: &mut ModuleOptimizer,
    set: &PatchSet,
    cfg: &TrainConfig,
    epoch: usize,
    steps: &mut u64,
    device: &Device,
    observer: &mut dyn TrainObserver,
) -> (ScaleNet, f64) {
    let order = set.epoch_order(cfg.seed, epoch);
    let batches: Vec<&[usize]> = order.chunks(cfg.batch_size).collect();
    let steps_per_epoch = batches.len();
    observer.epoch_started(epoch, batches.len());
    let (mut sum, mut seen) = (0.0, 0usize);
    for (i, members) in batches.into_iter().enumerate() {
        let (x, y) = set.batch(members, &cfg.augment, cfg.seed, epoch, device);
        let (value, grads) = replicas::step_gradients(&net, x, y, cfg.loss, cfg.replicas);
        net = optim.step(cfg.learning_rate_at(*steps, steps_per_epoch), net, grads);
        *steps += 1;
        sum += value * members.len() as f64;
        seen += members.len();
        observer.step_done(i + 1, sum / seen as f64);
    }
    (net, sum / seen.max(1) as f64)
}

/// MAPE (%) of `predicted` against `labels`.
fn mape(predicted: &[f64], labels: &[f32]) -> f64 {
    let sum: f64 = predicted.iter().zip(labels).map(|(p, &y)| (p - f64::from(y)).abs() / f64::from(y) * 100.0).sum();
    sum / labels.len().max(1) as f64
}

/// Whether every prediction is (nearly) 0: a softplus output pushed so far
/// negative that its gradient vanishes, which no later step undoes, or a
/// log output driven to −∞ by steps too large; either way training on would
/// only burn hours.
fn output_collapsed(predicted: &[f64], labels: &[f32]) -> bool {
    let smallest = labels.iter().copied().fold(f32::INFINITY, f32::min);
    !predicted.is_empty() && predicted.iter().all(|&p| p < 0.001 * f64::from(smallest))
}

/// The network's scale for every patch of `set`, in set order.
pub fn predict(net: &ScaleNet, set: &PatchSet, device: &Device) -> Vec<f64> {
    let all: Vec<usize> = (0..set.len()).collect();
    let mut out = Vec::with_capacity(set.len());
    for members in all.chunks(64) {
        let (x, _) = set.batch(members, &AugmentConfig::NONE, 0, 0, device);
        let values = net.forward(x).into_data().try_to_vec::<f32>().unwrap_or_default();
        out.extend(values.into_iter().map(f64::from));
    }
    out
}

/// Every patch of `split` with the network's scale for it, for the accuracy
/// report: the truth is the photo's scale (held-out patches are not zoomed).
pub fn predict_split(
    net: &ScaleNet,
    manifest: &Manifest,
    patches_dir: &Path,
    split: Split,
    device: &Device,
) -> Result<Vec<PatchPrediction>, TrainError> {
    let set = PatchSet::load(manifest, patches_dir, split)?;
    if set.is_empty() {
        return Err(TrainError::EmptySplit(split));
    }
    let predicted = predict(net, &set, device);
    Ok(set
        .indices
        .iter()
        .zip(predicted)
        .map(|(&i, p)| {
            let entry = &manifest.patches[i];
            PatchPrediction {
                photo: entry.photo.clone(),
                scene: entry.scene.clone(),
                true_px_per_mm: entry.label_px_per_mm,
                predicted_px_per_mm: p,
            }
        })
        .collect())
}

#[cfg(all(test, any(feature = "wgpu", feature = "vulkan")))]
mod gpu_tests;
#[cfg(test)]
mod tests;
