//! One model from several: every weight the mean of the models' weights.
//!
//! Why: a structure's model fine-tuned from the same start with different
//! seeds lands in the same basin, and each run's error on the part of the
//! surface it never saw is partly the run's own draw. The mean of their
//! weights (a "model soup") keeps one network, so the estimate costs what
//! one model costs, in the app as on the command line.
//!
//! Batch norm's running statistics are averaged too, which is only a start:
//! the mean network's layers give other statistics (two fine-tunes' mean
//! read 6–10 % low with them), which `train::refresh_running_statistics`
//! measures afresh on the training patches. The result is uncalibrated: its
//! output scale is the geometric mean of the models' and its interval is
//! dropped, for `lise calibrate` to fit again.

use super::{ModelFileError, ModelMeta, Reader, rewrite, verify};
use burn::store::burn_pack::Tensor as PackTensor;
use burn::tensor::{Bytes, DType, f16};

/// The model file whose weights are the mean of `models`' (name, bytes),
/// with the first model's metadata but for what the mean changes: its
/// output scale, interval, validation and test error, and a note naming
/// the models. Refuses models of different networks, heads, patch sizes or
/// precisions, naming the first that differs and how.
pub fn average(models: &[(&str, &[u8])]) -> Result<Vec<u8>, ModelFileError> {
    let Some(&(first_name, first_bytes)) = models.first() else {
        return Err(ModelFileError::Write("no model to average".into()));
    };
    let (first_meta, _) = verify(first_bytes, first_name)?;
    let mut tensor_sets = Vec::with_capacity(models.len());
    let mut output_scales = Vec::with_capacity(models.len());
    for &(name, bytes) in models {
        let (meta, _) = verify(bytes, name)?;
        check_alike(&first_meta, first_name, &meta, name)?;
        output_scales.push(meta.output_scale);
        let reader = reader_of(bytes, name)?;
        tensor_sets.push(reader.into_tensors().map_err(|e| damaged(name, e.to_string()))?);
    }
    let mean = mean_tensors(&tensor_sets, models)?;
    let meta = averaged_meta(first_meta, models, &output_scales);
    let reader = reader_of(first_bytes, first_name)?;
    let mut metadata = reader.metadata().clone();
    metadata.insert(
        super::META_KEY.into(),
        serde_json::to_string(&meta).map_err(|e| ModelFileError::Write(e.to_string()))?,
    );
    let packed = super::writer_of(mean, &metadata).into_bytes().map_err(|e| ModelFileError::Write(e.to_string()))?;
    // Through `rewrite`, for the checksum of the new weights.
    rewrite(reader_of(&packed, first_name)?, metadata)
}

fn reader_of(bytes: &[u8], name: &str) -> Result<Reader, ModelFileError> {
    Reader::from_bytes(Bytes::from_bytes_vec(bytes.to_vec()))
        .map_err(|e| ModelFileError::NotAModel { name: name.into(), reason: e.to_string() })
}

fn damaged(name: &str, reason: String) -> ModelFileError {
    ModelFileError::Damaged { name: name.into(), reason }
}

/// The weights of models that differ in any of these mean nothing averaged.
fn check_alike(first: &ModelMeta, first_name: &str, meta: &ModelMeta, name: &str) -> Result<(), ModelFileError> {
    let differs = |what: &str, a: String, b: String| {
        Err(ModelFileError::Weights {
            name: name.into(),
            reason: format!("cannot be averaged with {first_name}: its {what} is {b}, not {a}"),
        })
    };
    if meta.network != first.network {
        return differs("network", format!("{:?}", first.network), format!("{:?}", meta.network));
    }
    if meta.head != first.head {
        return differs("output head", format!("{:?}", first.head), format!("{:?}", meta.head));
    }
    if meta.patch_px != first.patch_px {
        return differs("patch side", format!("{} px", first.patch_px), format!("{} px", meta.patch_px));
    }
    if meta.half_precision != first.half_precision {
        let precision = |half: bool| if half { "16-bit".to_string() } else { "32-bit".to_string() };
        return differs("precision", precision(first.half_precision), precision(meta.half_precision));
    }
    Ok(())
}

/// Tensor by tensor (a reader gives them in name order), the mean of the
/// models' values, computed in f64 and stored in the tensor's own type.
fn mean_tensors(sets: &[Vec<PackTensor>], models: &[(&str, &[u8])]) -> Result<Vec<PackTensor>, ModelFileError> {
    let first = &sets[0];
    let (first_name, _) = models[0];
    for (set, &(name, _)) in sets.iter().zip(models) {
        if set.len() != first.len() {
            return Err(ModelFileError::Weights {
                name: name.into(),
                reason: format!("holds {} tensors, {first_name} {}", set.len(), first.len()),
            });
        }
    }
    let mut out = Vec::with_capacity(first.len());
    for (i, tensor) in first.iter().enumerate() {
        let mut sum = vec![0f64; tensor.shape.iter().product()];
        for (set, &(name, _)) in sets.iter().zip(models) {
            let other = set.get(i).filter(|t| t.name == tensor.name).ok_or_else(|| ModelFileError::Weights {
                name: name.into(),
                reason: format!("has no tensor {} where {first_name} has one", tensor.name),
            })?;
            if other.shape != tensor.shape || other.dtype != tensor.dtype {
                return Err(ModelFileError::Weights {
                    name: name.into(),
                    reason: format!(
                        "tensor {} is {:?} {:?}, in {first_name} {:?} {:?}",
                        tensor.name, other.dtype, other.shape, tensor.dtype, tensor.shape
                    ),
                });
            }
            let bytes = other.to_bytes().map_err(|e| damaged(name, e.to_string()))?;
            add_values(&mut sum, &bytes, other.dtype).map_err(|reason| damaged(name, reason))?;
        }
        let n = sets.len() as f64;
        let bytes = encode(sum.iter().map(|s| s / n), tensor.dtype);
        out.push(PackTensor::new(
            tensor.name.clone(),
            tensor.dtype,
            tensor.shape.clone(),
            tensor.param_id,
            Bytes::from_bytes_vec(bytes),
        ));
    }
    Ok(out)
}

/// Adds the little-endian values of `bytes` to `sum`.
fn add_values(sum: &mut [f64], bytes: &[u8], dtype: DType) -> Result<(), String> {
    let width = match dtype {
        DType::F32 => 4,
        DType::F16 => 2,
        other => return Err(format!("a tensor of {other:?}, which a model's weights never are")),
    };
    if bytes.len() != sum.len() * width {
        return Err(format!("a tensor of {} bytes where its shape needs {}", bytes.len(), sum.len() * width));
    }
    for (s, chunk) in sum.iter_mut().zip(bytes.chunks_exact(width)) {
        *s += match dtype {
            DType::F32 => f64::from(f32::from_le_bytes([chunk[0], chunk[1], chunk[2], chunk[3]])),
            _ => f64::from(f16::from_le_bytes([chunk[0], chunk[1]]).to_f32()),
        };
    }
    Ok(())
}

/// The values as little-endian bytes of `dtype` (F32 or F16, as checked by
/// [`add_values`]).
fn encode(values: impl Iterator<Item = f64>, dtype: DType) -> Vec<u8> {
    match dtype {
        DType::F32 => values.flat_map(|v| (v as f32).to_le_bytes()).collect(),
        _ => values.flat_map(|v| f16::from_f64(v).to_le_bytes()).collect(),
    }
}

/// The first model's metadata, but for what no longer holds of the mean.
fn averaged_meta(first: ModelMeta, models: &[(&str, &[u8])], output_scales: &[f64]) -> ModelMeta {
    let log_mean = output_scales.iter().map(|s| s.ln()).sum::<f64>() / output_scales.len() as f64;
    let names: Vec<&str> = models.iter().map(|&(name, _)| name).collect();
    let mut note = format!("the mean of the weights of {} models: {}", models.len(), names.join(", "));
    if note.chars().count() > super::MAX_TEXT_CHARS {
        note = format!("the mean of the weights of {} models, the first {}", models.len(), names[0]);
    }
    ModelMeta {
        output_scale: log_mean.exp(),
        reliability: None,
        validation_mape: None,
        test_error: None,
        note,
        ..first
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::ScaleNetConfig;
    use crate::model_file::{from_bytes, to_bytes};
    use burn::tensor::{Device, Distribution, Tensor, Tolerance};

    fn model(seed_bias: f64, output_scale: f64) -> Vec<u8> {
        let network = ScaleNetConfig::new().with_width(0.35).with_input_px(64).with_head_width(16);
        let meta = ModelMeta { output_scale, ..ModelMeta::new(network, 200.0, [2.0, 10.0], "unit test") };
        let net = meta.network.init(&Device::flex()).with_scale_head(meta.head).with_output_bias(seed_bias);
        to_bytes(&net, &meta).unwrap()
    }

    fn values(bytes: &[u8]) -> Vec<(String, Vec<f32>)> {
        let reader = reader_of(bytes, "m").unwrap();
        let tensors = reader.into_tensors().unwrap();
        tensors
            .iter()
            .map(|t| {
                let raw = t.to_bytes().unwrap();
                let v = raw.chunks_exact(4).map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]])).collect();
                (t.name.clone(), v)
            })
            .collect()
    }

    #[test]
    fn every_weight_is_the_mean_of_the_models_weights() {
        let (a, b) = (model(1.0, 1.0), model(3.0, 1.0));
        let mean = average(&[("a.lise", &a), ("b.lise", &b)]).unwrap();
        let (va, vb, vm) = (values(&a), values(&b), values(&mean));
        assert_eq!(vm.len(), va.len());
        let mut differing = 0;
        for (((name, x), (_, y)), (mean_name, m)) in va.iter().zip(&vb).zip(&vm) {
            assert_eq!(name, mean_name);
            for ((x, y), m) in x.iter().zip(y).zip(m) {
                assert!((m - (x + y) / 2.0).abs() <= 1e-6 * (1.0 + m.abs()), "{name}: {x} and {y} gave {m}");
                differing += usize::from(x != y);
            }
        }
        assert!(differing > 1000, "the two random models should differ almost everywhere ({differing})");
    }

    #[test]
    fn the_mean_of_one_model_is_that_model_and_a_valid_file() {
        let a = model(2.0, 1.2);
        let mean = average(&[("a.lise", &a)]).unwrap();
        let (one, same) =
            (from_bytes(&a, "a", &Device::flex()).unwrap(), from_bytes(&mean, "mean", &Device::flex()).unwrap());
        assert_eq!(same.integrity, crate::model_file::Integrity::Verified);
        assert!((same.meta.output_scale - 1.2).abs() < 1e-12);
        assert!(same.meta.note.contains("a.lise"), "{}", same.meta.note);
        let x = Tensor::<4>::random([2, 1, 64, 64], Distribution::Uniform(-1.0, 1.0), &Device::flex());
        same.net
            .forward(x.clone())
            .into_data()
            .assert_approx_eq::<f32>(&one.net.forward(x).into_data(), Tolerance::relative(1e-5));
    }

    #[test]
    fn the_output_scale_is_the_models_geometric_mean() {
        let (a, b) = (model(1.0, 0.5), model(1.0, 2.0));
        let mean = average(&[("a.lise", &a), ("b.lise", &b)]).unwrap();
        let meta = from_bytes(&mean, "mean", &Device::flex()).unwrap().meta;
        assert!((meta.output_scale - 1.0).abs() < 1e-12, "{}", meta.output_scale);
        assert!(meta.reliability.is_none() && meta.validation_mape.is_none());
    }

    #[test]
    fn models_of_other_networks_are_refused_by_name() {
        let a = model(1.0, 1.0);
        let network = ScaleNetConfig::new().with_width(0.5).with_input_px(64).with_head_width(16);
        let meta = ModelMeta::new(network, 200.0, [2.0, 10.0], "unit test");
        let wide = to_bytes(&meta.network.init(&Device::flex()).with_scale_head(meta.head), &meta).unwrap();
        let err = average(&[("a.lise", &a), ("wide.lise", &wide)]).unwrap_err().to_string();
        assert!(err.starts_with("wide.lise: ") && err.contains("network"), "{err}");
        let err = average(&[("a.lise", &a), ("junk.lise", b"not a model")]).unwrap_err().to_string();
        assert!(err.starts_with("junk.lise: "), "{err}");
        assert!(average(&[]).is_err());
    }
}
