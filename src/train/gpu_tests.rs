//! The training path on a GPU backend (`wgpu` or `vulkan` builds): a few
//! steps lower the loss there as on the CPU, and a checkpoint written on one
//! backend resumes on the other. CI runs these where wgpu's default adapter
//! is a software one (OpenGL, no Vulkan loader on the library path), so they
//! prove the path, not its speed.

use super::checkpoint::{Checkpoint, RunState};
use super::tests::{config, first_and_best_loss_of_sgd_steps, striped_set};
use super::*;
use burn::optim::GradientsParams;
use burn::tensor::{Distribution, Tolerance};

/// The GPU backend this build has (wgpu first).
fn gpu() -> Device {
    let backend = if cfg!(feature = "wgpu") { crate::model::Backend::Wgpu } else { crate::model::Backend::Vulkan };
    backend.device().expect("a GPU backend is compiled in")
}

/// One step of the run's optimiser at a fixed rate on the same eight patches.
fn step(net: ScaleNet, optim: &mut ModuleOptimizer, device: &Device) -> (ScaleNet, f32) {
    let set = striped_set(8);
    let members: Vec<usize> = (0..8).collect();
    let (x, y) = set.batch(&members, &AugmentConfig::NONE, 0, 0, device);
    let loss = mape_loss(net.forward(x), y);
    let value = loss.clone().into_scalar::<f32>();
    let grads = GradientsParams::from_grads(loss.backward(), &net);
    (optim.step(1e-3, net, grads), value)
}

#[test]
fn steps_on_the_gpu_lower_the_loss() {
    // As `sgd_steps_reduce_the_loss_on_a_tiny_network` does on the CPU. Over
    // seeds the CPU's best loss was 0.15–0.48 of the first; the GPU's
    // generator is shared with the other test here, so its draw varies too:
    // a margin above that spread.
    let (first, best) = first_and_best_loss_of_sgd_steps(&gpu().autodiff());
    assert!(best < 0.7 * first, "loss {first} → at best {best}");
}

#[test]
fn a_checkpoint_written_on_the_gpu_resumes_on_the_cpu_and_back() {
    let cfg = config();
    let (gpu, cpu) = (gpu().autodiff(), Device::flex().autodiff());
    let probe = Tensor::<4>::random([2, 1, 32, 32], Distribution::Uniform(-1.0, 1.0), &Device::flex());
    let read_on_cpu = |net: &ScaleNet| net.valid().to_device(&Device::flex()).forward(probe.clone()).into_data();
    for (from, to) in [(&gpu, &cpu), (&cpu, &gpu)] {
        let mut optim = cfg.optimizer();
        let (net, _) = step(cfg.network.init(from), &mut optim, from);
        let dir = tempfile::tempdir().unwrap();
        let ckpt = Checkpoint::new(dir.path().join("checkpoint"));
        let state = RunState { epochs_done: 1, steps: 1, head: Some(net.scale_head()), ..RunState::default() };
        ckpt.save(&net, &optim, &state).unwrap();
        let saved = read_on_cpu(&net);
        // Straight on where it was written, and resumed on the other backend:
        // the same weights, and the same next step (momentum kept) within
        // what two backends' arithmetic differs by after one step.
        let (straight, _) = step(net, &mut optim, from);
        let (restored, mut restored_optim) = ckpt.load(&ckpt.read_state().unwrap(), &cfg, to).unwrap();
        read_on_cpu(&restored).assert_approx_eq::<f32>(&saved, Tolerance::relative(1e-6));
        let (resumed, _) = step(restored, &mut restored_optim, to);
        read_on_cpu(&resumed)
            .assert_approx_eq::<f32>(&read_on_cpu(&straight), Tolerance::relative(1e-2).set_absolute(1e-3));
    }
}
