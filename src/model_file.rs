//! The model file: one burnpack file holding the network's weights and, in
//! its metadata, everything needed to use them right — the network's shape,
//! the patch size in source pixels, the input normalisation, the scale range
//! seen in training and the accuracy measured on held-out scenes.
//!
//! The same bytes load natively and in the browser. Loading checks the file
//! before trusting it and refuses a foreign, truncated, padded, damaged or
//! mismatched file with a message that says which and why: from format 3 on
//! the file carries the SHA-256 of its weights ([`CHECKSUM_KEY`]), so a
//! flipped byte anywhere in them is caught before a single estimate is made.

use crate::model::{ScaleHead, ScaleNet, ScaleNetConfig};
use burn::module::Module;
use burn::store::burn_pack::{Reader, Tensor as PackTensor, Writer};
use burn::store::{BurnpackStore, HalfPrecisionAdapter, ModuleSnapshot};
use burn::tensor::DType;
use burn::tensor::{Bytes, Device};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// Metadata key naming the kind of file; only LISE scale models carry it.
pub const KIND_KEY: &str = "lise.kind";
/// Its value.
pub const KIND: &str = "lise-scale-model";
/// Metadata key of the JSON [`ModelMeta`].
pub const META_KEY: &str = "lise.meta";
/// Metadata key of the weights' checksum: the SHA-256, in hex, of every
/// tensor's name, type, shape and bytes in name order ([`weights_checksum`]).
pub const CHECKSUM_KEY: &str = "lise.weights_sha256";
/// The layout of [`ModelMeta`] this code writes. Version 3 added the
/// weights' checksum (required from it on); version 2 added
/// [`ModelMeta::head`] (the scale-free output); version 1 files, whose
/// networks all end in a softplus, and version 2 files still load, their
/// weights unverified ([`Integrity::Unverified`]).
pub const FORMAT_VERSION: u32 = 3;
/// The first layout that carries the weights' checksum.
pub const CHECKSUM_FORMAT_VERSION: u32 = 3;
/// The longest text a metadata field may hold (a name, what it was trained
/// on, a note).
pub const MAX_TEXT_CHARS: usize = 2000;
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

/// A text field people will read on a terminal or a page: bounded, and free
/// of control characters (a terminal would obey an escape sequence).
fn check_text(field: &str, text: &str) -> Result<(), String> {
    if text.chars().count() > MAX_TEXT_CHARS {
        return Err(format!("{field} is longer than {MAX_TEXT_CHARS} characters"));
    }
    if text.chars().any(|c| c.is_control() && c != '\n') {
        return Err(format!("{field} holds control characters"));
    }
    Ok(())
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
    crate::site::correction_factor(predicted, labels)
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
        if !(1e-3..=1e4).contains(&lo) || !(1e-3..=1e4).contains(&hi) || self.patch_px > 1e5 {
            return Err("scale range or patch size beyond any photo (0.001–10000 px/mm, patches ≤ 100000 px)".into());
        }
        if self.validation_mape.is_some_and(|m| !(m.is_finite() && (0.0..=1e4).contains(&m))) || self.epochs > 1_000_000
        {
            return Err("validation error or epoch count is not a measurement".into());
        }
        check_text("trained_on", &self.trained_on)?;
        check_text("note", &self.note)?;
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
    #[error("{name}: damaged model file: {reason}")]
    Damaged { name: String, reason: String },
    #[error("cannot write the model: {0}")]
    Write(String),
    #[error("{name}: {source}")]
    Io { name: String, source: std::io::Error },
}

/// Whether a file's weights were checked against their checksum.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Integrity {
    /// The weights are those the file's checksum records.
    Verified,
    /// A file from before checksums (format 1 or 2): its weights are read
    /// as they are.
    Unverified,
}

/// A loaded model: the network, ready for inference, and what it is.
#[derive(Debug)]
pub struct LoadedModel {
    pub net: ScaleNet,
    pub meta: ModelMeta,
    pub integrity: Integrity,
}

impl LoadedModel {
    /// What to tell the user about a file whose weights could not be checked.
    pub fn integrity_warning(&self, name: &str) -> Option<String> {
        (self.integrity == Integrity::Unverified).then(|| {
            format!(
                "{name} is a format-{} model file, from before checksums: its weights cannot be verified \
                 (rewriting it with `lise calibrate` gives it one)",
                self.meta.format_version
            )
        })
    }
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
    let reader = Reader::from_bytes(bytes).map_err(|e| ModelFileError::Write(e.to_string()))?;
    let metadata = reader.metadata().clone();
    rewrite(reader, metadata)
}

/// The file of `reader`'s tensors with `metadata`, its checksum set to theirs.
fn rewrite(reader: Reader, mut metadata: BTreeMap<String, String>) -> Result<Vec<u8>, ModelFileError> {
    let tensors = reader.into_tensors().map_err(|e| ModelFileError::Write(e.to_string()))?;
    metadata.insert(CHECKSUM_KEY.into(), weights_checksum(&tensors).map_err(ModelFileError::Write)?);
    Ok(writer_of(tensors, &metadata).into_bytes().map_err(|e| ModelFileError::Write(e.to_string()))?.to_vec())
}

/// A burnpack writer of `tensors` with `metadata`.
fn writer_of(tensors: Vec<PackTensor>, metadata: &BTreeMap<String, String>) -> Writer {
    metadata.iter().fold(Writer::new(tensors), |writer, (key, value)| writer.with_metadata(key, value))
}

/// The SHA-256, in hex, of the tensors' names, types, shapes and bytes, in
/// the order given (a file's reader gives them in name order).
pub fn weights_checksum(tensors: &[PackTensor]) -> Result<String, String> {
    use sha2::Digest;
    let mut hash = sha2::Sha256::new();
    for t in tensors {
        hash.update((t.name.len() as u64).to_le_bytes());
        hash.update(t.name.as_bytes());
        hash.update(format!("{:?}", t.dtype).as_bytes());
        for &dim in t.shape.iter() {
            hash.update((dim as u64).to_le_bytes());
        }
        let data = t.to_bytes().map_err(|e| e.to_string())?;
        hash.update((data.len() as u64).to_le_bytes());
        hash.update(&data[..]);
    }
    Ok(hash.finalize().iter().map(|b| format!("{b:02x}")).collect())
}

/// Reads only the metadata, checking that the file is a LISE model.
pub fn read_meta(bytes: &[u8], name: &str) -> Result<ModelMeta, ModelFileError> {
    let reader = Reader::from_bytes(Bytes::from_bytes_vec(bytes.to_vec()))
        .map_err(|e| ModelFileError::NotAModel { name: name.into(), reason: e.to_string() })?;
    meta_of(&reader, name)
}

/// Reads the metadata and checks the whole file: its length against what
/// its header declares, every tensor's type against the precision the
/// metadata states, and, from format 3 on, the weights' checksum.
pub fn verify(bytes: &[u8], name: &str) -> Result<(ModelMeta, Integrity), ModelFileError> {
    let not_model =
        |e: burn::store::burn_pack::Error| ModelFileError::NotAModel { name: name.into(), reason: e.to_string() };
    let damaged = |reason: String| ModelFileError::Damaged { name: name.into(), reason };
    let reader = Reader::from_bytes(Bytes::from_bytes_vec(bytes.to_vec())).map_err(not_model)?;
    let meta = meta_of(&reader, name)?;
    let metadata = reader.metadata().clone();
    let tensors = reader.into_tensors().map_err(|e| damaged(e.to_string()))?;
    // Half precision stores the layers' weights as F16 and keeps the batch
    // norms' parameters in F32; loading converts F16 only where it is told to.
    let allowed: &[DType] = if meta.half_precision { &[DType::F16, DType::F32] } else { &[DType::F32] };
    if let Some(t) = tensors.iter().find(|t| !allowed.contains(&t.dtype)) {
        let stated = if meta.half_precision { "16-bit (F16, with F32 norms)" } else { "32-bit (F32)" };
        return Err(damaged(format!(
            "tensor {} is stored as {:?}, but the metadata says the weights are {stated}",
            t.name, t.dtype
        )));
    }
    let integrity = match metadata.get(CHECKSUM_KEY) {
        Some(expected) => {
            if weights_checksum(&tensors).map_err(damaged)? != *expected {
                return Err(damaged("the weights do not match their checksum (a changed or corrupted byte)".into()));
            }
            Integrity::Verified
        }
        None if meta.format_version >= CHECKSUM_FORMAT_VERSION => {
            return Err(damaged(format!(
                "no weights checksum ({CHECKSUM_KEY}), which format {} files carry",
                meta.format_version
            )));
        }
        None => Integrity::Unverified,
    };
    let expected_len = writer_of(tensors, &metadata).size().map_err(|e| damaged(e.to_string()))?;
    if bytes.len() != expected_len {
        return Err(damaged(format!(
            "{} bytes long where its header declares {expected_len} (bytes added or cut)",
            bytes.len()
        )));
    }
    Ok((meta, integrity))
}

fn meta_of(reader: &Reader, name: &str) -> Result<ModelMeta, ModelFileError> {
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
    // The file written carries the checksum, so it is of the current format.
    let (old, _) = verify(bytes, name)?;
    let meta = &ModelMeta { head: old.head, format_version: FORMAT_VERSION, ..meta.clone() };
    meta.check().map_err(|reason| ModelFileError::Metadata { name: name.into(), reason })?;
    let not_model =
        |e: burn::store::burn_pack::Error| ModelFileError::NotAModel { name: name.into(), reason: e.to_string() };
    let reader = Reader::from_bytes(Bytes::from_bytes_vec(bytes.to_vec())).map_err(not_model)?;
    let mut metadata = reader.metadata().clone();
    metadata.insert(META_KEY.into(), serde_json::to_string(meta).map_err(|e| ModelFileError::Write(e.to_string()))?);
    rewrite(reader, metadata)
}

/// Loads a model file's bytes onto `device`, for inference (batch norms
/// folded). `name` is what errors call the file.
pub fn from_bytes(bytes: &[u8], name: &str, device: &Device) -> Result<LoadedModel, ModelFileError> {
    let (meta, integrity) = verify(bytes, name)?;
    let mut net = meta.network.init(device);
    load_weights(&mut net, bytes, name, meta.half_precision)?;
    let net = net.valid().fold_for_inference().with_scale_head(meta.head).with_output_scale(meta.output_scale);
    Ok(LoadedModel { net, meta, integrity })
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

mod average;
pub use average::average;

#[cfg(test)]
mod tests;
