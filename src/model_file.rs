//! The model file: one burnpack file holding the network's weights and, in
//! its metadata, everything needed to use them right — the network's shape,
//! the patch size in source pixels, the input normalisation, the scale range
//! seen in training and the accuracy measured on held-out scenes.
//!
//! The same bytes load natively and in the browser. Loading checks the file
//! before trusting it and refuses a foreign, truncated or mismatched file
//! with a message that says which and why.

use crate::model::{ScaleHead, ScaleNet, ScaleNetConfig};
use burn::module::Module;
use burn::store::burn_pack::{Reader, Writer};
use burn::store::{BurnpackStore, HalfPrecisionAdapter, ModuleSnapshot};
use burn::tensor::{Bytes, Device};
use serde::{Deserialize, Serialize};

/// Metadata key naming the kind of file; only LISE scale models carry it.
pub const KIND_KEY: &str = "lise.kind";
/// Its value.
pub const KIND: &str = "lise-scale-model";
/// Metadata key of the JSON [`ModelMeta`].
pub const META_KEY: &str = "lise.meta";
/// The layout of [`ModelMeta`] this code writes. Version 2 added
/// [`ModelMeta::head`] (the scale-free output); version 1 files, whose
/// networks all end in a softplus, still load.
pub const FORMAT_VERSION: u32 = 2;
/// The oldest layout this code reads.
pub const OLDEST_FORMAT_VERSION: u32 = 1;
/// The usual file name extension.
pub const EXTENSION: &str = "lise";

/// How patch pixel levels become network inputs.
pub const NORMALISATION: &str = "level / 127.5 - 1 (8-bit gray to [-1, 1])";

/// What a model is and how far to trust it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ModelMeta {
    pub format_version: u32,
    pub network: ScaleNetConfig,
    /// Side of the square patch in source pixels that the network reads
    /// (cut and resampled to `network.input_px`).
    pub patch_px: f64,
    pub normalisation: String,
    /// Smallest and largest training label, px/mm: estimates outside it are extrapolation.
    pub scale_range: [f64; 2],
    /// What it was trained on, in words (e.g. "synthetic concrete, asphalt, masonry").
    pub trained_on: String,
    /// Best validation MAPE (%), per patch.
    pub validation_mape: Option<f64>,
    /// Held-out test error (%), per image aggregated by median: mean and median.
    pub test_error: Option<TestError>,
    /// Epochs trained.
    pub epochs: usize,
    /// Weights stored as 16-bit floats (half the size; loaded back as 32-bit).
    pub half_precision: bool,
    /// Free-form note: the command that made it, a date.
    #[serde(default)]
    pub note: String,
    /// What the network's output is multiplied by: the median of label over
    /// prediction on the validation patches. MAPE, the training loss, is
    /// least for a prediction below the median of the labels a patch could
    /// have (it weighs an overestimate of a small label more), so a trained
    /// network reads a few % low; this undoes it (3 % on the demo survey).
    /// Files without it read as 1.
    #[serde(default = "no_calibration")]
    pub output_scale: f64,
    /// How the network's last layer becomes a scale; format-1 files have
    /// none and read as [`ScaleHead::Softplus`]. Written from the network
    /// itself by [`to_bytes`].
    #[serde(default = "format_1_head")]
    pub head: ScaleHead,
    /// How far its photo estimates held on validation photos, for the
    /// interval each estimate states (`lise calibrate` fits it).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reliability: Option<crate::estimate::Reliability>,
}

fn no_calibration() -> f64 {
    1.0
}

fn format_1_head() -> ScaleHead {
    ScaleHead::Softplus
}

/// The calibration factor of [`ModelMeta::output_scale`] for predictions of
/// patches with known labels: the median of `label / predicted`, `None`
/// without a usable pair.
pub fn calibration_factor(predicted: &[f64], labels: &[f64]) -> Option<f64> {
    let mut ratios: Vec<f64> = predicted
        .iter()
        .zip(labels)
        .filter(|(p, l)| p.is_finite() && **p > 0.0 && l.is_finite() && **l > 0.0)
        .map(|(p, l)| l / p)
        .collect();
    ratios.sort_by(f64::total_cmp);
    crate::stats::quantile(&ratios, 0.5)
}

/// Accuracy on the held-out scenes, in absolute percentage error.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TestError {
    pub images: usize,
    pub median_aggregated_mean: f64,
    pub median_aggregated_median: f64,
    /// Shares (0–1) of the images within 10 % and 20 % of the truth.
    pub within_10_percent: f64,
    pub within_20_percent: f64,
}

impl ModelMeta {
    /// Metadata for a network with nothing measured yet.
    pub fn new(network: ScaleNetConfig, patch_px: f64, scale_range: [f64; 2], trained_on: &str) -> Self {
        ModelMeta {
            format_version: FORMAT_VERSION,
            network,
            patch_px,
            normalisation: NORMALISATION.into(),
            scale_range,
            trained_on: trained_on.into(),
            validation_mape: None,
            test_error: None,
            epochs: 0,
            half_precision: false,
            note: String::new(),
            output_scale: 1.0,
            head: ScaleHead::LogRelative { centre_px_per_mm: (scale_range[0] * scale_range[1]).sqrt() },
            reliability: None,
        }
    }

    /// Why these metadata cannot describe a usable model, if they cannot.
    pub fn check(&self) -> Result<(), String> {
        self.network.check()?;
        if !(self.patch_px.is_finite() && self.patch_px >= 8.0) {
            return Err(format!("patch size {} px is not usable", self.patch_px));
        }
        let [lo, hi] = self.scale_range;
        if !(lo.is_finite() && hi.is_finite() && lo > 0.0 && hi >= lo) {
            return Err(format!("scale range {lo}–{hi} px/mm is not a range of positive scales"));
        }
        if self.normalisation != NORMALISATION {
            return Err(format!("input normalisation {:?} is not the one this program uses", self.normalisation));
        }
        if !(self.output_scale.is_finite() && (0.5..=2.0).contains(&self.output_scale)) {
            return Err(format!("output scale {} is not a calibration factor (0.5–2)", self.output_scale));
        }
        self.head.check()?;
        self.reliability.as_ref().map_or(Ok(()), crate::estimate::Reliability::check)
    }

    /// The patches this model reads: their side in the photo and the
    /// network's input side they are resampled to (the model decides them,
    /// not the caller).
    pub fn patch_spec(&self) -> crate::patches::PatchSpec {
        crate::patches::PatchSpec { size_px: self.patch_px, out_px: self.network.input_px as u32 }
    }

    /// What the estimator needs to judge an estimate of this model.
    pub fn limits(&self) -> crate::estimate::ModelLimits<'_> {
        crate::estimate::ModelLimits { scale_range: self.scale_range, reliability: self.reliability.as_ref() }
    }

    /// One line for people: "MobileNetV2 ×0.35, 128 px input from 384 px patches, 2.0–10.0 px/mm".
    pub fn summary(&self) -> String {
        format!(
            "MobileNetV2 ×{} on {} px input from {:.0} px patches, trained on {:.2}–{:.2} px/mm ({})",
            self.network.width,
            self.network.input_px,
            self.patch_px,
            self.scale_range[0],
            self.scale_range[1],
            self.trained_on
        )
    }
}

/// Why a model file was refused.
#[derive(Debug, thiserror::Error)]
pub enum ModelFileError {
    #[error("{name}: not a model file (a LISE model is a burnpack file that `lise train` writes): {reason}")]
    NotAModel { name: String, reason: String },
    #[error("{name}: a burnpack file, but not a LISE scale model (no {KIND_KEY:?} = {KIND:?} in its metadata)")]
    Foreign { name: String },
    #[error(
        "{name}: model format version {found}; this program reads versions {OLDEST_FORMAT_VERSION} to {FORMAT_VERSION} \
         (a newer LISE wrote it?)"
    )]
    Version { name: String, found: u32 },
    #[error("{name}: damaged model metadata: {reason}")]
    Metadata { name: String, reason: String },
    #[error("{name}: the weights do not fit the network the file declares: {reason}")]
    Weights { name: String, reason: String },
    #[error("cannot write the model: {0}")]
    Write(String),
    #[error("{name}: {source}")]
    Io { name: String, source: std::io::Error },
}

/// A loaded model: the network, ready for inference, and what it is.
#[derive(Debug)]
pub struct LoadedModel {
    pub net: ScaleNet,
    pub meta: ModelMeta,
}

/// The model file's bytes for `net` with `meta` (its `half_precision` field
/// decides how the weights are stored; the head recorded is the network's
/// own, whatever `meta` says, since the weights mean nothing without it).
pub fn to_bytes(net: &ScaleNet, meta: &ModelMeta) -> Result<Vec<u8>, ModelFileError> {
    let meta = &ModelMeta { head: net.scale_head(), ..meta.clone() };
    let json = serde_json::to_string(meta).map_err(|e| ModelFileError::Write(e.to_string()))?;
    to_bytes_with_meta_json(net, json, meta.half_precision)
}

/// The model file's bytes for `net` with the metadata `json` as it stands.
fn to_bytes_with_meta_json(net: &ScaleNet, json: String, half_precision: bool) -> Result<Vec<u8>, ModelFileError> {
    let mut store = BurnpackStore::from_bytes(None).metadata(KIND_KEY, KIND).metadata(META_KEY, json);
    if half_precision {
        store = store.with_to_adapter(HalfPrecisionAdapter::new());
    }
    // `valid` settles the lazily updated batch-norm statistics of a network
    // fresh from training; saving alone would store them one update behind.
    net.valid().save_into(&mut store).map_err(|e| ModelFileError::Write(e.to_string()))?;
    let bytes = store.get_bytes().map_err(|e| ModelFileError::Write(e.to_string()))?;
    Ok(bytes.to_vec())
}

/// Reads only the metadata, checking that the file is a LISE model.
pub fn read_meta(bytes: &[u8], name: &str) -> Result<ModelMeta, ModelFileError> {
    let reader = Reader::from_bytes(Bytes::from_bytes_vec(bytes.to_vec()))
        .map_err(|e| ModelFileError::NotAModel { name: name.into(), reason: e.to_string() })?;
    let metadata = reader.metadata();
    if metadata.get(KIND_KEY).map(String::as_str) != Some(KIND) {
        return Err(ModelFileError::Foreign { name: name.into() });
    }
    let json = metadata
        .get(META_KEY)
        .ok_or_else(|| ModelFileError::Metadata { name: name.into(), reason: format!("no {META_KEY:?} entry") })?;
    let value: serde_json::Value = serde_json::from_str(json)
        .map_err(|e| ModelFileError::Metadata { name: name.into(), reason: format!("not JSON: {e}") })?;
    match value.get("format_version").and_then(|v| v.as_u64()) {
        Some(v) if (u64::from(OLDEST_FORMAT_VERSION)..=u64::from(FORMAT_VERSION)).contains(&v) => {}
        Some(v) => return Err(ModelFileError::Version { name: name.into(), found: v as u32 }),
        None => return Err(ModelFileError::Metadata { name: name.into(), reason: "no format_version".into() }),
    }
    let meta: ModelMeta = serde_json::from_value(value)
        .map_err(|e| ModelFileError::Metadata { name: name.into(), reason: e.to_string() })?;
    meta.check().map_err(|reason| ModelFileError::Metadata { name: name.into(), reason })?;
    Ok(meta)
}

/// The same file with new metadata (e.g. the test error once measured): the
/// weights, and the head they were trained with, are kept as they are.
pub fn replace_meta(bytes: &[u8], name: &str, meta: &ModelMeta) -> Result<Vec<u8>, ModelFileError> {
    let meta = &ModelMeta { head: read_meta(bytes, name)?.head, ..meta.clone() };
    meta.check().map_err(|reason| ModelFileError::Metadata { name: name.into(), reason })?;
    let not_model =
        |e: burn::store::burn_pack::Error| ModelFileError::NotAModel { name: name.into(), reason: e.to_string() };
    let reader = Reader::from_bytes(Bytes::from_bytes_vec(bytes.to_vec())).map_err(not_model)?;
    let mut metadata = reader.metadata().clone();
    metadata.insert(META_KEY.into(), serde_json::to_string(meta).map_err(|e| ModelFileError::Write(e.to_string()))?);
    let mut writer = Writer::new(reader.into_tensors().map_err(not_model)?);
    for (key, value) in &metadata {
        writer = writer.with_metadata(key, value);
    }
    Ok(writer.into_bytes().map_err(|e| ModelFileError::Write(e.to_string()))?.to_vec())
}

/// Loads a model file's bytes onto `device`, for inference (batch norms
/// folded). `name` is what errors call the file.
pub fn from_bytes(bytes: &[u8], name: &str, device: &Device) -> Result<LoadedModel, ModelFileError> {
    let meta = read_meta(bytes, name)?;
    let mut net = meta.network.init(device);
    load_weights(&mut net, bytes, name, meta.half_precision)?;
    let net = net.valid().fold_for_inference().with_scale_head(meta.head).with_output_scale(meta.output_scale);
    Ok(LoadedModel { net, meta })
}

/// Loads the weights of a model (or checkpoint) file into `net`, refusing
/// missing, surplus or misshapen tensors.
pub fn load_weights(net: &mut ScaleNet, bytes: &[u8], name: &str, half: bool) -> Result<(), ModelFileError> {
    let bad = |reason: String| ModelFileError::Weights { name: name.into(), reason };
    let mut store = BurnpackStore::from_bytes(Some(Bytes::from_bytes_vec(bytes.to_vec())));
    if half {
        store = store.with_from_adapter(HalfPrecisionAdapter::new());
    }
    let result = net.load_from(&mut store).map_err(|e| bad(e.to_string()))?;
    if !result.errors.is_empty() {
        return Err(bad(format!("{:?}", result.errors)));
    }
    if !result.missing.is_empty() {
        let names: Vec<_> = result.missing.iter().map(|(path, _)| path.as_str()).collect();
        return Err(bad(format!("missing {}", names.join(", "))));
    }
    if !result.unused.is_empty() {
        return Err(bad(format!("unexpected {}", result.unused.join(", "))));
    }
    Ok(())
}

/// Writes the model file atomically: beside `path` first, then renamed.
#[cfg(not(target_arch = "wasm32"))]
pub fn write(path: &std::path::Path, net: &ScaleNet, meta: &ModelMeta) -> Result<(), ModelFileError> {
    let bytes = to_bytes(net, meta)?;
    crate::fsutil::write_atomically(path, &bytes)
        .map_err(|source| ModelFileError::Io { name: path.display().to_string(), source })
}

/// Reads and loads a model file from disk.
#[cfg(not(target_arch = "wasm32"))]
pub fn read(path: &std::path::Path, device: &Device) -> Result<LoadedModel, ModelFileError> {
    let name = path.display().to_string();
    let bytes = crate::fsutil::read_file(path, crate::fsutil::MAX_MODEL_FILE_BYTES)
        .map_err(|source| ModelFileError::Io { name: name.clone(), source })?;
    from_bytes(&bytes, &name, device)
}

#[cfg(test)]
mod tests;
