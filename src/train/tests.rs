use super::checkpoint::{Checkpoint, RunState};
use super::*;
use burn::module::{ModuleVisitor, Param};
use burn::optim::GradientsParams;
use burn::tensor::{Distribution, TensorData, Tolerance};
use image::{GrayImage, Luma};

fn tiny_network() -> ScaleNetConfig {
    ScaleNetConfig::new().with_width(0.35).with_input_px(32).with_head_width(16)
}

/// Fine textures (period 2 px) labelled 8 px/mm, coarse ones (period 8 px) 2 px/mm.
pub(super) fn striped_set(n: usize) -> PatchSet {
    let mut images = Vec::new();
    let mut labels = Vec::new();
    for i in 0..n {
        let (period, label) = if i.is_multiple_of(2) { (2, 8.0) } else { (8, 2.0) };
        images.push(GrayImage::from_fn(32, 32, |x, y| {
            Luma([if ((x + y + i as u32) / period).is_multiple_of(2) { 60 } else { 190 }])
        }));
        labels.push(label);
    }
    PatchSet { images, labels, indices: (0..n).collect(), side: 32 }
}

pub(super) fn config() -> TrainConfig {
    TrainConfig { learning_rate: 5e-4, ..TrainConfig::new("m.json".into(), "p".into(), tiny_network()) }
}

/// The method's recipe: SGD with time decay on MAPE through a softplus.
pub(super) fn method_config() -> TrainConfig {
    TrainConfig {
        optimizer: OptimizerKind::Sgd,
        schedule: Schedule::TimeDecay,
        loss: LossKind::Mape,
        log_output: false,
        weight_decay: 0.0,
        ..config()
    }
}

#[test]
fn mape_is_the_mean_relative_error_in_percent() {
    let device = Device::flex();
    let predicted = Tensor::<2>::from_data(TensorData::new(vec![11.0f32, 4.5], [2, 1]), &device);
    let target = Tensor::<2>::from_data(TensorData::new(vec![10.0f32, 5.0], [2, 1]), &device);
    let loss = mape_loss(predicted, target).into_scalar::<f32>();
    assert!((loss - 10.0).abs() < 1e-4, "{loss}");
}

#[test]
fn learning_rate_decays_with_steps() {
    let cfg = TrainConfig { learning_rate: 0.01, lr_decay: 0.01, ..method_config() };
    assert_eq!(cfg.learning_rate_at(0, 10), 0.01);
    assert!((cfg.learning_rate_at(100, 10) - 0.005).abs() < 1e-12);
}

#[test]
fn the_cosine_schedule_warms_up_then_falls_to_a_hundredth_of_its_peak() {
    let cfg = TrainConfig { learning_rate: 0.01, warmup_epochs: 1.0, epochs: 5, ..config() };
    let at = |step| cfg.learning_rate_at(step, 10);
    assert!((at(0) - 0.001).abs() < 1e-12, "{}", at(0));
    assert!(at(4) < at(5) && at(5) < at(9));
    assert!((at(10) - 0.01).abs() < 1e-9, "the peak after the warm-up: {}", at(10));
    assert!((0..49).all(|s| s < 10 || at(s + 1) < at(s)), "falls after the warm-up");
    assert!((at(49) - 1e-4).abs() < 1e-9, "the last step: {}", at(49));
}

#[test]
fn a_fresh_network_starts_at_the_median_label_and_the_log_loss_is_symmetric() {
    let device = Device::flex().autodiff();
    let set = striped_set(9);
    let cfg = config();
    let head = cfg.scale_head(&set);
    assert_eq!(head, ScaleHead::LogRelative { centre_px_per_mm: set.median_label() });
    let net = cfg.network.init(&device).with_scale_head(head).with_output_bias(set.median_label());
    let members: Vec<usize> = (0..9).collect();
    let (x, _) = set.batch(&members, &AugmentConfig::NONE, 0, 0, &device);
    let read = net.forward(x.clone()).into_data().try_to_vec::<f32>().unwrap();
    assert!(read.iter().all(|v| (v / 8.0).ln().abs() < 1.0), "near the median label 8: {read:?}");
    // Half and twice the truth cost the same in log units (not in MAPE: 100 % against 50 %).
    let (net, plain) = (net.valid(), Device::flex());
    let (one, _) = set.batch(&[0], &AugmentConfig::NONE, 0, 0, &plain);
    let read = net.forward(one.clone()).into_scalar::<f32>();
    let loss = |label: f32| {
        let y = Tensor::<2>::from_data(TensorData::new(vec![label], [1, 1]), &plain);
        let (log, mape) = batch_loss(&net, one.clone(), y, LossKind::LogL1);
        (log.into_scalar::<f32>(), mape)
    };
    let (over, over_mape) = loss(read / 2.0);
    let (under, under_mape) = loss(read * 2.0);
    assert!((over - under).abs() < 1e-3 * over && (over - 100.0 * 2f32.ln()).abs() < 0.1, "{over} vs {under}");
    assert!((over_mape - 100.0).abs() < 0.1 && (under_mape - 50.0).abs() < 0.1, "{over_mape} {under_mape}");
}

#[test]
fn the_log_loss_needs_the_scale_free_output() {
    let cfg = TrainConfig { log_output: false, ..config() };
    assert!(cfg.validate().unwrap_err().to_string().contains("--loss mape"));
    assert!(method_config().validate().is_ok());
}

#[test]
fn an_output_stuck_at_zero_is_a_collapse() {
    let labels = [2.0f32, 5.0, 9.5];
    assert!(output_collapsed(&[0.0, 1e-7, 0.0], &labels));
    assert!(!output_collapsed(&[0.0, 0.0, 0.5], &labels), "one live prediction is not a collapse");
    assert!(!output_collapsed(&[], &[]));
    assert!((mape(&[0.0, 0.0, 0.0], &labels) - 100.0).abs() < 1e-9);
}

#[test]
fn zoom_in_the_trainer_is_refused() {
    let cfg = TrainConfig { augment: AugmentConfig::default(), ..config() };
    assert!(cfg.validate().unwrap_err().to_string().contains("zoom"));
}

/// The first loss and the best of 25 SGD steps of the method's recipe on
/// 16 striped patches, the network seeded on `device` (an autodiff device).
pub(super) fn first_and_best_loss_of_sgd_steps(device: &Device) -> (f32, f32) {
    device.seed(3);
    let set = striped_set(16);
    let cfg = method_config();
    let mut net = cfg.network.init(device).with_scale_head(ScaleHead::Softplus).with_output_bias(set.median_label());
    let mut optim = cfg.optimizer();
    let members: Vec<usize> = (0..16).collect();
    let (x, y) = set.batch(&members, &AugmentConfig::NONE, 0, 0, device);
    let first = mape_loss(net.forward(x.clone()), y.clone()).into_scalar::<f32>();
    let mut best = f32::INFINITY;
    for step in 0..25 {
        let loss = mape_loss(net.forward(x.clone()), y.clone());
        let value = loss.clone().into_scalar::<f32>();
        assert!(value.is_finite(), "loss {value} at step {step}");
        best = best.min(value);
        let grads = GradientsParams::from_grads(loss.backward(), &net);
        net = optim.step(cfg.learning_rate_at(step, 1), net, grads);
    }
    (first, best.min(mape_loss(net.forward(x), y).into_scalar::<f32>()))
}

#[test]
fn sgd_steps_reduce_the_loss_on_a_tiny_network() {
    // The best loss of the run, not the last: on 16 samples the loss swings
    // from step to step, and the initial weights depend on what other tests
    // running at the same time drew from the device's generator (over 12
    // seeds, the loss after 25 steps was 0.15–0.48 of the first).
    let (first, best) = first_and_best_loss_of_sgd_steps(&Device::flex().autodiff());
    assert!(best < 0.5 * first, "loss {first} → at best {best}");
}

#[test]
fn batches_repeat_per_epoch_and_differ_between_epochs() {
    let set = striped_set(8);
    let device = Device::flex();
    let augment = TrainConfig::new("m".into(), "p".into(), tiny_network()).augment;
    let a = set.batch(&[0, 1, 2], &augment, 7, 1, &device).0.into_data();
    let b = set.batch(&[0, 1, 2], &augment, 7, 1, &device).0.into_data();
    let c = set.batch(&[0, 1, 2], &augment, 7, 2, &device).0.into_data();
    assert_eq!(a, b);
    assert_ne!(a, c);
    assert_eq!(set.epoch_order(7, 3), set.epoch_order(7, 3));
    assert_ne!(set.epoch_order(7, 3), set.epoch_order(7, 4));
}

#[test]
fn a_checkpoint_continues_exactly_where_it_stopped() {
    let device = Device::flex().autodiff();
    let set = striped_set(8);
    let cfg = config();
    let members: Vec<usize> = (0..8).collect();
    let (x, y) = set.batch(&members, &AugmentConfig::NONE, 0, 0, &device);
    let step = |net: ScaleNet, optim: &mut ModuleOptimizer| {
        let loss = mape_loss(net.forward(x.clone()), y.clone());
        let grads = GradientsParams::from_grads(loss.backward(), &net);
        optim.step(0.01, net, grads)
    };

    let mut optim = cfg.optimizer();
    let net = step(cfg.network.init(&device), &mut optim);
    let dir = tempfile::tempdir().unwrap();
    let ckpt = Checkpoint::new(dir.path().join("checkpoint"));
    let state = RunState { epochs_done: 1, steps: 1, head: Some(net.scale_head()), ..RunState::default() };
    ckpt.save(&net, &optim, &state).unwrap();

    // Straight on, and from the checkpoint: the momentum must have been kept.
    let straight = step(net, &mut optim);
    let read = ckpt.read_state().unwrap();
    assert_eq!(RunState { checksums: Default::default(), ..read.clone() }, state);
    assert_eq!(read.checksums.len(), 2, "{:?}", read.checksums);
    let (restored, mut restored_optim) = ckpt.load(&read, &cfg, &device).unwrap();
    let resumed = step(restored, &mut restored_optim);

    let probe = Tensor::<4>::random([2, 1, 32, 32], Distribution::Uniform(-1.0, 1.0), &Device::flex());
    let want = straight.valid().forward(probe.clone()).into_data();
    resumed.valid().forward(probe).into_data().assert_approx_eq::<f32>(&want, Tolerance::relative(1e-5));

    // One flipped byte in the optimiser's state, and the checkpoint is refused by name.
    let optim_file = dir.path().join("checkpoint/optim-0001.bpk");
    let mut bytes = std::fs::read(&optim_file).unwrap();
    let last = bytes.len() - 1;
    bytes[last] ^= 1;
    std::fs::write(&optim_file, bytes).unwrap();
    let err = ckpt.load(&read, &cfg, &device).map(|_| ()).unwrap_err().to_string();
    assert!(err.contains("optim-0001.bpk") && err.contains("checkpoint damaged"), "{err}");
}

#[test]
fn a_later_checkpoint_replaces_the_earlier_files() {
    let device = Device::flex().autodiff();
    let cfg = config();
    let net = cfg.network.init(&device);
    let optim = cfg.optimizer();
    let dir = tempfile::tempdir().unwrap();
    let ckpt = Checkpoint::new(dir.path().to_path_buf());
    for epoch in 1..=3 {
        ckpt.save(&net, &optim, &RunState { epochs_done: epoch, ..RunState::default() }).unwrap();
    }
    let mut names: Vec<String> =
        std::fs::read_dir(dir.path()).unwrap().map(|e| e.unwrap().file_name().into_string().unwrap()).collect();
    names.sort();
    assert_eq!(names, ["model-0003.bpk", "optim-0003.bpk", "state.json"]);
}

#[test]
fn a_warm_start_takes_the_model_files_weights_and_refuses_another_shape() {
    let device = Device::flex().autodiff();
    let cfg = config();
    let mut optim = cfg.optimizer();
    let set = striped_set(8);
    let members: Vec<usize> = (0..8).collect();
    let (x, y) = set.batch(&members, &AugmentConfig::NONE, 0, 0, &device);
    let net = cfg.network.init(&device);
    let loss = mape_loss(net.forward(x), y);
    let grads = GradientsParams::from_grads(loss.backward(), &net);
    let trained = optim.step(0.01, net, grads);

    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("m.lise");
    let meta = ModelMeta::new(cfg.network.clone(), 64.0, [2.0, 8.0], "stripes");
    model_file::write(&path, &trained.valid(), &meta).unwrap();

    let started = warm_start(&path, &cfg.network, &device).unwrap();
    let probe = Tensor::<4>::random([2, 1, 32, 32], Distribution::Uniform(-1.0, 1.0), &Device::flex());
    let want = trained.valid().forward(probe.clone()).into_data();
    started.valid().forward(probe).into_data().assert_approx_eq::<f32>(&want, Tolerance::relative(1e-5));
    // It trains: the loaded parameters take gradients.
    let (x, y) = set.batch(&members, &AugmentConfig::NONE, 0, 1, &device);
    let grads = GradientsParams::from_grads(mape_loss(started.forward(x), y).backward(), &started);
    assert!(!grads.is_empty());

    let wider = tiny_network().with_width(0.5);
    let err = warm_start(&path, &wider, &device).unwrap_err().to_string();
    assert!(err.contains("width 0.35") && err.contains("width 0.5"), "{err}");
}

/// Every float parameter of a network, in order: its id, whether it
/// trains, and its values.
#[derive(Default)]
struct Params(Vec<(String, bool, TensorData)>);

impl ModuleVisitor for Params {
    fn visit_float<const D: usize>(&mut self, param: &Param<Tensor<D>>) {
        let value = param.val();
        self.0.push((format!("{:?}", param.id), value.is_require_grad(), value.into_data()));
    }
}

fn params(net: &ScaleNet) -> Vec<(String, bool, TensorData)> {
    let mut all = Params::default();
    net.visit(&mut all);
    all.0
}

#[test]
fn frozen_blocks_stay_as_they_started_while_the_layers_after_them_train() {
    let device = Device::flex().autodiff();
    device.seed(5);
    let set = striped_set(8);
    let net = tiny_network().init(&device).with_output_bias(set.median_label()).freeze_first_blocks(3);
    let members: Vec<usize> = (0..8).collect();
    let (x, y) = set.batch(&members, &AugmentConfig::NONE, 0, 0, &device);
    let before = params(&net);
    let grads = GradientsParams::from_grads(mape_loss(net.forward(x), y).backward(), &net);
    let after = params(&SgdConfig::new().init().step(0.05, net, grads));
    let frozen = before.iter().filter(|(_, trains, _)| !trains).count();
    assert!(frozen > 0 && frozen < before.len(), "{frozen} of {} parameters frozen", before.len());
    for ((id, trains, was), (same, _, now)) in before.iter().zip(&after) {
        assert_eq!(id, same);
        assert!(*trains || was == now, "frozen {id} moved");
    }
    assert!(before.iter().zip(&after).any(|((_, trains, was), (_, _, now))| *trains && was != now), "nothing trained");
    let too_many = TrainConfig { frozen_blocks: 18, ..TrainConfig::new("m".into(), "p".into(), tiny_network()) };
    assert!(too_many.validate().unwrap_err().to_string().contains("17 bottleneck blocks"));
}
