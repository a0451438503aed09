//! What the camera does to the light after the lens forms the image: uneven
//! lighting, defocus, exposure and tone curve, sensor noise, quantisation.
//!
//! The order follows the physical chain: the light falling on the surface
//! varies (lighting gradient, vignetting), the optics blur it (Gaussian
//! defocus), the pipeline applies exposure and a tone curve, and the sensor
//! adds noise before the value is quantised to 8 bits. Noise is a pure
//! function of the seed and the pixel index, so it does not depend on threads.

use super::noise;
use super::rows::for_each_row;
use image::GrayImage;
use serde::{Deserialize, Serialize};

/// Camera and pipeline effects applied to a rendered scene.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Effects {
    /// Defocus blur, the Gaussian's standard deviation in pixels (0 = sharp).
    pub blur_sigma_px: f64,
    /// Sensor noise, the standard deviation in 8-bit levels.
    pub noise_sigma: f64,
    /// Tone-curve exponent: output = input^gamma (1 = linear; above 1 darkens mid-tones).
    pub gamma: f64,
    /// Exposure factor applied before the tone curve (1 = as rendered).
    pub brightness: f64,
    /// Radial fall-off of light: the relative loss at the image corners (0..1).
    pub vignetting: f64,
    /// Linear lighting gradient: relative change from the centre to the image edge
    /// along `gradient_angle_deg` (0..1).
    pub gradient: f64,
    /// Direction of the lighting gradient, degrees from the image x axis.
    pub gradient_angle_deg: f64,
    /// JPEG quality (1–100) when written as JPEG; `None` for lossless output.
    pub jpeg_quality: Option<u8>,
}

impl Default for Effects {
    fn default() -> Self {
        Self {
            blur_sigma_px: 0.0,
            noise_sigma: 0.0,
            gamma: 1.0,
            brightness: 1.0,
            vignetting: 0.0,
            gradient: 0.0,
            gradient_angle_deg: 0.0,
            jpeg_quality: Some(92),
        }
    }
}

/// Applies lighting, blur, tone curve and noise to a buffer of surface tones
/// (0 = black, 1 = white) and quantises it to an 8-bit image.
pub fn develop(mut tones: Vec<f32>, width: u32, height: u32, effects: &Effects, seed: u64) -> GrayImage {
    apply_lighting(&mut tones, width as usize, height as usize, effects);
    if effects.blur_sigma_px > 0.05 {
        tones = gaussian_blur(&tones, width as usize, height as usize, effects.blur_sigma_px);
    }
    let pixels = quantise(&tones, width as usize, effects, noise::derive(seed, 0x4E01));
    GrayImage::from_raw(width, height, pixels).expect("buffer matches the image size")
}

/// Multiplies each tone by the exposure and the light falling on it.
fn apply_lighting(tones: &mut [f32], width: usize, height: usize, e: &Effects) {
    let (cx, cy) = (width as f64 / 2.0, height as f64 / 2.0);
    let corner2 = cx * cx + cy * cy;
    let (s, c) = e.gradient_angle_deg.to_radians().sin_cos();
    // Distance from the centre to the edge along the gradient direction.
    let reach = (cx * c.abs() + cy * s.abs()).max(1.0);
    let e = *e;
    for_each_row(tones, width, move |y, row| {
        let dy = y as f64 + 0.5 - cy;
        for (x, t) in row.iter_mut().enumerate() {
            let dx = x as f64 + 0.5 - cx;
            let vignette = 1.0 - e.vignetting * (dx * dx + dy * dy) / corner2;
            let slope = 1.0 + e.gradient * (dx * c + dy * s) / reach;
            *t *= (e.brightness * vignette * slope).max(0.0) as f32;
        }
    });
}

/// A normalised Gaussian kernel truncated at 3.5 sigma.
fn gaussian_kernel(sigma: f64) -> Vec<f32> {
    let radius = (3.5 * sigma).ceil().max(1.0) as i64;
    let weights: Vec<f64> = (-radius..=radius).map(|i| (-(i * i) as f64 / (2.0 * sigma * sigma)).exp()).collect();
    let total: f64 = weights.iter().sum();
    weights.iter().map(|w| (w / total) as f32).collect()
}

/// Separable Gaussian blur with edge clamping. The vertical pass sums whole
/// rows, so both passes stream memory in order.
pub fn gaussian_blur(src: &[f32], width: usize, height: usize, sigma: f64) -> Vec<f32> {
    let kernel = gaussian_kernel(sigma);
    let radius = (kernel.len() / 2) as i64;
    let mut horizontal = vec![0.0f32; src.len()];
    for_each_row(&mut horizontal, width, |y, out| {
        let row = &src[y * width..(y + 1) * width];
        for (x, o) in out.iter_mut().enumerate() {
            let mut acc = 0.0;
            for (k, w) in kernel.iter().enumerate() {
                let sx = (x as i64 + k as i64 - radius).clamp(0, width as i64 - 1) as usize;
                acc += w * row[sx];
            }
            *o = acc;
        }
    });
    let mut out = vec![0.0f32; src.len()];
    let horizontal = &horizontal;
    for_each_row(&mut out, width, |y, out_row| {
        for (k, w) in kernel.iter().enumerate() {
            let sy = (y as i64 + k as i64 - radius).clamp(0, height as i64 - 1) as usize;
            let in_row = &horizontal[sy * width..(sy + 1) * width];
            for (o, v) in out_row.iter_mut().zip(in_row) {
                *o += w * v;
            }
        }
    });
    out
}

/// Tone curve, noise and rounding to 8-bit levels.
fn quantise(tones: &[f32], width: usize, e: &Effects, seed: u64) -> Vec<u8> {
    let mut pixels = vec![0u8; tones.len()];
    let curve = ToneCurve::new(e.gamma);
    let sigma = e.noise_sigma;
    for_each_row(&mut pixels, width, |y, out| {
        let row = &tones[y * width..(y + 1) * width];
        for (x, (o, &t)) in out.iter_mut().zip(row).enumerate() {
            let level = curve.level(t);
            let noisy = if sigma > 0.0 { level + sigma * pixel_normal(seed, x, y) } else { level };
            *o = noisy.round().clamp(0.0, 255.0) as u8;
        }
    });
    pixels
}

/// The tone curve `255 · t^gamma` as a table with linear interpolation: a
/// power per pixel would dominate the cost of developing a 20 MP image, and
/// the table is within a few hundredths of a level of it.
struct ToneCurve {
    table: Vec<f64>,
}

impl ToneCurve {
    const STEPS: usize = 4096;

    fn new(gamma: f64) -> ToneCurve {
        let table = (0..=Self::STEPS).map(|i| 255.0 * (i as f64 / Self::STEPS as f64).powf(gamma)).collect();
        ToneCurve { table }
    }

    #[inline]
    fn level(&self, tone: f32) -> f64 {
        let u = tone.clamp(0.0, 1.0) as f64 * Self::STEPS as f64;
        let i = (u as usize).min(Self::STEPS - 1);
        let f = u - i as f64;
        self.table[i] + f * (self.table[i + 1] - self.table[i])
    }
}

/// A standard normal deviate for pixel `(x, y)`; neighbouring pixel pairs share
/// one Box–Muller draw, using both of its outputs.
#[inline]
fn pixel_normal(seed: u64, x: usize, y: usize) -> f64 {
    let (a, b) = noise::normal_pair(noise::hash2(seed, (x / 2) as i64, y as i64));
    if x.is_multiple_of(2) { a } else { b }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn blur_preserves_the_mean_and_softens_a_step() {
        let (w, h) = (32, 8);
        let src: Vec<f32> = (0..w * h).map(|i| if i % w < w / 2 { 0.0 } else { 1.0 }).collect();
        let out = gaussian_blur(&src, w, h, 2.0);
        let (a, b): (f32, f32) = (src.iter().sum(), out.iter().sum());
        assert!((a - b).abs() < 1e-3);
        let edge = out[3 * w + w / 2];
        assert!(edge > 0.5 && edge < 0.8, "{edge}");
    }

    #[test]
    fn noise_has_the_requested_spread() {
        let tones = vec![0.5f32; 200 * 200];
        let e = Effects { noise_sigma: 5.0, ..Effects::default() };
        let img = develop(tones, 200, 200, &e, 1);
        let n = img.len() as f64;
        let mean = img.iter().map(|&v| v as f64).sum::<f64>() / n;
        let sd = (img.iter().map(|&v| (v as f64 - mean).powi(2)).sum::<f64>() / n).sqrt();
        assert!((mean - 127.5).abs() < 0.5, "{mean}");
        assert!((sd - 5.0).abs() < 0.3, "{sd}");
    }

    #[test]
    fn tone_curve_table_follows_the_power() {
        for gamma in [0.8, 1.0, 1.25] {
            let curve = ToneCurve::new(gamma);
            for i in 0..=1000 {
                let t = i as f64 / 1000.0;
                let exact = 255.0 * t.powf(gamma);
                assert!((curve.level(t as f32) - exact).abs() < 0.3, "{gamma} at {t}");
            }
        }
    }

    #[test]
    fn lighting_gradient_brightens_one_side() {
        let tones = vec![0.5f32; 100 * 10];
        let e = Effects { gradient: 0.4, ..Effects::default() };
        let img = develop(tones, 100, 10, &e, 1);
        assert!(img.get_pixel(95, 5)[0] > img.get_pixel(5, 5)[0] + 40);
    }
}
