//! The ground truth written next to every synthetic image.
//!
//! Scale conventions (all exact, from the homography the image was rendered
//! with):
//! - `px_per_mm` is the label a perfect marker reading would give: the mean of
//!   the first real (not decoy) marker's four side lengths in pixels over its
//!   side in mm, as the survey labeller computes it (exact even when the
//!   border cuts the marker). With no real marker it is the local scale at the
//!   image centre; `px_per_mm_source` says which.
//! - `px_per_mm_at_centre` is the local scale at the image centre, the square
//!   root of the homography's area stretch there; `px_per_mm_range` the least
//!   and greatest local scale over the image. Under tilt these differ: the
//!   scale varies over a tilted photo.
//! - `homography` maps surface millimetres to image pixels (row-major 3×3), so
//!   the scale anywhere can be recomputed.
//! - Corners are in pixels with the image spanning `[0, W] × [0, H]` (pixel
//!   centres at +0.5), in OpenCV order: top-left, top-right, bottom-right,
//!   bottom-left of the printed marker, wherever the rotation puts them.

use super::texture::TextureKind;
use serde::{Deserialize, Serialize};

/// Everything known about one synthetic image.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GroundTruth {
    /// File name of the image, relative to this file's folder (empty until written).
    pub image: String,
    pub width: u32,
    pub height: u32,
    /// The image's scale label, px/mm (see the module docs for the definition).
    pub px_per_mm: f64,
    /// Where `px_per_mm` comes from: `"marker"` or `"centre"`.
    pub px_per_mm_source: String,
    pub px_per_mm_at_centre: f64,
    /// Least and greatest local scale over the image, px/mm.
    pub px_per_mm_range: [f64; 2],
    pub texture: TextureKind,
    /// Seed of the surface (shared by all images of a scene).
    pub texture_seed: u64,
    /// Seed of the surface's mix, where the scene's structure sets it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mix_seed: Option<u64>,
    /// The photo a photo surface comes from and where the scene lies on it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub photo: Option<PhotoTruth>,
    /// Seed of this image (sensor noise and, in a survey, every per-image choice).
    pub seed: u64,
    pub markers: Vec<MarkerTruth>,
    pub camera: CameraTruth,
    /// Surface mm → image px, row-major 3×3.
    pub homography: [f64; 9],
}

/// One printed marker or decoy as it appears in the image.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MarkerTruth {
    pub dictionary: String,
    /// The marker id; `None` for a decoy.
    pub id: Option<u32>,
    /// Side of the outer black square, mm.
    pub side_mm: f64,
    /// Outer corners, px, OpenCV order.
    pub corners: [[f64; 2]; 4],
    /// Random bits that are no code of the dictionary.
    pub decoy: bool,
    /// Whether all four corners lie inside the image.
    pub fully_visible: bool,
    /// Mean side length in px over `side_mm` (the label a perfect reading gives).
    pub px_per_mm: f64,
    /// Exact local scale at the marker's centre (square root of the area stretch).
    pub px_per_mm_local: f64,
}

/// The photo under a photo surface. Its pixel `(u, v)` of the region (the
/// photo's `columns`, turned by `quarter_turns` × 90°) lies at `px_per_mm`
/// photo px per surface mm, the world origin on the region pixel
/// `offset` × twice the region's size, mirrored at the region's edges.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PhotoTruth {
    /// The file as given to the generator.
    pub file: String,
    /// The photo's nominal resolution, px/mm (not the image's scale: that is
    /// `px_per_mm` of the image, from the camera).
    pub px_per_mm: f64,
    /// The whole photo's width and height, px.
    pub photo_size: [u32; 2],
    /// The photo columns `[x0, x1)` the scene may show (its train or test region).
    pub columns: [u32; 2],
    pub offset: [f64; 2],
    pub quarter_turns: u8,
}

/// The camera and pipeline settings of the image.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CameraTruth {
    pub tilt_deg: f64,
    pub tilt_axis_deg: f64,
    pub rotation_deg: f64,
    pub focal_px: f64,
    pub blur_sigma_px: f64,
    pub noise_sigma: f64,
    pub gamma: f64,
    pub brightness: f64,
    pub vignetting: f64,
    pub gradient: f64,
    pub gradient_angle_deg: f64,
    /// JPEG quality, or `None` for PNG.
    pub jpeg_quality: Option<u8>,
}

impl MarkerTruth {
    /// Mean length of the four sides of a quadrilateral, px.
    pub fn mean_side_px(corners: &[[f64; 2]; 4]) -> f64 {
        (0..4)
            .map(|i| {
                let (a, b) = (corners[i], corners[(i + 1) % 4]);
                (a[0] - b[0]).hypot(a[1] - b[1])
            })
            .sum::<f64>()
            / 4.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mean_side_of_a_square() {
        let c = [[0.0, 0.0], [10.0, 0.0], [10.0, 10.0], [0.0, 10.0]];
        assert_eq!(MarkerTruth::mean_side_px(&c), 10.0);
    }
}
