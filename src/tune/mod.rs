//! Tuning a model's last layer to one structure, from the examples of its
//! marker photos.
//!
//! Only the last layer (the head's width → `z`) is trained. The network up
//! to it runs once per example and augmented view, and every fit after that
//! is a few hundred full-batch steps on a small matrix: seconds, even in the
//! browser's worker, where training the whole network on ten photos takes
//! tens of minutes (docs/site-calibration.md). It is trained as `lise
//! train` trains: MAPE on the scale, Burn's autodiff, Adam, and the same
//! augmentations but zoom, which needs the photo around the example. With
//! 1281 weights and a few hundred examples, the weights are also pulled
//! toward the starting ones, so that what little the photos say moves them
//! only as far as it must.
//!
//! A tuning is checked before it is used, as the quick correction is: each
//! photo in turn is read by a layer fitted on the others, and the tuned
//! layer is used only if those held-out readings beat the starting model's.
//! The layer kept is then fitted on every photo.

use crate::patches::AugmentConfig;
use crate::site::correction::{MIN_PHOTOS, Verdict};
use serde::{Deserialize, Serialize};

#[cfg(feature = "net")]
mod head;
#[cfg(feature = "net")]
pub use head::{Head, TuneError, Tuning, tuned_model_bytes};

/// `lise train`'s augmentations but zoom: an example is kept at the
/// network's input size, with nothing of the photo around it.
pub const AUGMENT: AugmentConfig = AugmentConfig {
    brightness: Some([0.8, 1.2]),
    shift: Some(50.0),
    flip_horizontal: true,
    flip_vertical: true,
    zoom: None,
};

/// How a head is tuned.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TuneSpec {
    /// Views of each example the features are computed for: the example as
    /// it is, then augmented ones.
    pub views: usize,
    /// Full-batch Adam steps per fit.
    pub steps: usize,
    pub learning_rate: f64,
    /// Weight of the pull toward the starting layer: the loss (MAPE, %)
    /// gains `anchor` per unit of squared change of the weights.
    pub anchor: f64,
    /// Seeds the augmentations.
    pub seed: u64,
}

impl TuneSpec {
    /// What decides the features (not the fits): kept features are used
    /// again only by a tuning with the same.
    pub fn features_tag(&self) -> String {
        format!("views {}, seed {}", self.views, self.seed)
    }
}

impl Default for TuneSpec {
    fn default() -> Self {
        TuneSpec { views: 4, steps: 300, learning_rate: 1e-2, anchor: 10.0, seed: 7 }
    }
}

/// One photo's examples as the tuned layer reads them.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PhotoFeatures {
    pub photo: String,
    /// The head's width: values per row.
    pub width: usize,
    pub views: usize,
    /// The truth of each example, px/mm; every view of it shares it.
    pub labels: Vec<f64>,
    /// `views · labels.len()` rows of `width` values, view by view, the
    /// examples as they are first. Sent and kept as bytes beside the rest
    /// ([`rows_to_bytes`]).
    #[serde(skip)]
    pub rows: Vec<f32>,
}

impl PhotoFeatures {
    /// Whether the rows are as many as the labels and views say (a record
    /// read back from storage may not be).
    pub fn is_whole(&self) -> bool {
        self.views > 0 && self.rows.len() == self.views * self.labels.len() * self.width
    }

    /// The rows of the examples as they are, unaugmented.
    #[cfg(feature = "net")]
    pub(crate) fn plain_rows(&self) -> &[f32] {
        &self.rows[..self.labels.len() * self.width]
    }
}

/// What a tuning did, for the page, the command line and the model file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TuneSummary {
    pub photos: usize,
    pub examples: usize,
    /// Mean per-photo error of the model as it is, %.
    pub error_before: f64,
    /// Mean per-photo error of each photo read by a layer fitted on the
    /// others, %; none with fewer than [`MIN_PHOTOS`].
    pub error_after: Option<f64>,
    pub verdict: Verdict,
}

impl TuneSummary {
    pub fn is_used(&self) -> bool {
        self.verdict == Verdict::Better
    }

    /// The sentence the app and `lise calibrate --tune` show for it.
    pub fn sentence(&self) -> String {
        let photos = if self.photos == 1 { "1 photo".to_owned() } else { format!("{} photos", self.photos) };
        match (self.verdict, self.error_after) {
            (Verdict::Better, Some(after)) => format!(
                "Tuned to this structure on {photos} ({} examples): on each photo left out in turn the error falls \
                 from {:.1} % to {:.1} %.",
                self.examples, self.error_before, after
            ),
            (Verdict::NotBetter, Some(after)) => format!(
                "Tuning on {photos} did not read the photos left out in turn better ({after:.1} % against the \
                 model's {:.1} %): the model is used as it is.",
                self.error_before
            ),
            _ => format!(
                "Tuning needs at least {MIN_PHOTOS} photos with the marker, to check it on a photo it was not fitted \
                 on: the model is used as it is."
            ),
        }
    }
}

/// Feature rows as bytes (little-endian `f32`s), as the worker sends and
/// the page keeps them.
pub fn rows_to_bytes(rows: &[f32]) -> Vec<u8> {
    rows.iter().flat_map(|v| v.to_le_bytes()).collect()
}

/// Feature rows from [`rows_to_bytes`]'s bytes; `None` if they are not whole values.
pub fn rows_from_bytes(bytes: &[u8]) -> Option<Vec<f32>> {
    let values = bytes.chunks_exact(4);
    values.remainder().is_empty().then(|| values.map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]])).collect())
}

#[cfg(test)]
mod rows_tests {
    use super::*;

    #[test]
    fn rows_go_to_bytes_and_back_and_cut_bytes_are_refused() {
        let rows = [1.5f32, -0.25, f32::MAX, 0.0];
        let bytes = rows_to_bytes(&rows);
        assert_eq!(bytes.len(), 16);
        assert_eq!(rows_from_bytes(&bytes).unwrap(), rows);
        assert_eq!(rows_from_bytes(&bytes[..15]), None);
    }

    #[test]
    fn a_tuning_that_did_not_beat_the_model_says_so() {
        let s = TuneSummary {
            photos: 4,
            examples: 200,
            error_before: 12.0,
            error_after: Some(14.5),
            verdict: Verdict::NotBetter,
        };
        assert!(!s.is_used());
        assert_eq!(
            s.sentence(),
            "Tuning on 4 photos did not read the photos left out in turn better (14.5 % against the model's 12.0 %): \
             the model is used as it is."
        );
    }
}
