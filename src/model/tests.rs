use super::*;
use burn::tensor::{Distribution, Tolerance};

fn tiny() -> ScaleNetConfig {
    ScaleNetConfig::new().with_width(0.35).with_input_px(64).with_head_width(32)
}

#[test]
fn channel_rounding_follows_mobilenet_v2() {
    assert_eq!(make_divisible(32.0), 32);
    assert_eq!(make_divisible(32.0 * 0.35), 16);
    assert_eq!(make_divisible(16.0 * 0.35), 8);
    assert_eq!(make_divisible(24.0 * 0.5), 16);
    assert_eq!(make_divisible(320.0 * 0.35), 112);
    assert_eq!(tiny().last_channels(), 1280);
    assert_eq!(ScaleNetConfig::new().with_width(1.4).last_channels(), 1792);
}

#[test]
fn table_5_2_network_has_the_published_parameter_count() {
    // 3,864,257 trainable parameters for one input channel, as PyTorch counts them.
    let net = ScaleNetConfig::new().init(&Device::flex());
    assert_eq!(net.trainable_params(), 3_864_257);
}

#[test]
fn output_is_one_non_negative_scale_per_patch() {
    let device = Device::flex();
    for head in [ScaleHead::LogRelative { centre_px_per_mm: 2.0 }, ScaleHead::Softplus] {
        let net = tiny().init(&device).with_scale_head(head).with_output_bias(-5.0);
        let x = Tensor::<4>::random([3, 1, 64, 64], Distribution::Uniform(-1.0, 1.0), &device);
        let y = net.forward(x);
        assert_eq!(y.dims(), [3, 1]);
        let values = y.into_data().try_to_vec::<f32>().unwrap();
        assert!(values.iter().all(|v| *v >= 0.0), "{head:?}: {values:?}");
    }
}

#[test]
fn the_log_relative_head_reads_the_centre_times_exp_of_the_last_layer() {
    let device = Device::flex();
    let net = tiny().init(&device).with_scale_head(ScaleHead::LogRelative { centre_px_per_mm: 0.7 });
    let x = Tensor::<4>::random([3, 1, 64, 64], Distribution::Uniform(-1.0, 1.0), &device);
    let raw = net.forward_raw(x.clone()).into_data().try_to_vec::<f32>().unwrap();
    let scale = net.forward(x).into_data().try_to_vec::<f32>().unwrap();
    for (z, s) in raw.iter().zip(&scale) {
        assert!((0.7 * z.exp() - s).abs() < 1e-5 * s.max(1.0), "z {z} → {s}");
    }
    assert!((ScaleHead::LogRelative { centre_px_per_mm: 0.7 }.raw_for(1.4) - 2f64.ln()).abs() < 1e-12);
}

#[test]
fn output_bias_sets_the_starting_scale() {
    let device = Device::flex();
    for head in [ScaleHead::LogRelative { centre_px_per_mm: 9.0 }, ScaleHead::Softplus] {
        let net = tiny().init(&device).with_scale_head(head).with_output_bias(4.0);
        let x = Tensor::<4>::zeros([2, 1, 64, 64], &device);
        let values = net.forward(x).into_data().try_to_vec::<f32>().unwrap();
        // The dense layers add something, but the bias dominates a fresh network.
        assert!(values.iter().all(|v| (v - 4.0).abs() < 2.0), "{head:?}: {values:?}");
    }
}

#[test]
fn folding_for_inference_computes_the_same_function() {
    let device = Device::flex().autodiff();
    let net = tiny().init(&device);
    // A few training-mode passes move the running statistics off their defaults.
    for _ in 0..3 {
        let x = Tensor::<4>::random([4, 1, 64, 64], Distribution::Normal(0.3, 0.8), &device);
        let _ = net.forward(x);
    }
    let net = net.valid();
    let x = Tensor::<4>::random([2, 1, 64, 64], Distribution::Uniform(-1.0, 1.0), &Device::flex());
    let plain = net.forward(x.clone());
    let folded = net.fold_for_inference();
    assert!(folded.is_folded());
    assert_eq!(folded.dense.weight.dims(), [1280, 1], "the head's dense layers are one");
    folded.forward(x).into_data().assert_approx_eq::<f32>(&plain.into_data(), Tolerance::relative(1e-4));
}

#[test]
fn bad_configurations_are_named() {
    assert!(ScaleNetConfig::new().with_width(0.0).check().unwrap_err().contains("width"));
    assert!(ScaleNetConfig::new().with_input_px(8).check().unwrap_err().contains("input size"));
    assert!(ScaleNetConfig::new().check().is_ok());
}
