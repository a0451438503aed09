//! Cutting a patch out of a photo: the rotated warp and the area-averaged
//! resampling to the network's input side.
//!
//! Two steps, streamed one row at a time:
//! 1. the turned square is read on a fine grid aligned with the patch, with
//!    `max(⌈size⌉, out)` samples per side (spacing at most one source pixel),
//!    each a bilinear interpolation of the photo;
//! 2. that grid is reduced to `out × out` by exact area weights (as OpenCV's
//!    `INTER_AREA`): each output pixel is the mean of the fine cells under its
//!    footprint, those cut by its edge counted by the fraction they overlap.
//!
//! Why this and not one bilinear read per output pixel: an 850 px patch
//! shown at 299 px has about 2.8 source pixels under each output pixel; a
//! single read would keep one of them and alias the fine texture (the very
//! detail that tells the scale) into false coarse patterns. The effective
//! filter here is the footprint's box convolved with bilinear's one-pixel
//! tent, so detail finer than the output grid averages to its mean. The cost
//! is one bilinear read per source pixel of the patch plus a few
//! multiply-adds (about 4 ms for an 850 → 299 px cut on one core natively),
//! and the memory one fine row plus the output.

use super::Patch;
use crate::geometry::Point;
use image::{GrayImage, Luma};

/// The patch cut from `img` and resampled to `out_px × out_px`, rounded to
/// 8-bit levels. Parts of the square outside the photo repeat its border
/// pixels (the sampler never places patches there).
pub fn cut_patch(img: &GrayImage, patch: &Patch, out_px: u32) -> GrayImage {
    let levels = cut_patch_levels(img, patch, out_px);
    GrayImage::from_fn(out_px, out_px, |x, y| {
        let v = levels[y as usize * out_px as usize + x as usize];
        Luma([v.round().clamp(0.0, 255.0) as u8])
    })
}

/// As [`cut_patch`], but the unrounded levels (0–255) in row-major order, for
/// callers that go straight on to the network without an 8-bit image.
pub fn cut_patch_levels(img: &GrayImage, patch: &Patch, out_px: u32) -> Vec<f32> {
    let out = out_px as usize;
    cut_on_fine_grid(img, patch, out, fine_side(patch.size_px, out))
}

/// Samples per side of the fine grid: enough that neighbours are at most one
/// source pixel apart, and never fewer than the output has.
fn fine_side(size_px: f64, out: usize) -> usize {
    (size_px.max(0.0).ceil() as usize).max(out).max(1)
}

/// The two steps of the module doc with a fine grid of `fine × fine` samples.
fn cut_on_fine_grid(img: &GrayImage, patch: &Patch, out: usize, fine: usize) -> Vec<f32> {
    let mut acc = vec![0.0f32; out * out];
    if out == 0 || img.width() == 0 || img.height() == 0 {
        return acc;
    }
    let weights = AreaWeights::new(fine, out);
    let step = patch.size_px / fine as f64;
    let (ex, ey) = patch.axes();
    let first = patch.to_image(step / 2.0, step / 2.0);
    let (along, down) = (ex.scale(step), ey.scale(step));
    let mut fine_row = vec![0.0f32; fine];
    let mut reduced = vec![0.0f32; out];
    for j in 0..fine {
        sample_row(img, first.add(down.scale(j as f64)), along, &mut fine_row);
        weights.reduce(&fine_row, &mut reduced);
        let [(k0, w0), (k1, w1)] = weights.of(j);
        add_scaled(&mut acc[k0 * out..(k0 + 1) * out], &reduced, w0);
        if w1 > 0.0 {
            add_scaled(&mut acc[k1 * out..(k1 + 1) * out], &reduced, w1);
        }
    }
    acc
}

fn add_scaled(dst: &mut [f32], src: &[f32], w: f32) {
    for (d, s) in dst.iter_mut().zip(src) {
        *d += s * w;
    }
}

/// Bilinear reads of `img` at `start + i·step` for each `i` of `row`, with
/// pixel centres at integer + 0.5 and the border extended outward.
fn sample_row(img: &GrayImage, start: Point, step: Point, row: &mut [f32]) {
    let (w, h) = (img.width() as usize, img.height() as usize);
    let end = start.add(step.scale(row.len().saturating_sub(1) as f64));
    let interior = |p: Point| p.x >= 0.5 && p.y >= 0.5 && p.x < w as f64 - 0.5 && p.y < h as f64 - 0.5;
    if interior(start) && interior(end) {
        sample_row_inside(img.as_raw(), w, start, step, row);
    } else {
        sample_row_clamped(img.as_raw(), w, h, start, step, row);
    }
}

/// [`sample_row`] for a row whose every read has its four neighbours inside
/// the image (the usual case: the segment's ends are inside, and so is all
/// of it), without per-read clamping.
fn sample_row_inside(raw: &[u8], w: usize, start: Point, step: Point, row: &mut [f32]) {
    // Positions in 32.32 fixed point: whole pixels and the fraction come out
    // by shifts, with no float-to-integer conversion per read.
    const ONE: f64 = (1u64 << 32) as f64;
    let fixed = |v: f64| (v * ONE).round() as i64;
    let (mut fx, mut fy) = (fixed(start.x - 0.5), fixed(start.y - 0.5));
    let (dx, dy) = (fixed(step.x), fixed(step.y));
    let last = raw.len() - 1;
    let frac = |v: i64| (v as u32) as f32 * (1.0 / ONE as f32);
    for out in row.iter_mut() {
        let at = (((fy >> 32) as usize) * w + (fx >> 32) as usize).min(last - w - 1);
        let (tx, ty) = (frac(fx), frac(fy));
        let (a, b) = (f32::from(raw[at]), f32::from(raw[at + 1]));
        let (c, d) = (f32::from(raw[at + w]), f32::from(raw[at + w + 1]));
        let top = a + (b - a) * tx;
        let bottom = c + (d - c) * tx;
        *out = top + (bottom - top) * ty;
        fx += dx;
        fy += dy;
    }
}

/// [`sample_row`] with every read clamped to the image, for rows that reach
/// past its border.
fn sample_row_clamped(raw: &[u8], w: usize, h: usize, start: Point, step: Point, row: &mut [f32]) {
    let (max_x, max_y) = ((w - 1) as f64, (h - 1) as f64);
    for (i, out) in row.iter_mut().enumerate() {
        let fx = (start.x + step.x * i as f64 - 0.5).clamp(0.0, max_x);
        let fy = (start.y + step.y * i as f64 - 0.5).clamp(0.0, max_y);
        let (x0, y0) = (fx as usize, fy as usize);
        let (x1, y1) = ((x0 + 1).min(w - 1), (y0 + 1).min(h - 1));
        let (tx, ty) = ((fx - x0 as f64) as f32, (fy - y0 as f64) as f32);
        let at = |x: usize, y: usize| f32::from(raw[y * w + x]);
        let top = at(x0, y0) + (at(x1, y0) - at(x0, y0)) * tx;
        let bottom = at(x0, y1) + (at(x1, y1) - at(x0, y1)) * tx;
        *out = top + (bottom - top) * ty;
    }
}

/// The area weights between `fine` cells and `out ≤ fine` footprints of
/// `fine / out` cells each, in the two forms the cut needs: per fine index,
/// the (at most two) footprints it overlaps and its share of each (for
/// spreading a fine row over output rows); and per footprint, the run of
/// fine cells under it and their shares (for reducing a fine row). A share
/// is overlap length over footprint length, so the shares reaching one
/// output sum to 1.
struct AreaWeights {
    shares: Vec<[(usize, f32); 2]>,
    /// First fine index under each footprint, and where its shares start in `taps`.
    runs: Vec<(usize, usize)>,
    taps: Vec<f32>,
}

impl AreaWeights {
    fn new(fine: usize, out: usize) -> Self {
        let ratio = fine as f64 / out as f64;
        let shares: Vec<[(usize, f32); 2]> = (0..fine)
            .map(|i| {
                let k0 = ((i as f64 / ratio) as usize).min(out - 1);
                let edge = (k0 + 1) as f64 * ratio;
                let spill = (i as f64 + 1.0 - edge).max(0.0);
                if spill > 1e-9 && k0 + 1 < out {
                    [(k0, ((1.0 - spill) / ratio) as f32), (k0 + 1, (spill / ratio) as f32)]
                } else {
                    [(k0, (1.0 / ratio) as f32), (k0, 0.0)]
                }
            })
            .collect();
        let mut per_output: Vec<Vec<(usize, f32)>> = vec![Vec::new(); out];
        for (i, pair) in shares.iter().enumerate() {
            for &(k, w) in pair.iter().filter(|(_, w)| *w > 0.0) {
                per_output[k].push((i, w));
            }
        }
        let (mut runs, mut taps) = (Vec::with_capacity(out), Vec::new());
        for list in &per_output {
            runs.push((list.first().map_or(0, |t| t.0), taps.len()));
            taps.extend(list.iter().map(|t| t.1));
        }
        runs.push((fine, taps.len()));
        AreaWeights { shares, runs, taps }
    }

    fn of(&self, i: usize) -> [(usize, f32); 2] {
        self.shares[i]
    }

    /// `reduced[k]` = the share-weighted sum of the fine cells under footprint `k`.
    fn reduce(&self, fine_row: &[f32], reduced: &mut [f32]) {
        for (k, r) in reduced.iter_mut().enumerate() {
            let ((start, t0), (_, t1)) = (self.runs[k], self.runs[k + 1]);
            let taps = &self.taps[t0..t1];
            *r = fine_row[start..start + taps.len()].iter().zip(taps).map(|(v, w)| v * w).sum();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn mean_and_sd(v: &[f32]) -> (f64, f64) {
        let n = v.len() as f64;
        let mean = v.iter().map(|&x| f64::from(x)).sum::<f64>() / n;
        let var = v.iter().map(|&x| (f64::from(x) - mean).powi(2)).sum::<f64>() / n;
        (mean, var.sqrt())
    }

    #[test]
    fn area_weights_cover_every_output_once() {
        for (fine, out) in [(850, 299), (300, 100), (299, 299), (1000, 7)] {
            let w = AreaWeights::new(fine, out);
            let mut total = vec![0.0f64; out];
            for i in 0..fine {
                for (k, s) in w.of(i) {
                    total[k] += f64::from(s);
                }
            }
            assert!(total.iter().all(|t| (t - 1.0).abs() < 1e-5), "{fine}→{out}: {total:?}");
        }
    }

    #[test]
    fn a_turned_patch_reads_the_photo_where_its_frame_says() {
        // Intensity is a linear function of position, so every output pixel
        // must equal its footprint centre's value, at any angle.
        let value = |p: Point| (p.x - 0.5) + 1.5 * (p.y - 0.5);
        let img = GrayImage::from_fn(100, 100, |x, y| Luma([(x as f64 + 1.5 * y as f64) as u8]));
        let out = 20u32;
        for k in 0..12 {
            let patch = Patch { centre: Point::new(50.3, 49.6), angle_rad: k as f64 * 0.27, size_px: 60.0 };
            let got = cut_patch_levels(&img, &patch, out);
            let cell = patch.size_px / f64::from(out);
            for j in 0..out as usize {
                for i in 0..out as usize {
                    let p = patch.to_image((i as f64 + 0.5) * cell, (j as f64 + 0.5) * cell);
                    let want = value(p);
                    let have = f64::from(got[j * out as usize + i]);
                    assert!((have - want).abs() < 0.35, "angle {}: pixel ({i},{j}) {have} vs {want}", patch.angle_rad);
                }
            }
        }
    }

    #[test]
    fn a_quarter_turn_moves_the_photo_s_top_edge_to_the_patch_s_left() {
        // Bright top half: with the patch turned a quarter clockwise, its own
        // x axis points down the photo, so the bright part lands on its left.
        let img = GrayImage::from_fn(64, 64, |_, y| Luma([if y < 32 { 200 } else { 10 }]));
        let patch = Patch { centre: Point::new(32.0, 32.0), angle_rad: std::f64::consts::FRAC_PI_2, size_px: 40.0 };
        let cut = cut_patch(&img, &patch, 10);
        for y in 0..10 {
            assert_eq!(cut.get_pixel(0, y).0[0], 200);
            assert_eq!(cut.get_pixel(9, y).0[0], 10);
        }
    }

    #[test]
    fn fine_stripes_average_to_their_mean_instead_of_aliasing() {
        // One-pixel stripes, far finer than the output grid of an 850 → 299 cut.
        let img = GrayImage::from_fn(1200, 1200, |x, _| Luma([if x % 2 == 0 { 0 } else { 255 }]));
        let patch = Patch { centre: Point::new(600.0, 600.0), angle_rad: 0.3, size_px: 850.0 };
        let (mean, sd) = mean_and_sd(&cut_patch_levels(&img, &patch, 299));
        assert!((mean - 127.5).abs() < 2.0 && sd < 12.0, "area-averaged: mean {mean:.1}, sd {sd:.1}");
        // One read per output pixel instead keeps stripes of false contrast.
        let (_, sd_point) = mean_and_sd(&cut_on_fine_grid(&img, &patch, 299, 299));
        assert!(sd_point > 40.0, "point-sampled sd {sd_point:.1}");
        // Three-pixel stripes are also averaged away when shown at 2.8 px per pixel.
        let img = GrayImage::from_fn(1200, 1200, |x, y| Luma([if (x + y) % 3 == 0 { 255 } else { 0 }]));
        let (mean, sd) = mean_and_sd(&cut_patch_levels(&img, &patch, 299));
        assert!((mean - 85.0).abs() < 2.0 && sd < 15.0, "mean {mean:.1}, sd {sd:.1}");
    }

    #[test]
    fn upscaling_a_small_patch_reads_each_output_pixel_once() {
        let img = GrayImage::from_fn(50, 50, |x, y| Luma([(x * 5) as u8 ^ (y * 3) as u8]));
        let patch = Patch { centre: Point::new(25.0, 25.0), angle_rad: 0.0, size_px: 10.0 };
        let cut = cut_patch(&img, &patch, 40);
        assert_eq!(cut.dimensions(), (40, 40));
        // Output pixel (2, 2) has its centre at source (20.625, 20.625).
        let want = crate::photo::sample_bilinear(&img, 20.625, 20.625);
        assert!((f32::from(cut.get_pixel(2, 2).0[0]) - want).abs() <= 0.5);
    }

    #[test]
    fn a_constant_photo_cuts_to_the_same_constant_even_past_its_border() {
        let img = GrayImage::from_pixel(300, 200, Luma([77]));
        let patch = Patch { centre: Point::new(10.0, 10.0), angle_rad: 1.0, size_px: 150.0 };
        assert!(cut_patch(&img, &patch, 51).pixels().all(|p| p.0[0] == 77));
    }
}
