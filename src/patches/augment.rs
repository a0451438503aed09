//! The pixel steps between a cut patch and the network: training-time
//! augmentation (brightness, intensity shift, flips, zoom) and the
//! normalisation of 8-bit levels to `[−1, 1]`.
//!
//! Every augmentation is a pure function of the image and a drawn
//! [`Augmentation`]; the draw is a pure function of an [`AugmentConfig`] and
//! a seed. So a training run can replay exactly the augmented batch it saw.
//!
//! Zoom is the one that changes the label. It cannot be applied to a cut
//! patch without losing detail, so it is applied when cutting: cut a square
//! of `k · P` source px instead of `P` ([`Patch::zoomed`]) and resize it to
//! the network input as usual, with the label divided by `k`
//! ([`zoomed_label`]). Why divided: the label of a patch is the photo's px/mm,
//! and the network only ever sees `P` source px resized to `out` px, so what
//! it really reads is "`P` source px span `P / label` mm". A zoomed patch
//! spans `k · P / label` mm in the same `out` px; the label `label'` that
//! tells the truth under that same reading satisfies `P / label' = k · P /
//! label`, so `label' = label / k`. A patch with `k` > 1 shows more surface,
//! as if photographed from farther away, which has fewer px per mm.
//!
//! Zoom cannot add camera detail: a `k` < 1 patch also magnifies the
//! camera's blur and noise. The range is kept near 1 for that reason.

use super::Patch;
use image::{GrayImage, Luma};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

/// Which augmentations to draw, and their ranges. `None` or `false` switches
/// one off, so its effect on accuracy can be measured.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct AugmentConfig {
    /// Gain range multiplying every level (the thesis's ±20 % intensity change).
    pub brightness: Option<[f32; 2]>,
    /// Largest shift added to every level, drawn in `[−shift, shift]` (the
    /// thesis's ±50 mean shift).
    pub shift: Option<f32>,
    /// Mirror left–right with probability ½.
    pub flip_horizontal: bool,
    /// Mirror top–bottom with probability ½.
    pub flip_vertical: bool,
    /// Range of the zoom factor `k` (source square `k · P`, label / `k`),
    /// drawn log-uniformly so that `k` and `1 / k` are equally likely.
    pub zoom: Option<[f64; 2]>,
}

impl Default for AugmentConfig {
    /// Everything on, with the ranges of the method: ×[0.8, 1.2], ±50 levels,
    /// both flips, zoom in [0.8, 1.25].
    fn default() -> Self {
        AugmentConfig {
            brightness: Some([0.8, 1.2]),
            shift: Some(50.0),
            flip_horizontal: true,
            flip_vertical: true,
            zoom: Some([0.8, 1.25]),
        }
    }
}

impl AugmentConfig {
    /// Nothing switched on: every draw is [`Augmentation::IDENTITY`].
    pub const NONE: AugmentConfig =
        AugmentConfig { brightness: None, shift: None, flip_horizontal: false, flip_vertical: false, zoom: None };

    /// The augmentation for one sample, from its own ChaCha8 stream. Every
    /// draw is made whether or not its augmentation is on, so switching one
    /// off leaves the others' values unchanged.
    pub fn draw(&self, seed: u64) -> Augmentation {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let gain = rng.random::<f64>();
        let shift = rng.random::<f64>();
        let flip_h = rng.random_bool(0.5);
        let flip_v = rng.random_bool(0.5);
        let zoom = rng.random::<f64>();
        Augmentation {
            brightness: self.brightness.map_or(1.0, |[lo, hi]| lo + (hi - lo) * gain as f32),
            shift: self.shift.map_or(0.0, |s| s * (2.0 * shift as f32 - 1.0)),
            flip_horizontal: self.flip_horizontal && flip_h,
            flip_vertical: self.flip_vertical && flip_v,
            zoom: self.zoom.map_or(1.0, |[lo, hi]| (lo.ln() + (hi.ln() - lo.ln()) * zoom).exp()),
        }
    }

    /// The largest zoom factor this configuration can draw (1 when off): the
    /// patch size the sampler must find room for is `P` times this.
    pub fn max_zoom(&self) -> f64 {
        self.zoom.map_or(1.0, |[lo, hi]| lo.max(hi).max(1.0))
    }
}

/// The augmentation drawn for one sample.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Augmentation {
    pub brightness: f32,
    pub shift: f32,
    pub flip_horizontal: bool,
    pub flip_vertical: bool,
    pub zoom: f64,
}

impl Augmentation {
    pub const IDENTITY: Augmentation =
        Augmentation { brightness: 1.0, shift: 0.0, flip_horizontal: false, flip_vertical: false, zoom: 1.0 };

    /// The patch to cut for this augmentation (zoomed about its centre).
    pub fn patch(&self, base: &Patch) -> Patch {
        base.zoomed(self.zoom)
    }

    /// The label of the zoomed patch, from the photo's px/mm.
    pub fn label(&self, px_per_mm: f64) -> f64 {
        zoomed_label(px_per_mm, self.zoom)
    }

    /// The network's input for a patch cut with [`Self::patch`]: flips, then
    /// gain and shift clamped to the 8-bit range, then [`normalise`]d — in
    /// floating point throughout, so nothing is rounded twice.
    pub fn network_input(&self, img: &GrayImage) -> Vec<f32> {
        let (w, h) = (img.width() as usize, img.height() as usize);
        let raw = img.as_raw();
        let mut out = Vec::with_capacity(w * h);
        for y in 0..h {
            let sy = if self.flip_vertical { h - 1 - y } else { y };
            for x in 0..w {
                let sx = if self.flip_horizontal { w - 1 - x } else { x };
                let v = adjusted_level(f32::from(raw[sy * w + sx]), self.brightness, self.shift);
                out.push(normalise_level(v));
            }
        }
        out
    }

    /// The augmented patch as an 8-bit image (for looking at, or writing out).
    pub fn apply(&self, img: &GrayImage) -> GrayImage {
        let mut out = img.clone();
        if self.flip_horizontal {
            out = flip_horizontal(&out);
        }
        if self.flip_vertical {
            out = flip_vertical(&out);
        }
        adjust_intensity(&out, self.brightness, self.shift)
    }
}

/// The label of a patch zoomed by `k` (source side `k · P`), from the
/// photo's px/mm: `px_per_mm / k` (see the module doc for why).
pub fn zoomed_label(px_per_mm: f64, k: f64) -> f64 {
    px_per_mm / k
}

/// Mirrors the image left–right.
pub fn flip_horizontal(img: &GrayImage) -> GrayImage {
    image::imageops::flip_horizontal(img)
}

/// Mirrors the image top–bottom.
pub fn flip_vertical(img: &GrayImage) -> GrayImage {
    image::imageops::flip_vertical(img)
}

/// Every level `v` becomes `v · gain + shift`, rounded and clamped to 0–255
/// (glare saturates, as it does in a camera).
pub fn adjust_intensity(img: &GrayImage, gain: f32, shift: f32) -> GrayImage {
    let mut out = img.clone();
    for p in out.pixels_mut() {
        *p = Luma([adjusted_level(f32::from(p.0[0]), gain, shift).round() as u8]);
    }
    out
}

fn adjusted_level(v: f32, gain: f32, shift: f32) -> f32 {
    (v * gain + shift).clamp(0.0, 255.0)
}

/// One 8-bit level mapped to `[−1, 1]`: `v / 127.5 − 1`.
pub fn normalise_level(v: f32) -> f32 {
    v / 127.5 - 1.0
}

/// The image as the network reads it: row-major levels mapped to `[−1, 1]`.
pub fn normalise(img: &GrayImage) -> Vec<f32> {
    img.as_raw().iter().map(|&v| normalise_level(f32::from(v))).collect()
}

/// A seed for one (run, epoch, item) triple, so streams never overlap.
pub fn mix(seed: u64, epoch: u64, item: u64) -> u64 {
    let mut z = seed ^ epoch.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ item.wrapping_mul(0xD1B5_4A32_D192_ED03);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Point;
    use crate::patches::cut_patch;

    fn ramp() -> GrayImage {
        GrayImage::from_fn(4, 3, |x, y| Luma([(x * 10 + y * 100) as u8]))
    }

    #[test]
    fn normalisation_maps_the_8_bit_range_onto_minus_one_to_one() {
        let img = GrayImage::from_fn(3, 1, |x, _| Luma([[0u8, 255, 128][x as usize]]));
        let n = normalise(&img);
        assert_eq!(n[0], -1.0);
        assert_eq!(n[1], 1.0);
        assert!((n[2] - (128.0 / 127.5 - 1.0)).abs() < 1e-7);
    }

    #[test]
    fn flips_mirror_the_image() {
        let img = ramp();
        assert_eq!(flip_horizontal(&img).get_pixel(0, 1).0[0], 130);
        assert_eq!(flip_vertical(&img).get_pixel(0, 0).0[0], 200);
        assert_eq!(flip_horizontal(&flip_horizontal(&img)), img);
    }

    #[test]
    fn intensity_changes_scale_shift_and_saturate() {
        let img = ramp();
        let brighter = adjust_intensity(&img, 1.2, 0.0);
        assert_eq!(brighter.get_pixel(3, 1).0[0], 156);
        let shifted = adjust_intensity(&img, 1.0, -50.0);
        assert_eq!(shifted.get_pixel(0, 0).0[0], 0);
        assert_eq!(shifted.get_pixel(3, 2).0[0], 180);
        assert_eq!(adjust_intensity(&img, 1.2, 50.0).get_pixel(3, 2).0[0], 255);
    }

    #[test]
    fn draws_are_seeded_within_range_and_switchable() {
        let cfg = AugmentConfig::default();
        assert_eq!(cfg.draw(9), cfg.draw(9));
        let draws: Vec<Augmentation> = (0..2000).map(|s| cfg.draw(s)).collect();
        assert!(draws.iter().all(|a| (0.8..=1.2).contains(&a.brightness)));
        assert!(draws.iter().all(|a| (-50.0..=50.0).contains(&a.shift)));
        assert!(draws.iter().all(|a| (0.8..=1.25).contains(&a.zoom)));
        let flipped = draws.iter().filter(|a| a.flip_horizontal).count();
        assert!((900..1100).contains(&flipped), "{flipped}");
        // Log-uniform: as many zooms above 1 as below.
        let above = draws.iter().filter(|a| a.zoom > 1.0).count();
        assert!((900..1100).contains(&above), "{above}");
        assert!((0..100).all(|s| AugmentConfig::NONE.draw(s) == Augmentation::IDENTITY));
        // Switching one off leaves the others' draws as they were.
        let no_shift = AugmentConfig { shift: None, ..cfg };
        let (a, b) = (cfg.draw(5), no_shift.draw(5));
        assert_eq!((a.brightness, a.zoom, a.flip_vertical), (b.brightness, b.zoom, b.flip_vertical));
        assert_eq!(b.shift, 0.0);
        assert_eq!(cfg.max_zoom(), 1.25);
        assert_eq!(AugmentConfig::NONE.max_zoom(), 1.0);
    }

    #[test]
    fn network_input_matches_the_8_bit_steps_up_to_rounding() {
        let img = GrayImage::from_fn(8, 8, |x, y| Luma([(x * 31 + y * 7) as u8]));
        let aug = Augmentation { brightness: 0.9, shift: 20.0, flip_horizontal: true, flip_vertical: true, zoom: 1.0 };
        let direct = aug.network_input(&img);
        let stepwise = normalise(&aug.apply(&img));
        assert!(direct.iter().zip(&stepwise).all(|(a, b)| (a - b).abs() <= 0.5 / 127.5 + 1e-6));
        assert_eq!(Augmentation::IDENTITY.network_input(&img), normalise(&img));
    }

    /// The zoomed label must be the scale at which the resized patch shows
    /// the surface as an unzoomed patch of a photo at that scale would.
    #[test]
    fn a_zoomed_patch_looks_like_a_photo_at_the_divided_label() {
        // A surface with soft bars 10 mm apart, photographed at 4 px/mm and at 4 / k px/mm.
        let photo = |px_per_mm: f64| {
            GrayImage::from_fn(2000, 2000, |x, _| {
                let mm = (x as f64 + 0.5) / px_per_mm;
                Luma([(125.0 + 100.0 * (mm * std::f64::consts::TAU / 10.0).sin()).round() as u8])
            })
        };
        let (label, k, out) = (4.0, 1.25, 100);
        let base = Patch { centre: Point::new(1000.0, 1000.0), angle_rad: 0.0, size_px: 400.0 };
        let aug = Augmentation { zoom: k, ..Augmentation::IDENTITY };
        let zoomed = cut_patch(&photo(label), &aug.patch(&base), out);
        // The same P source px, from a photo whose scale is the zoomed label,
        // centred on the same point of the surface.
        let farther = aug.label(label);
        assert!((farther - 3.2).abs() < 1e-12);
        let same_spot = Patch { centre: Point::new(1000.0 * farther / label, 1000.0), ..base };
        let reference = cut_patch(&photo(farther), &same_spot, out);
        let diff = zoomed
            .as_raw()
            .iter()
            .zip(reference.as_raw())
            .map(|(&a, &b)| (f64::from(a) - f64::from(b)).abs())
            .sum::<f64>()
            / (out * out) as f64;
        assert!(diff < 3.0, "mean difference {diff:.2} levels");
        // Multiplying instead would show bars at a visibly different pitch.
        let wrong = label * k;
        let wrong_spot = Patch { centre: Point::new(1000.0 * wrong / label, 1000.0), ..base };
        let mismatch = cut_patch(&photo(wrong), &wrong_spot, out);
        let wrong_diff = zoomed
            .as_raw()
            .iter()
            .zip(mismatch.as_raw())
            .map(|(&a, &b)| (f64::from(a) - f64::from(b)).abs())
            .sum::<f64>()
            / (out * out) as f64;
        assert!(wrong_diff > 30.0, "mean difference {wrong_diff:.2} levels");
    }
}
