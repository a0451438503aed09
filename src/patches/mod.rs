//! Square texture patches: where they may be taken from a photo, how they are
//! cut to the network's input, and the pixel steps before the network.
//!
//! Shared by training, native estimation and the browser, so nothing here
//! touches the file system. Parts:
//! - [`region`]: exclusion polygons (the marker or ROIs grown by a margin) and
//!   the exact tests of a patch against them and the image bounds;
//! - [`sample`]: seeded random placement of rotated squares, and the largest
//!   square a photo has room for;
//! - [`cut`]: the rotated warp with area-averaged resampling to `out_px`;
//! - [`augment`]: brightness, intensity shift, flips and zoom, and the
//!   normalisation to `[−1, 1]`.
//!
//! A patch's own frame: its first corner is the top-left of the cut image, its
//! x axis points along `(cos a, sin a)` in the image and its y axis along
//! `(−sin a, cos a)`. Image y points down, so a positive angle turns the
//! square clockwise on screen.

pub mod augment;
pub mod cut;
pub mod region;
pub mod sample;

pub use augment::{AugmentConfig, Augmentation, normalise};
pub use cut::cut_patch;
pub use region::{grow_marker, grow_outward, polygons_touch};
pub use sample::{PatchSampler, Sampled, largest_free_square, sample_patches, sample_patches_partial};

use crate::geometry::Point;
use serde::{Deserialize, Serialize};

/// The size of the patches of a dataset or an estimate.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PatchSpec {
    /// Side of the square in source pixels (850 in the thesis, for 18–20 MP photos).
    pub size_px: f64,
    /// Side of the network's input in pixels (299 for MobileNetV2 in the thesis).
    pub out_px: u32,
}

impl Default for PatchSpec {
    /// The thesis's choice: 850 px squares resized to 299 px.
    fn default() -> Self {
        PatchSpec { size_px: 850.0, out_px: 299 }
    }
}

impl PatchSpec {
    /// Refuses sizes no patch can have.
    pub fn validate(&self) -> Result<(), PatchError> {
        if !(self.size_px.is_finite() && self.size_px >= 1.0) {
            return Err(PatchError::BadSize(format!(
                "a patch side must be at least 1 source px, not {}",
                self.size_px
            )));
        }
        if self.out_px == 0 {
            return Err(PatchError::BadSize("the network input side (out_px) must be at least 1 px".into()));
        }
        Ok(())
    }

    /// Source pixels per output pixel along each side (about 2.8 for 850 → 299).
    pub fn downscale(&self) -> f64 {
        self.size_px / f64::from(self.out_px)
    }
}

/// One square patch of a photo: where it lies and how it is turned.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Patch {
    /// The square's centre in image pixels.
    pub centre: Point,
    /// Its rotation, radians (drawn in `[0, π)`).
    pub angle_rad: f64,
    /// Its side in source pixels.
    pub size_px: f64,
}

impl Patch {
    /// Unit vectors of the patch's own x and y axes, in image coordinates.
    pub fn axes(&self) -> (Point, Point) {
        let (s, c) = self.angle_rad.sin_cos();
        (Point::new(c, s), Point::new(-s, c))
    }

    /// The image point at `(u, v)` of the patch's own frame, with `(0, 0)`
    /// its top-left corner and `(size_px, size_px)` its bottom-right.
    pub fn to_image(&self, u: f64, v: f64) -> Point {
        let (ex, ey) = self.axes();
        let half = self.size_px / 2.0;
        self.centre.add(ex.scale(u - half)).add(ey.scale(v - half))
    }

    /// The square's corners in image pixels: top-left, top-right,
    /// bottom-right, bottom-left of the cut image.
    pub fn corners(&self) -> [Point; 4] {
        let s = self.size_px;
        [self.to_image(0.0, 0.0), self.to_image(s, 0.0), self.to_image(s, s), self.to_image(0.0, s)]
    }

    /// The same square scaled by `k` about its centre (`k` > 1 covers more
    /// of the photo); see [`augment::zoomed_label`] for its label.
    pub fn zoomed(&self, k: f64) -> Patch {
        Patch { size_px: self.size_px * k, ..*self }
    }
}

/// Why patches could not be sampled.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PatchError {
    #[error("invalid patch size: {0}")]
    BadSize(String),
    #[error(
        "no room for {wanted} patches of {size_px:.0} px outside the marker and ROIs in a {width}×{height} photo: \
         {placed} of {wanted} placed after {tries} tries"
    )]
    NoRoom { size_px: f64, width: u32, height: u32, wanted: usize, placed: usize, tries: usize },
}

/// Mixes two 64-bit values into a well-spread seed (the SplitMix64
/// finaliser applied to their combination), so that nearby inputs, such as
/// consecutive patch indices, give unrelated random streams.
pub fn mix_seed(a: u64, b: u64) -> u64 {
    let mut z = a ^ b.wrapping_add(0x9E37_79B9_7F4A_7C15).wrapping_mul(0xD6E8_FEB8_6659_FD93);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn corners_follow_the_patch_frame() {
        let p = Patch { centre: Point::new(100.0, 50.0), angle_rad: std::f64::consts::FRAC_PI_2, size_px: 20.0 };
        let c = p.corners();
        // Turned a quarter clockwise on screen: the top-left corner moves to the top-right.
        assert!(c[0].distance(Point::new(110.0, 40.0)) < 1e-9, "{:?}", c[0]);
        assert!(c[1].distance(Point::new(110.0, 60.0)) < 1e-9, "{:?}", c[1]);
        assert!(c[2].distance(Point::new(90.0, 60.0)) < 1e-9);
        assert!(c[3].distance(Point::new(90.0, 40.0)) < 1e-9);
        for i in 0..4 {
            assert!((c[i].distance(c[(i + 1) % 4]) - 20.0).abs() < 1e-9);
        }
    }

    #[test]
    fn specs_are_checked() {
        assert!(PatchSpec::default().validate().is_ok());
        assert!(PatchSpec { size_px: 0.0, out_px: 299 }.validate().is_err());
        assert!(PatchSpec { size_px: f64::NAN, out_px: 299 }.validate().is_err());
        assert!(PatchSpec { size_px: 850.0, out_px: 0 }.validate().is_err());
        assert!((PatchSpec::default().downscale() - 850.0 / 299.0).abs() < 1e-12);
    }

    #[test]
    fn mixed_seeds_differ_for_neighbouring_inputs() {
        let seeds: std::collections::HashSet<u64> = (0..1000).map(|i| mix_seed(7, i)).collect();
        assert_eq!(seeds.len(), 1000);
        assert_ne!(mix_seed(1, 2), mix_seed(2, 1));
    }
}
