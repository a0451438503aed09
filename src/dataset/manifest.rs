//! The manifest: every planned patch with where it came from and its label,
//! plus the choices that produced them, as one JSON file.
//!
//! A run is reproducible from it (the patches can be cut again at any time,
//! see [`super::cut`]) and auditable: each patch names its photo, scene,
//! split, square, zoom, label and the seed that placed it.

use super::balance::{BalanceReport, SplitBalance};
use super::split::{SceneSplit, Split};
use super::{DatasetConfig, DatasetError};
use crate::geometry::Point;
use crate::patches::Patch;
use crate::survey::LabelStatus;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The `format` field of every manifest.
pub const MANIFEST_FORMAT: &str = "lise-patch-manifest";
/// The manifest layout this code writes and reads.
pub const MANIFEST_VERSION: u32 = 1;

/// A planned patch dataset.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    pub format: String,
    pub version: u32,
    /// The labels file it was planned from, when the caller said.
    #[serde(default)]
    pub labels_file: Option<String>,
    pub config: DatasetConfig,
    /// The base patch side in source px (zoomed training patches differ by their zoom).
    pub patch_size_px: f64,
    /// How that size was chosen.
    pub patch_size_note: String,
    pub out_px: u32,
    pub scenes: SceneSplit,
    pub balance: BalanceReport,
    pub photos: Vec<PhotoEntry>,
    /// Rows of the labels that were not used, and why.
    pub skipped: Vec<SkippedPhoto>,
    pub patches: Vec<PatchEntry>,
}

/// A photo that gives patches.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PhotoEntry {
    pub path: String,
    pub scene: String,
    pub split: Split,
    pub width: u32,
    pub height: u32,
    pub px_per_mm: f64,
    /// The centre of its marker, image px: where `px_per_mm` holds exactly.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub marker_centre: Option<Point>,
    /// Its bin in the balance histogram.
    pub bin: usize,
    /// Patches first asked of it, and placed in it (more when others in its
    /// bin ran out of room, fewer when it did).
    pub wanted: usize,
    pub placed: usize,
}

/// A labels row that gives no patches.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SkippedPhoto {
    pub path: String,
    pub status: String,
    pub reason: String,
}

impl SkippedPhoto {
    pub fn new(path: &str, status: LabelStatus, reason: &str) -> Self {
        SkippedPhoto { path: path.into(), status: status.to_string(), reason: reason.into() }
    }
}

/// One patch.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PatchEntry {
    pub photo: String,
    pub scene: String,
    pub split: Split,
    /// The square's centre, image px.
    pub centre: Point,
    pub angle_rad: f64,
    /// Its side in source px: the base size times `zoom`.
    pub size_px: f64,
    /// The zoom augmentation factor (1 when off).
    pub zoom: f64,
    /// The photo's scale from its marker.
    pub photo_px_per_mm: f64,
    /// The surface's scale at the patch's centre, when patches are labelled
    /// locally ([`PatchLabel::Local`](super::PatchLabel::Local)).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub local_px_per_mm: Option<f64>,
    /// What the network is trained to read from this patch: the local scale
    /// (or the photo's) divided by `zoom`.
    pub label_px_per_mm: f64,
    /// The seed of the stream that drew its zoom and placement.
    pub seed: u64,
}

impl PatchEntry {
    pub fn patch(&self) -> Patch {
        Patch { centre: self.centre, angle_rad: self.angle_rad, size_px: self.size_px }
    }
}

impl Manifest {
    /// The patches of one split, in manifest order.
    pub fn patches_of(&self, split: Split) -> impl Iterator<Item = (usize, &PatchEntry)> {
        self.patches.iter().enumerate().filter(move |(_, p)| p.split == split)
    }

    /// The same patches, every one of them held out for validation: a set
    /// to calibrate a trained model on (`lise calibrate --photos`), where
    /// nothing is trained and the split's balance across bins is what counts.
    /// Patches planned for training keep their zoom; plan them without it.
    pub fn into_validation_only(mut self) -> Manifest {
        let scenes = std::mem::take(&mut self.scenes);
        self.scenes.validation = [scenes.train, scenes.validation, scenes.test].concat();
        self.scenes.validation.sort();
        for photo in &mut self.photos {
            photo.split = Split::Validation;
        }
        for patch in &mut self.patches {
            patch.split = Split::Validation;
        }
        let bins = self.balance.bins.count();
        let mut all =
            SplitBalance { split: Split::Validation, photos_per_bin: vec![0; bins], patches_per_bin: vec![0; bins] };
        for s in &self.balance.splits {
            for b in 0..bins {
                all.photos_per_bin[b] += s.photos_per_bin.get(b).copied().unwrap_or(0);
                all.patches_per_bin[b] += s.patches_per_bin.get(b).copied().unwrap_or(0);
            }
        }
        self.balance.splits = vec![all];
        self
    }

    /// Writes the manifest as pretty JSON, atomically (an interrupted write
    /// leaves the old manifest or none, never half of one).
    pub fn write(&self, path: &Path) -> Result<(), DatasetError> {
        let json = serde_json::to_vec_pretty(self)
            .map_err(|e| DatasetError::Manifest { path: path.into(), reason: format!("cannot serialise: {e}") })?;
        crate::fsutil::write_atomically(path, &json).map_err(|source| DatasetError::Write { path: path.into(), source })
    }

    /// Reads a manifest, refusing other files and other layouts by name.
    pub fn read(path: &Path) -> Result<Manifest, DatasetError> {
        let bytes = crate::fsutil::read_file(path, crate::fsutil::MAX_TEXT_FILE_BYTES)
            .map_err(|source| DatasetError::Read { path: path.into(), source })?;
        Manifest::from_json(&bytes, path)
    }

    /// Parses manifest JSON; `name` is the file named in errors.
    pub fn from_json(bytes: &[u8], name: &Path) -> Result<Manifest, DatasetError> {
        let bad = |reason: String| DatasetError::Manifest { path: name.into(), reason };
        let value: serde_json::Value = serde_json::from_slice(bytes).map_err(|e| bad(format!("not JSON: {e}")))?;
        match value.get("format").and_then(|f| f.as_str()) {
            Some(MANIFEST_FORMAT) => {}
            other => return Err(bad(format!("not a patch manifest (format {other:?}, {MANIFEST_FORMAT:?} expected)"))),
        }
        match value.get("version").and_then(|v| v.as_u64()) {
            Some(v) if v == u64::from(MANIFEST_VERSION) => {}
            other => {
                return Err(bad(format!("manifest version {other:?}, this program reads version {MANIFEST_VERSION}")));
            }
        }
        serde_json::from_value(value).map_err(|e| bad(format!("damaged manifest: {e}")))
    }
}
