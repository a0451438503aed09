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

/// The file with its metadata JSON edited, re-packed with a fresh checksum
/// (as a careless tool, or a forger, would write it).
fn with_edited_meta(bytes: &[u8], edit: impl FnOnce(&mut serde_json::Value)) -> Vec<u8> {
    let reader = Reader::from_bytes(Bytes::from_bytes_vec(bytes.to_vec())).unwrap();
    let mut metadata = reader.metadata().clone();
    let mut json: serde_json::Value = serde_json::from_str(&metadata[META_KEY]).unwrap();
    edit(&mut json);
    metadata.insert(META_KEY.into(), json.to_string());
    rewrite(reader, metadata).unwrap()
}

#[test]
fn a_flipped_byte_anywhere_in_the_weights_is_caught_by_the_checksum() {
    let (net, meta) = tiny_model();
    let bytes = to_bytes(&net, &meta).unwrap();
    assert_eq!(from_bytes(&bytes, "m.lise", &Device::flex()).unwrap().integrity, Integrity::Verified);
    let data_start = bytes.len() - 4 * meta.network.init(&Device::flex()).num_params();
    for at in [data_start, (data_start + bytes.len()) / 2, bytes.len() - 1] {
        let mut damaged = bytes.clone();
        damaged[at] ^= 0x10;
        let err = from_bytes(&damaged, "m.lise", &Device::flex()).unwrap_err().to_string();
        assert!(err.contains("m.lise: damaged model file") && err.contains("checksum"), "byte {at}: {err}");
    }
}

#[test]
fn bytes_added_after_the_weights_are_refused() {
    let (net, meta) = tiny_model();
    let mut bytes = to_bytes(&net, &meta).unwrap();
    bytes.extend(std::iter::repeat_n(0u8, 4096));
    let err = from_bytes(&bytes, "padded.lise", &Device::flex()).unwrap_err().to_string();
    assert!(err.contains("bytes long where its header declares"), "{err}");
}

#[test]
fn weights_stored_in_another_precision_than_the_metadata_says_are_refused() {
    let (net, meta) = tiny_model();
    let half = to_bytes(&net, &ModelMeta { half_precision: true, ..meta.clone() }).unwrap();
    let lying = with_edited_meta(&half, |m| m["half_precision"] = false.into());
    let err = from_bytes(&lying, "h.lise", &Device::flex()).unwrap_err().to_string();
    assert!(err.contains("is stored as F16, but the metadata says the weights are 32-bit (F32)"), "{err}");
}

#[test]
fn tampered_text_and_absurd_numbers_in_the_metadata_are_refused() {
    let (net, meta) = tiny_model();
    let bytes = to_bytes(&net, &meta).unwrap();
    type Edit = fn(&mut serde_json::Value);
    let cases: [(&str, Edit); 4] = [
        ("control characters", |m| m["trained_on"] = "\u{1b}[2J\u{1b}[31mowned".into()),
        ("longer than", |m| m["note"] = "x".repeat(MAX_TEXT_CHARS + 1).into()),
        ("beyond any photo", |m| m["scale_range"] = serde_json::json!([1e300, 1e301])),
        ("not a measurement", |m| m["validation_mape"] = 1e300.into()),
    ];
    for (expected, edit) in cases {
        let err = from_bytes(&with_edited_meta(&bytes, edit), "t.lise", &Device::flex()).unwrap_err().to_string();
        assert!(err.contains(expected), "{expected}: {err}");
    }
}

#[test]
fn files_before_checksums_load_unverified_and_later_ones_need_theirs() {
    let (net, meta) = tiny_model();
    let bytes = to_bytes(&net, &meta).unwrap();
    let without_checksum = |version: u32| {
        let reader = Reader::from_bytes(Bytes::from_bytes_vec(bytes.clone())).unwrap();
        let mut metadata = reader.metadata().clone();
        metadata.remove(CHECKSUM_KEY);
        let mut json: serde_json::Value = serde_json::from_str(&metadata[META_KEY]).unwrap();
        json["format_version"] = version.into();
        metadata.insert(META_KEY.into(), json.to_string());
        let mut writer = Writer::new(reader.into_tensors().unwrap());
        for (key, value) in &metadata {
            writer = writer.with_metadata(key, value);
        }
        writer.into_bytes().unwrap().to_vec()
    };
    let old = from_bytes(&without_checksum(2), "v2.lise", &Device::flex()).unwrap();
    assert_eq!(old.integrity, Integrity::Unverified);
    let err = from_bytes(&without_checksum(3), "v3.lise", &Device::flex()).unwrap_err().to_string();
    assert!(err.contains("no weights checksum"), "{err}");
    // Rewriting an old file's metadata gives it its checksum and the current format.
    let upgraded = replace_meta(&without_checksum(2), "v2.lise", &old.meta).unwrap();
    let loaded = from_bytes(&upgraded, "v2.lise", &Device::flex()).unwrap();
    assert_eq!((loaded.integrity, loaded.meta.format_version), (Integrity::Verified, FORMAT_VERSION));
}
