//! ArUco / AprilTag square fiducials: the dictionaries (bit tables), the
//! detector, and the photo scale a detected marker of known size gives.
//!
//! The detector follows the steps of OpenCV's ArUco detector (adaptive
//! threshold at several window sizes, contour filtering, convex quadrilateral
//! candidates, perspective removal, Otsu bit reading, error correction in all
//! four rotations), with a coarse-to-fine pass over an image pyramid so that
//! 20 MP photos are fast, and sub-pixel corner refinement by edge-line fitting.

mod bits;
mod candidates;
mod components;
pub mod detect;
pub mod dictionary;
mod refine;
pub mod scale;

pub use detect::{DetectorConfig, detect};
pub use dictionary::Dictionary;
pub use scale::{MarkerScale, SurfaceScale};

use crate::geometry::Point;
use serde::Serialize;

/// One marker found in a photo.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Detection {
    /// The marker's id within its dictionary.
    pub id: u32,
    /// The dictionary's name as OpenCV spells it without `DICT_` (e.g. `5X5_100`).
    pub dictionary: &'static str,
    /// The printed marker's outer corners in image pixels, in OpenCV order:
    /// top-left, top-right, bottom-right, bottom-left of the marker as printed.
    pub corners: [Point; 4],
    /// How surely this is the marker: 1 for a clean read, lower as bits needed
    /// correcting or the cells were close to the threshold (0..=1).
    pub quality: f64,
    /// Bits that were corrected to match the dictionary code.
    pub corrected_bits: u32,
}
