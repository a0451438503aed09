//! Data-parallel training steps: a batch split among replicas of the network
//! that run forward and backward side by side, one thread each, and their
//! gradients averaged (weighted by their share of the batch) into one step.
//!
//! Why: at the network's sizes one replica's operations are too small for
//! flex to spread over the cores (a step keeps about 1.2 of 2 busy), while
//! independent replicas need no coordination until the average. The replicas
//! share the weights (a clone of a module shares its tensors), so the only
//! cost is the averaging. Batch norm then normalises each replica's slice of
//! the batch by that slice's statistics, as data-parallel training on
//! several GPUs does.
//!
//! Each replica is a fork of the network (`Module::fork`): it shares the
//! weights' values but records its own autodiff graph, since graphs that
//! meet at shared parameters lock each other. Batch norm's running
//! statistics are shared by every fork; each thread's update is kept apart
//! and the mean of them is taken after the step.

use super::{LossKind, batch_loss};
use crate::model::ScaleNet;
use burn::module::{Module, ModuleVisitor, Param};
use burn::optim::GradientsParams;
use burn::tensor::Tensor;

/// The batch's MAPE (%) and the gradients of its mean `loss`, from
/// `replicas` copies of `net` on consecutive slices of the batch.
pub fn step_gradients(
    net: &ScaleNet,
    x: Tensor<4>,
    y: Tensor<2>,
    loss: LossKind,
    replicas: usize,
) -> (f64, GradientsParams) {
    let n = x.dims()[0];
    if replicas <= 1 || n < 2 {
        return one_replica(net, x, y, loss);
    }
    let slices = slice_bounds(n, replicas);
    let device = x.device();
    let parts: Vec<(f64, f64, GradientsParams)> = std::thread::scope(|scope| {
        let running: Vec<_> = slices
            .iter()
            .map(|&(start, end)| {
                let net = net.clone().fork(&device);
                let (xs, ys) = (x.clone().narrow(0, start, end - start), y.clone().narrow(0, start, end - start));
                let share = (end - start) as f64 / n as f64;
                scope.spawn(move || {
                    let (loss, grads) = one_replica(&net, xs, ys, loss);
                    (share, loss, grads)
                })
            })
            .collect();
        running.into_iter().map(|r| r.join().expect("a training replica panicked")).collect()
    });
    let loss = parts.iter().map(|(share, loss, _)| share * loss).sum();
    let mut weighted: Vec<(f64, GradientsParams)> = parts.into_iter().map(|(share, _, g)| (share, g)).collect();
    let mut average = Average { parts: &mut weighted, out: GradientsParams::new() };
    net.visit(&mut average);
    merge_running_statistics(net);
    (loss, average.out)
}

/// Replaces each running statistic by the mean of the replicas' updates
/// (`train` takes that mean as it rebuilds the module, here thrown away:
/// the statistics are shared with `net`).
fn merge_running_statistics(net: &ScaleNet) {
    let _ = net.clone().train();
}

fn one_replica(net: &ScaleNet, x: Tensor<4>, y: Tensor<2>, loss: LossKind) -> (f64, GradientsParams) {
    let (loss, batch_mape) = batch_loss(net, x, y, loss);
    (batch_mape, GradientsParams::from_grads(loss.backward(), net))
}

/// `replicas` consecutive slices of `0..n`, as even as they can be, none empty.
fn slice_bounds(n: usize, replicas: usize) -> Vec<(usize, usize)> {
    let k = replicas.min(n);
    (0..k).map(|i| (i * n / k, (i + 1) * n / k)).collect()
}

/// Sums each parameter's gradients over the replicas, weighted by share.
struct Average<'a> {
    parts: &'a mut [(f64, GradientsParams)],
    out: GradientsParams,
}

impl ModuleVisitor for Average<'_> {
    fn visit_float<const D: usize>(&mut self, param: &Param<Tensor<D>>) {
        let mut sum: Option<Tensor<D>> = None;
        for (share, grads) in self.parts.iter_mut() {
            if let Some(g) = grads.remove::<D>(param.id) {
                let g = g.mul_scalar(*share);
                sum = Some(match sum {
                    Some(s) => s.add(g),
                    None => g,
                });
            }
        }
        if let Some(s) = sum {
            self.out.register(param.id, s);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::ScaleNetConfig;
    use burn::optim::SgdConfig;
    use burn::tensor::{Device, Distribution, Tolerance};

    fn tiny() -> (ScaleNet, Tensor<4>, Tensor<2>) {
        let device = Device::flex().autodiff();
        device.seed(5);
        let net = ScaleNetConfig::new()
            .with_width(0.35)
            .with_input_px(32)
            .with_head_width(16)
            .init(&device)
            .with_scale_head(crate::model::ScaleHead::LogRelative { centre_px_per_mm: 4.0 })
            .with_output_bias(4.0);
        let x = Tensor::<4>::random([6, 1, 32, 32], Distribution::Uniform(-1.0, 1.0), &device);
        let y = Tensor::<2>::random([6, 1], Distribution::Uniform(2.0, 8.0), &device);
        (net, x, y)
    }

    /// The network after one plain SGD step with `grads`, run on `x`.
    fn after_step(net: &ScaleNet, grads: GradientsParams, x: Tensor<4>) -> Tensor<2> {
        let mut sgd = SgdConfig::new().init();
        sgd.step(0.05, net.clone(), grads).forward(x)
    }

    #[test]
    fn replicas_step_by_the_share_weighted_mean_of_their_slices_gradients() {
        let (net, x, y) = tiny();
        let (loss, threaded) = step_gradients(&net, x.clone(), y.clone(), LossKind::LogL1, 2);
        let (a_loss, a) = one_replica(&net, x.clone().narrow(0, 0, 3), y.clone().narrow(0, 0, 3), LossKind::LogL1);
        let (b_loss, b) = one_replica(&net, x.clone().narrow(0, 3, 3), y.clone().narrow(0, 3, 3), LossKind::LogL1);
        assert!((loss - 0.5 * (a_loss + b_loss)).abs() < 1e-9, "{loss} vs {a_loss}, {b_loss}");
        let mut parts = vec![(0.5, a), (0.5, b)];
        let mut average = Average { parts: &mut parts, out: GradientsParams::new() };
        net.visit(&mut average);
        assert_eq!(threaded.len(), average.out.len());
        let (got, want) = (after_step(&net, threaded, x.clone()), after_step(&net, average.out, x.clone()));
        got.into_data().assert_approx_eq::<f32>(&want.into_data(), Tolerance::absolute(1e-5));
        // And the step moved the network: the averaged gradients are not empty.
        let (_, again) = step_gradients(&net, x.clone(), y, LossKind::LogL1, 2);
        let before = net.forward(x.clone()).into_data();
        assert_ne!(after_step(&net, again, x).into_data(), before);
    }

    #[test]
    fn replicas_update_the_running_statistics_by_their_mean() {
        let (net, x, y) = tiny();
        let probe = x.clone().narrow(0, 0, 2).without_autodiff();
        let untouched = net.valid().forward(probe.clone()).into_data();
        let (plain_net, _, _) = tiny();
        let _ = one_replica(&plain_net, x.clone(), y.clone(), LossKind::LogL1);
        let _ = step_gradients(&net, x, y, LossKind::LogL1, 2);
        let (replicated, plain) =
            (net.valid().forward(probe.clone()).into_data(), plain_net.valid().forward(probe).into_data());
        assert_ne!(replicated, untouched, "the running statistics moved");
        // Halves' statistics average to the whole batch's mean (not its variance): close, not equal.
        replicated.assert_approx_eq::<f32>(&plain, Tolerance::relative(0.05));
    }

    #[test]
    fn one_replica_is_the_plain_step() {
        let (net, x, y) = tiny();
        let (loss, grads) = step_gradients(&net, x.clone(), y.clone(), LossKind::LogL1, 1);
        let (plain_loss, plain) = one_replica(&net, x.clone(), y, LossKind::LogL1);
        assert_eq!(loss, plain_loss);
        after_step(&net, grads, x.clone())
            .into_data()
            .assert_approx_eq::<f32>(&after_step(&net, plain, x).into_data(), Tolerance::absolute(1e-6));
    }

    #[test]
    fn slices_cover_the_batch_evenly() {
        assert_eq!(slice_bounds(32, 2), vec![(0, 16), (16, 32)]);
        assert_eq!(slice_bounds(7, 3), vec![(0, 2), (2, 4), (4, 7)]);
        assert_eq!(slice_bounds(2, 4), vec![(0, 1), (1, 2)]);
    }
}
