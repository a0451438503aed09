//! `lise train`: the scale estimator from a patch dataset, with a progress
//! bar, per-epoch metrics and checkpoints, and `--resume` after a stop.

use crate::ranges::within;
use anyhow::{Context, Result, bail};
use indicatif::{ProgressBar, ProgressStyle};
use lise::dataset::{DatasetConfig, PatchSizeRule};
use lise::evaluate::EpochMetrics;
use lise::model::{Backend, ScaleHead, ScaleNetConfig};
use lise::model_file::ModelMeta;
use lise::train::{Start, TrainConfig, TrainObserver, train};
use std::path::{Path, PathBuf};

#[derive(clap::Args)]
pub struct Args {
    /// Run folder: `run.json`, `metrics.csv`, `checkpoint/`, `best.lise`.
    #[arg(long)]
    pub out: PathBuf,
    /// The dataset folder written by `lise patches` (its `manifest.json` and patches).
    #[arg(long, default_value = "patches")]
    pub patches: PathBuf,
    /// Train on the photos of this labels CSV (written by `lise label`) directly: they are cut into patches in
    /// `<out>/patches` first, as `lise patches` would with the --init model's patch size and input (else its
    /// defaults), their scenes split into training and validation only; the best epoch is then calibrated on
    /// the validation photos, as `lise calibrate` does (on all the photos when fewer than 8 are for validation).
    /// A small folder of one structure's marker photos and --init with a model trained on many surfaces is a
    /// model for that structure in one command.
    #[arg(long, value_name = "CSV", conflicts_with = "patches")]
    pub labels: Option<PathBuf>,
    /// With --labels: the folder its relative photo paths start from (default: the current folder).
    #[arg(long, value_name = "DIR", requires = "labels")]
    pub photos_from: Option<PathBuf>,
    /// With --labels: training patches per scale bin (1–20000). Fine-tuned on 100 marker photos of each of
    /// three `lise synth` structures, 300 read their marker-free photos 3.1 % off on average against 5.3 % with
    /// 100, for about three times the training time (docs/site-calibration.md).
    #[arg(long, default_value_t = 300, value_name = "N", value_parser = within(1usize, 20_000))]
    pub train_per_bin: usize,
    /// With --labels: validation patches per scale bin (1–20000).
    #[arg(long, default_value_t = 50, value_name = "N", value_parser = within(1usize, 20_000))]
    pub validation_per_bin: usize,
    /// Continue the interrupted run in `--out` with its saved settings (only
    /// `--epochs` may change).
    #[arg(long)]
    pub resume: bool,
    /// Start from the weights of this model file instead of random ones, to
    /// fine-tune it (on a new structure, or relabelled patches); the network's
    /// shape is taken from it, so --width and --head-width are not needed.
    #[arg(long, value_name = "MODEL", conflicts_with = "resume")]
    pub init: Option<PathBuf>,
    /// Epochs to train in all: by default 30, and 12 with --init (1–10000).
    #[arg(long, value_parser = within(1usize, 10_000))]
    pub epochs: Option<usize>,
    /// MobileNetV2 width multiplier (0.1–2).
    #[arg(long, default_value_t = 1.0, value_parser = within(0.1, 2.0))]
    pub width: f64,
    /// Width of the head's dense layer (1–8192).
    #[arg(long, default_value_t = 1280, value_parser = within(1usize, 8192))]
    pub head_width: usize,
    /// Patches per optimiser step (1–1024).
    #[arg(long, default_value_t = 32, value_parser = within(1usize, 1024))]
    pub batch_size: usize,
    /// Peak learning rate (reached after the warm-up; the starting one with --schedule time-decay): by default
    /// 3e-3, which suits adamw from random weights, and 1e-3 with --init, at which fine-tuning was measured
    /// (docs/accuracy.md); the method's sgd used 1e-3…1e-4 (1e-7–1).
    #[arg(long, value_parser = within(1e-7, 1.0))]
    pub lr: Option<f64>,
    /// How the learning rate moves: cosine (a linear warm-up, then half a cosine down to 1 % of the peak at the
    /// last epoch) or time-decay (the method's lr / (1 + decay · step)).
    #[arg(long, value_enum, ignore_case = true, hide_possible_values = true, default_value = "cosine")]
    pub schedule: lise::train::Schedule,
    /// Epochs of linear warm-up (cosine schedule; 0–1000).
    #[arg(long, default_value_t = 1.0, value_parser = within(0.0, 1000.0))]
    pub warmup_epochs: f64,
    /// Time-based learning-rate decay per step: lr / (1 + decay · step) (time-decay schedule; 0–1).
    #[arg(long, default_value_t = 1e-3, value_parser = within(0.0, 1.0))]
    pub lr_decay: f64,
    /// Momentum of SGD (0–0.999).
    #[arg(long, default_value_t = 0.9, value_parser = within(0.0, 0.999))]
    pub momentum: f64,
    /// Optimiser: adamw, sgd (the method's) or adam.
    #[arg(long, value_enum, ignore_case = true, hide_possible_values = true, default_value = "adamw")]
    pub optimizer: lise::train::OptimizerKind,
    /// Loss: log-l1 (|ln predicted − ln label|, in %) or mape (the method's; reads a few % low).
    #[arg(long, value_enum, ignore_case = true, hide_possible_values = true, default_value = "log-l1")]
    pub loss: lise::train::LossKind,
    /// The method's first output, softplus(z) px/mm, instead of the scale-free median · exp(z) (needs --loss mape;
    /// for comparisons with models trained before).
    #[arg(long)]
    pub softplus_output: bool,
    /// Weight decay: decoupled for adamw, an L2 penalty for sgd and adam (0–1).
    #[arg(long, default_value_t = 1e-4, value_parser = within(0.0, 1.0))]
    pub weight_decay: f64,
    /// Copies of the network that share each batch, one thread each, their gradients averaged (data-parallel): uses
    /// cores one copy leaves idle. Batch norm then sees batch-size / replicas patches at a time (1–64).
    #[arg(long, default_value_t = 1, value_name = "N", value_parser = within(1usize, 64))]
    pub replicas: usize,
    /// Leave the first convolution and the first N of the 17 bottleneck blocks as they start, and train only the
    /// layers after them (with --init: tuning a model to a structure on few photos; 0–17).
    #[arg(long, default_value_t = 0, value_name = "N", value_parser = within(0usize, 17))]
    pub freeze: usize,
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// With --init: fine-tune this many times, with seeds --seed, --seed + 1, …, each run in `<out>/seed-K`, and
    /// write the mean of their weights, its batch-norm statistics measured on the training patches, as
    /// `<out>/best.lise` (as `lise average --patches` makes it): one model, for the time of N runs. Measured with 2
    /// on the real-texture benchmark: half a point better on the parts of a structure its photos did not show, a
    /// point worse on those they did (docs/accuracy.md). --resume resumes every seed's run (1–16).
    #[arg(long, default_value_t = 1, value_name = "N", value_parser = within(1usize, 16))]
    pub seeds: usize,
    /// Switch off the brightness ×[0.8, 1.2] augmentation.
    #[arg(long)]
    pub no_brightness: bool,
    /// Switch off the ±50 level intensity shift.
    #[arg(long)]
    pub no_shift: bool,
    /// Switch off horizontal and vertical flips.
    #[arg(long)]
    pub no_flips: bool,
    /// Store the best model's weights as 16-bit floats (half the file).
    #[arg(long)]
    pub half: bool,
    /// What the photos show, recorded in the model file.
    #[arg(long, default_value = "a labelled survey")]
    pub trained_on: String,
    /// Backend: cpu, or wgpu / vulkan / cuda in builds with that feature.
    #[arg(long, default_value = "cpu")]
    pub backend: Backend,
}

pub fn run(args: Args) -> Result<()> {
    let seeds = if args.resume { args.seeds.max(seed_runs_in(&args.out)) } else { args.seeds };
    if seeds > 1 && args.init.is_none() && !args.resume {
        bail!("--seeds {seeds} needs --init: the mean of runs' weights means something only when they start alike");
    }
    let device = args.backend.device().map_err(anyhow::Error::msg)?;
    let init = args.init.as_deref().map(super::calibrate::read_model_meta).transpose()?;
    let (network, log_output) = match &init {
        Some(meta) => (meta.network.clone(), meta.head != ScaleHead::Softplus),
        None => (ScaleNetConfig::new().with_width(args.width).with_head_width(args.head_width), !args.softplus_output),
    };
    let patches = match &args.labels {
        Some(labels) => cut_patches_of(labels, &args, init.as_ref())?,
        None => args.patches.clone(),
    };
    // A resumed run keeps its saved settings, its dataset's place included.
    let cfg = if args.resume {
        let first = if seeds > 1 { seed_dir(&args.out, 1) } else { args.out.clone() };
        lise::train::checkpoint::read_run_config(&first.join("run.json"))?
    } else {
        let mut cfg = config(&args, &patches, network)?;
        cfg.log_output = log_output;
        cfg
    };
    let best_model = if seeds > 1 {
        train_seeds(&cfg, &args, seeds, &device)?
    } else {
        let start = if args.resume { Start::Resume { epochs: args.epochs } } else { Start::New };
        train_one(&cfg, &args.out, start, &device)?
    };
    if args.labels.is_some() {
        let with_training_photos = too_few_to_calibrate_on(&patches)?;
        let how = super::calibrate::Calibration {
            photos_from: args.photos_from.clone(),
            with_training_photos,
            ..Default::default()
        };
        super::calibrate::calibrate(&best_model, &patches, &how, device)?;
    } else if seeds > 1 {
        println!("calibrate it before use: lise calibrate --model {} --patches …", best_model.display());
    }
    Ok(())
}

/// One run in `dir`; its best model's path.
fn train_one(cfg: &TrainConfig, dir: &Path, start: Start, device: &burn::tensor::Device) -> Result<PathBuf> {
    let mut bar = Bars::new();
    let summary = train(cfg, dir, start, device, &mut bar).with_context(|| format!("training in {}", dir.display()))?;
    bar.finish();
    println!(
        "best: epoch {} with validation MAPE {:.2} % → {}",
        summary.best_epoch,
        summary.best_validation_mape,
        summary.best_model.display()
    );
    Ok(summary.best_model)
}

/// The folder of the `k`-th (from 1) of several seeds' runs.
fn seed_dir(out: &Path, k: usize) -> PathBuf {
    out.join(format!("seed-{k}"))
}

/// How many seeds' runs `out` holds (0 for a single run).
fn seed_runs_in(out: &Path) -> usize {
    (1..).take_while(|&k| seed_dir(out, k).join("run.json").is_file()).count()
}

/// `seeds` runs of `cfg` with consecutive seeds from its own, each resumed
/// where it has begun (on `--resume`), then their weights' mean as
/// `<out>/best.lise`, its path.
fn train_seeds(cfg: &TrainConfig, args: &Args, seeds: usize, device: &burn::tensor::Device) -> Result<PathBuf> {
    let mut models = Vec::with_capacity(seeds);
    for k in 1..=seeds {
        let dir = seed_dir(&args.out, k);
        let begun = dir.join("run.json").is_file();
        let start = if args.resume && begun { Start::Resume { epochs: args.epochs } } else { Start::New };
        let cfg = TrainConfig { seed: cfg.seed + (k as u64 - 1), ..cfg.clone() };
        eprintln!("seed {} ({k} of {seeds}) in {}", cfg.seed, dir.display());
        models.push(train_one(&cfg, &dir, start, device)?);
    }
    let out = args.out.join("best.lise");
    super::average::write_mean(&models, &out, Some(&cfg.patches))?;
    println!("the mean of the weights of the {seeds} runs → {}", out.display());
    Ok(out)
}

/// Whether the validation split of `patches` has too few photos to calibrate
/// on alone (fewer than an interval needs), said on stdout when so. On one
/// structure's ten marker photos, whose split leaves two for validation, those
/// two set the output scale by their own error: 6–14 % lower than all ten
/// give, on three `lise synth` structures, where calibrating on all ten read
/// the marker-free photos 5–45 % closer (docs/site-calibration.md).
fn too_few_to_calibrate_on(patches: &Path) -> Result<bool> {
    let manifest = lise::dataset::Manifest::read(&patches.join("manifest.json"))?;
    let validation = manifest.photos.iter().filter(|p| p.split == lise::dataset::Split::Validation).count();
    let too_few = validation < lise::estimate::confidence::MIN_PHOTOS;
    if too_few {
        println!(
            "{validation} validation photos are too few to calibrate on (an interval needs {}): calibrating on the \
             training photos too",
            lise::estimate::confidence::MIN_PHOTOS
        );
    }
    Ok(too_few)
}

/// The patches of `--labels`, in `<out>/patches`: cut now, or, on `--resume`,
/// those cut when the run began.
fn cut_patches_of(labels: &Path, args: &Args, init: Option<&ModelMeta>) -> Result<PathBuf> {
    let dir = args.out.join("patches");
    if args.resume && dir.join("manifest.json").is_file() {
        return Ok(dir);
    }
    let defaults = DatasetConfig::default();
    let cfg = DatasetConfig {
        seed: args.seed,
        // A fine-tuned network reads the field of view it learnt.
        patch_size: init.map_or(defaults.patch_size, |m| PatchSizeRule::Fixed { px: m.patch_px }),
        out_px: init.map_or(defaults.out_px, |m| m.network.input_px as u32),
        train_patches_per_bin: args.train_per_bin,
        validation_patches_per_bin: args.validation_per_bin,
        // The structure's marker-free photos are its test.
        test_fraction: 0.0,
        ..defaults
    };
    let manifest = super::patches::plan(labels, &cfg, &dir)?;
    super::patches::cut(&manifest, args.photos_from.as_deref(), &dir)?;
    Ok(dir)
}

/// The recipe of a model fine-tuned from another on one structure's photos,
/// as measured on the real-texture benchmark (docs/accuracy.md, "One model
/// per structure"): a few hundred patches start from weights that already
/// read texture, so a gentler rate and fewer epochs than from random weights.
const FINE_TUNING_LR: f64 = 1e-3;
const FINE_TUNING_EPOCHS: usize = 12;

/// The run's settings; the input size comes from the dataset's manifest.
fn config(args: &Args, patches: &Path, network: ScaleNetConfig) -> Result<TrainConfig> {
    let manifest_path = patches.join("manifest.json");
    let manifest = lise::dataset::Manifest::read(&manifest_path)?;
    let network = network.with_input_px(manifest.out_px as usize);
    let mut cfg = TrainConfig::new(manifest_path, patches.to_path_buf(), network);
    let fine_tuning = args.init.is_some();
    cfg.epochs = args.epochs.unwrap_or(if fine_tuning { FINE_TUNING_EPOCHS } else { cfg.epochs });
    cfg.batch_size = args.batch_size;
    cfg.learning_rate = args.lr.unwrap_or(if fine_tuning { FINE_TUNING_LR } else { cfg.learning_rate });
    cfg.schedule = args.schedule;
    cfg.warmup_epochs = args.warmup_epochs;
    cfg.loss = args.loss;
    cfg.lr_decay = args.lr_decay;
    cfg.momentum = args.momentum;
    cfg.weight_decay = args.weight_decay;
    cfg.optimizer = args.optimizer;
    cfg.seed = args.seed;
    cfg.replicas = args.replicas;
    cfg.frozen_blocks = args.freeze;
    cfg.half_precision = args.half;
    cfg.trained_on = args.trained_on.clone();
    cfg.init_from = args.init.clone();
    if args.no_brightness {
        cfg.augment.brightness = None;
    }
    if args.no_shift {
        cfg.augment.shift = None;
    }
    if args.no_flips {
        cfg.augment.flip_horizontal = false;
        cfg.augment.flip_vertical = false;
    }
    Ok(cfg)
}

/// One bar per epoch with the running train MAPE, and a line per finished epoch.
struct Bars {
    bar: ProgressBar,
}

impl Bars {
    fn new() -> Self {
        Bars { bar: ProgressBar::hidden() }
    }

    fn finish(&self) {
        self.bar.finish_and_clear();
    }
}

impl TrainObserver for Bars {
    fn epoch_started(&mut self, epoch: usize, steps: usize) {
        self.bar = ProgressBar::new(steps as u64).with_style(
            ProgressStyle::with_template(
                "epoch {prefix:>3} [{bar:30}] {pos}/{len} batches {msg} ({elapsed}, eta {eta})",
            )
            .expect("valid template")
            .progress_chars("=> "),
        );
        self.bar.set_prefix(epoch.to_string());
    }

    fn step_done(&mut self, step: usize, train_mape: f64) {
        self.bar.set_position(step as u64);
        self.bar.set_message(format!("train MAPE {train_mape:.2} %"));
    }

    fn validating(&mut self) {
        self.bar.set_message("validating…");
    }

    fn epoch_done(&mut self, m: &EpochMetrics, best: bool) {
        self.bar.finish_and_clear();
        let mark = if best { "  best so far" } else { "" };
        eprintln!(
            "epoch {:>3}: train MAPE {:6.2} %, validation MAPE {:6.2} %, lr {:.2e}, {:.0} s{mark}",
            m.epoch, m.train_mape, m.validation_mape, m.learning_rate, m.seconds
        );
    }
}
