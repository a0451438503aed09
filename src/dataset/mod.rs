//! From a labelled survey to a planned patch dataset (native only).
//!
//! [`plan_dataset`] takes the rows of `labels.csv` ([`read_labels`]) and a
//! [`DatasetConfig`], and gives a [`Manifest`]: the patch size (fixed, or by
//! the thesis's rule, [`patch_size`]), the split by scene ([`split`]), and
//! every patch placed at a seeded random centre and angle clear of its
//! photo's marker, balanced so every bin of image scales gives as many
//! patches ([`balance`]). Planning needs only the labels (photo sizes and
//! marker corners), not the photos; [`cut`] reads them to write the patch
//! images, or a trainer cuts them in memory.
//!
//! Which patches each split gets:
//! - train: `train_patches_per_bin` per non-empty bin, zoom augmentation
//!   planned here when on (the zoomed square must fit beside the marker);
//! - validation: `validation_patches_per_bin` per non-empty bin, unzoomed;
//! - test: `test_patches_per_photo` per photo, unzoomed and not balanced,
//!   since the test scores each photo by aggregating its patches.

pub mod balance;
pub mod cut;
pub mod labels;
pub mod manifest;
pub mod patch_size;
mod plan;
pub mod split;

pub use balance::{BalanceReport, BinSpacing, ScaleBins};
pub use labels::{LabelRow, parse_labels, read_labels};
pub use manifest::{Manifest, PatchEntry, PhotoEntry, SkippedPhoto};
pub use patch_size::PatchSizeRule;
pub use plan::plan_dataset;
pub use split::{SceneSplit, Split, split_scenes};

use crate::photo::PhotoError;
use serde::{Deserialize, Serialize};
use std::path::PathBuf;

/// Everything that decides a dataset; recorded in its manifest. Settings
/// missing from a JSON config take their defaults.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct DatasetConfig {
    /// Seeds the split, the shares and every patch.
    pub seed: u64,
    pub patch_size: PatchSizeRule,
    /// Side of the cut patches (the network input).
    pub out_px: u32,
    /// Safety margin around the marker, as a fraction of its mean side in px
    /// (so it covers the same share of the printed sheet at any distance).
    pub marker_margin: f64,
    /// Bins of the scale histogram.
    pub bins: usize,
    /// How they divide the range. Manifests written before there was a
    /// choice had equal-width bins.
    #[serde(default = "BinSpacing::linear")]
    pub bin_spacing: BinSpacing,
    pub train_patches_per_bin: usize,
    pub validation_patches_per_bin: usize,
    pub test_patches_per_photo: usize,
    /// Share of scenes held out for test.
    pub test_fraction: f64,
    /// Share of the remaining scenes held out for validation.
    pub validation_fraction: f64,
    /// Zoom augmentation range for training patches: a square of `k · P`
    /// source px with the label divided by `k` (see
    /// [`patches::augment`](crate::patches::augment)). A trainer reading this
    /// manifest must not zoom again. `None` switches it off. Balancing is by
    /// the photos' scales, so zoom spreads each bin's labels by up to these factors.
    pub zoom: Option<[f64; 2]>,
    /// Candidates drawn per patch before its photo counts as full.
    pub max_tries_per_patch: usize,
    /// What a patch is labelled with. Manifests written before there was a
    /// choice used the photo's scale.
    #[serde(default = "PatchLabel::photo_wide")]
    pub patch_label: PatchLabel,
}

/// Which scale a patch is labelled with.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PatchLabel {
    /// The scale of the surface at the patch's centre, from the plane the
    /// marker's corners fix ([`SurfaceScale`](crate::marker::SurfaceScale)).
    /// On a photo taken at a tilt it differs from the marker's own scale
    /// across the photo; on the synthetic surveys here the photo-wide label
    /// is 8 % off the true local scale on average (a quarter at the 95th
    /// percentile), this one 0.15 %.
    Local,
    /// The photo's one scale read at its marker, as the method's authors,
    /// whose photos faced the surface squarely, label every patch.
    Photo,
}

impl PatchLabel {
    fn photo_wide() -> Self {
        PatchLabel::Photo
    }
}

impl Default for DatasetConfig {
    /// The method's numbers, with patches labelled at their local scale and
    /// bins of equal ratio: 299 px inputs, 10 bins, 50 test patches per
    /// photo, 20 % of scenes for test and 20 % of the rest for validation,
    /// zoom in [0.8, 1.25]; about 4000 training patches when all bins fill.
    fn default() -> Self {
        DatasetConfig {
            seed: 1,
            patch_size: PatchSizeRule::default(),
            out_px: 299,
            marker_margin: 0.5,
            bins: 10,
            bin_spacing: BinSpacing::default(),
            train_patches_per_bin: 400,
            validation_patches_per_bin: 100,
            test_patches_per_photo: 50,
            test_fraction: 0.2,
            validation_fraction: 0.2,
            zoom: Some([0.8, 1.25]),
            max_tries_per_patch: 2000,
            patch_label: PatchLabel::Local,
        }
    }
}

impl DatasetConfig {
    /// Refuses settings no dataset can be planned with, naming the setting.
    pub fn validate(&self) -> Result<(), DatasetError> {
        let bad = |m: String| Err(DatasetError::Config(m));
        self.patch_size.validate().map_err(DatasetError::Config)?;
        if self.out_px == 0 {
            return bad("out_px must be at least 1".into());
        }
        if !(self.marker_margin.is_finite() && self.marker_margin >= 0.0) {
            return bad(format!("the marker margin must be 0 or more marker sides, not {}", self.marker_margin));
        }
        if self.bins == 0 {
            return bad("the scale histogram needs at least 1 bin".into());
        }
        if self.train_patches_per_bin == 0 {
            return bad("train_patches_per_bin must be at least 1".into());
        }
        for (name, f) in [("test_fraction", self.test_fraction), ("validation_fraction", self.validation_fraction)] {
            if !(0.0..1.0).contains(&f) {
                return bad(format!("{name} must be in [0, 1), not {f}"));
            }
        }
        if let Some([lo, hi]) = self.zoom
            && !(lo.is_finite() && hi.is_finite() && lo > 0.0 && lo <= hi)
        {
            return bad(format!("the zoom range must be 0 < min ≤ max, not [{lo}, {hi}]"));
        }
        if self.max_tries_per_patch == 0 {
            return bad("max_tries_per_patch must be at least 1".into());
        }
        Ok(())
    }

    /// The largest zoom training patches can have (1 when off).
    pub fn max_zoom(&self) -> f64 {
        self.zoom.map_or(1.0, |[lo, hi]| lo.max(hi).max(1.0))
    }
}

/// Why a dataset could not be planned, read or cut.
#[derive(Debug, thiserror::Error)]
pub enum DatasetError {
    #[error("cannot read {}: {source}", path.display())]
    Read { path: PathBuf, source: std::io::Error },
    #[error("cannot write {}: {source}", path.display())]
    Write { path: PathBuf, source: std::io::Error },
    #[error("{}: {reason}", path.display())]
    Labels { path: PathBuf, reason: String },
    #[error("{}, line {line} ({photo}): {reason}", file.display())]
    BadRow { file: PathBuf, line: u64, photo: String, reason: String },
    #[error("{photo}: {reason}")]
    BadLabel { photo: String, reason: String },
    #[error("no photo is labelled `ok` ({summary}): there is nothing to cut patches from")]
    NoLabelledPhotos { summary: String },
    #[error("invalid dataset settings: {0}")]
    Config(String),
    #[error(
        "{found} scenes ({}) cannot be split by scene: at least {needed} are needed, one to train on and one for each held-out set",
        scenes.join(", ")
    )]
    TooFewScenes { found: usize, needed: usize, scenes: Vec<String> },
    #[error("{photo} leaves no room for patches beside its marker: {reason}")]
    NoRoom { photo: String, reason: String },
    #[error(
        "bin {bin} ({lo:.3}–{hi:.3} px/mm) of the {split} set: only {placed} of {wanted} patches of {size_px:.0} px fit \
         in its {} photos ({}); use smaller patches, a smaller marker margin, or fewer patches per bin",
        photos.len(), photos.join(", ")
    )]
    BinShort {
        bin: usize,
        lo: f64,
        hi: f64,
        split: Split,
        wanted: usize,
        placed: usize,
        size_px: f64,
        photos: Vec<String>,
    },
    #[error("{}: {reason}", path.display())]
    Manifest { path: PathBuf, reason: String },
    #[error("{}: {source}", path.display())]
    Photo { path: PathBuf, source: PhotoError },
    #[error("{}: {reason}", path.display())]
    PhotoChanged { path: PathBuf, reason: String },
    #[error("cannot write the patch image {}: {source}", path.display())]
    Encode { path: PathBuf, source: image::ImageError },
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_partial_json_config_takes_the_defaults() {
        let cfg: DatasetConfig =
            serde_json::from_str(r#"{"seed": 9, "patch_size": {"rule": "fixed", "px": 850}}"#).unwrap();
        assert_eq!(cfg.seed, 9);
        assert_eq!(cfg.patch_size, PatchSizeRule::Fixed { px: 850.0 });
        assert_eq!(cfg.out_px, 299);
        assert_eq!(cfg.bins, 10);
        assert!(cfg.validate().is_ok());
    }

    #[test]
    fn bad_settings_are_refused_by_name() {
        let bad = |cfg: DatasetConfig| cfg.validate().unwrap_err().to_string();
        let d = DatasetConfig::default;
        assert!(bad(DatasetConfig { test_fraction: 1.0, ..d() }).contains("test_fraction"));
        assert!(bad(DatasetConfig { zoom: Some([1.3, 1.1]), ..d() }).contains("zoom range"));
        assert!(bad(DatasetConfig { bins: 0, ..d() }).contains("bin"));
        assert!(bad(DatasetConfig { marker_margin: -1.0, ..d() }).contains("marker margin"));
        assert_eq!(d().max_zoom(), 1.25);
        assert_eq!(DatasetConfig { zoom: None, ..d() }.max_zoom(), 1.0);
    }
}
