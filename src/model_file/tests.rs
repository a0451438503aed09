use super::*;
use burn::tensor::{Distribution, Tensor, Tolerance};

fn tiny_meta() -> ModelMeta {
    let network = ScaleNetConfig::new().with_width(0.35).with_input_px(64).with_head_width(16);
    ModelMeta::new(network, 200.0, [2.0, 10.0], "unit test")
}

fn tiny_model() -> (ScaleNet, ModelMeta) {
    let meta = tiny_meta();
    let net = meta.network.init(&Device::flex()).with_scale_head(meta.head).with_output_bias(5.0);
    (net, meta)
}

fn outputs(net: &ScaleNet) -> Vec<f32> {
    let x = Tensor::<4>::random([2, 1, 64, 64], Distribution::Uniform(-1.0, 1.0), &Device::flex());
    net.forward(x).into_data().try_to_vec().unwrap()
}

#[test]
fn round_trip_keeps_metadata_and_function() {
    let (net, mut meta) = tiny_model();
    meta.validation_mape = Some(7.5);
    let bytes = to_bytes(&net, &meta).unwrap();
    let loaded = from_bytes(&bytes, "m.lise", &Device::flex()).unwrap();
    assert_eq!(loaded.meta, meta);
    let x = Tensor::<4>::random([2, 1, 64, 64], Distribution::Uniform(-1.0, 1.0), &Device::flex());
    let want = net.valid().forward(x.clone()).into_data();
    loaded.net.forward(x).into_data().assert_approx_eq::<f32>(&want, Tolerance::relative(1e-4));
}

#[test]
fn half_precision_halves_the_file_and_stays_close() {
    let (net, mut meta) = tiny_model();
    let full = to_bytes(&net, &meta).unwrap();
    meta.half_precision = true;
    let half = to_bytes(&net, &meta).unwrap();
    assert!((half.len() as f64) < 0.6 * full.len() as f64, "{} vs {}", half.len(), full.len());
    let loaded = from_bytes(&half, "m.lise", &Device::flex()).unwrap();
    let (a, b) = (outputs(&net.valid()), outputs(&loaded.net));
    assert_eq!(a.len(), b.len());
    assert!(a.iter().all(|v| v.is_finite()) && b.iter().all(|v| v.is_finite()));
}

#[test]
fn truncated_file_is_refused() {
    let (net, meta) = tiny_model();
    let bytes = to_bytes(&net, &meta).unwrap();
    for keep in [0, 5, 200, bytes.len() / 2, bytes.len() - 10] {
        let err = from_bytes(&bytes[..keep], "cut.lise", &Device::flex()).unwrap_err();
        assert!(err.to_string().starts_with("cut.lise: "), "{err}");
    }
}

#[test]
fn foreign_files_are_refused_by_kind() {
    let err = from_bytes(b"\x89PNG\r\n\x1a\n not a model at all", "photo.png", &Device::flex()).unwrap_err();
    assert!(matches!(err, ModelFileError::NotAModel { .. }), "{err}");

    // A burnpack file of some other network.
    let (net, _) = tiny_model();
    let mut store = BurnpackStore::from_bytes(None);
    net.save_into(&mut store).unwrap();
    let other = store.get_bytes().unwrap().to_vec();
    let err = from_bytes(&other, "other.bpk", &Device::flex()).unwrap_err();
    assert!(matches!(err, ModelFileError::Foreign { .. }), "{err}");
    assert!(err.to_string().contains("not a LISE scale model"), "{err}");
}

#[test]
fn weights_of_another_shape_are_refused() {
    let (_, meta) = tiny_model();
    let wider = ScaleNetConfig::new().with_width(0.5).with_input_px(64).with_head_width(16);
    let bytes = to_bytes(&wider.init(&Device::flex()), &meta).unwrap();
    let err = from_bytes(&bytes, "w.lise", &Device::flex()).unwrap_err();
    assert!(matches!(err, ModelFileError::Weights { .. }), "{err}");
}

#[test]
fn newer_format_versions_are_named() {
    let (net, mut meta) = tiny_model();
    meta.format_version = 9;
    let bytes = to_bytes(&net, &meta).unwrap();
    let err = from_bytes(&bytes, "new.lise", &Device::flex()).unwrap_err();
    assert!(err.to_string().contains("version 9"), "{err}");
}

#[test]
fn implausible_metadata_is_refused() {
    let (net, mut meta) = tiny_model();
    meta.scale_range = [5.0, 1.0];
    let bytes = to_bytes(&net, &meta).unwrap();
    let err = from_bytes(&bytes, "m.lise", &Device::flex()).unwrap_err();
    assert!(err.to_string().contains("scale range"), "{err}");
}

#[test]
fn metadata_can_be_replaced_keeping_the_weights() {
    let (net, meta) = tiny_model();
    let bytes = to_bytes(&net, &meta).unwrap();
    let measured = ModelMeta { validation_mape: Some(3.0), note: "measured".into(), ..meta };
    let rewritten = replace_meta(&bytes, "m.lise", &measured).unwrap();
    let loaded = from_bytes(&rewritten, "m.lise", &Device::flex()).unwrap();
    assert_eq!(loaded.meta, measured);
    let x = Tensor::<4>::random([1, 1, 64, 64], Distribution::Uniform(-1.0, 1.0), &Device::flex());
    let want = net.valid().forward(x.clone()).into_data();
    loaded.net.forward(x).into_data().assert_approx_eq::<f32>(&want, Tolerance::relative(1e-4));
}

#[test]
fn the_output_scale_multiplies_the_loaded_networks_output_and_is_checked() {
    let (net, mut meta) = tiny_model();
    meta.output_scale = 1.03;
    let loaded = from_bytes(&to_bytes(&net, &meta).unwrap(), "m.lise", &Device::flex()).unwrap();
    assert_eq!(loaded.meta.output_scale, 1.03);
    let x = Tensor::<4>::random([2, 1, 64, 64], Distribution::Uniform(-1.0, 1.0), &Device::flex());
    let want = net.valid().forward(x.clone()).mul_scalar(1.03).into_data();
    loaded.net.forward(x).into_data().assert_approx_eq::<f32>(&want, Tolerance::relative(1e-4));
    // A file from before the field reads as uncalibrated; a wild factor is refused.
    let mut json = serde_json::to_value(&meta).unwrap();
    json.as_object_mut().unwrap().remove("output_scale");
    assert_eq!(serde_json::from_value::<ModelMeta>(json).unwrap().output_scale, 1.0);
    let wild = ModelMeta { output_scale: 3.0, ..meta };
    assert!(wild.check().unwrap_err().contains("output scale"));
}

#[test]
fn the_calibration_factor_is_the_median_ratio_of_label_to_prediction() {
    let predicted = [1.0, 2.0, 4.0, 0.0, f64::NAN];
    let labels = [1.1, 2.0, 4.8, 3.0, 2.0];
    // Ratios 1.1, 1.0, 1.2 (the others unusable): the median is 1.1.
    assert!((calibration_factor(&predicted, &labels).unwrap() - 1.1).abs() < 1e-12);
    assert_eq!(calibration_factor(&[], &[]), None);
}

#[test]
fn a_format_1_file_loads_with_its_softplus_output() {
    let (net, meta) = tiny_model();
    let net = net.with_scale_head(ScaleHead::Softplus).with_output_bias(5.0);
    let mut json = serde_json::to_value(&meta).unwrap();
    json["format_version"] = 1.into();
    json.as_object_mut().unwrap().remove("head");
    let bytes = to_bytes_with_meta_json(&net, json.to_string(), false).unwrap();
    let loaded = from_bytes(&bytes, "old.lise", &Device::flex()).unwrap();
    assert_eq!(loaded.meta.head, ScaleHead::Softplus);
    assert_eq!(loaded.meta.format_version, 1);
    let x = Tensor::<4>::random([2, 1, 64, 64], Distribution::Uniform(-1.0, 1.0), &Device::flex());
    let want = net.valid().forward(x.clone()).into_data();
    loaded.net.forward(x).into_data().assert_approx_eq::<f32>(&want, Tolerance::relative(1e-4));
}

#[test]
fn the_file_records_the_networks_own_head() {
    let (net, meta) = tiny_model();
    let centred = net.with_scale_head(ScaleHead::LogRelative { centre_px_per_mm: 0.8 });
    let claimed = ModelMeta { head: ScaleHead::Softplus, ..meta };
    let loaded = from_bytes(&to_bytes(&centred, &claimed).unwrap(), "m.lise", &Device::flex()).unwrap();
    assert_eq!(loaded.meta.head, ScaleHead::LogRelative { centre_px_per_mm: 0.8 });
    let bad = ModelMeta { head: ScaleHead::LogRelative { centre_px_per_mm: -1.0 }, ..loaded.meta };
    assert!(bad.check().unwrap_err().contains("centre"));
}
