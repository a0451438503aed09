//! Reading a candidate's cells: perspective removal by sampling the cell grid
//! through the candidate's homography, a two-class (Otsu) split of the cell
//! intensities, and the check that the border ring is black.

use crate::geometry::{Homography, Point};
use crate::photo::sample_bilinear;
use image::GrayImage;

/// The cells read from one candidate for markers of `n × n` bits.
#[derive(Debug, Clone)]
pub(crate) struct Reading {
    /// Inner bits, row-major from the candidate's first corner, most
    /// significant first, 1 = white.
    pub bits: u64,
    /// Share of border cells that read white (a marker has none).
    pub border_errors: f64,
    /// How far the cells sit from the split between black and white, as a share
    /// of the black-to-white difference (1 = every cell pure black or white).
    pub contrast_margin: f64,
    /// Share of the intensity variance that lies between cells rather than
    /// within them: near 1 when the grid matches the printed cells, lower
    /// when cells straddle printed edges (a grid of the wrong size).
    pub grid_fit: f64,
}

/// Cells whose black and white means differ by less than this are not a
/// printed pattern (the grey-level span of a flat or washed-out region).
const MIN_CELL_CONTRAST: f32 = 24.0;

/// Reads the `(n + 2) × (n + 2)` grid (bits plus the one-cell black border)
/// inside `corners` (clockwise, the first taken as the grid's top-left).
pub(crate) fn read_cells(img: &GrayImage, corners: &[Point; 4], n: usize) -> Option<Reading> {
    let cells = n + 2;
    let grid = cells as f64;
    let unit = [Point::new(0.0, 0.0), Point::new(grid, 0.0), Point::new(grid, grid), Point::new(0.0, grid)];
    let to_image = Homography::from_points(&unit, corners)?;
    let side_px = crate::marker::scale::side_lengths(corners).iter().sum::<f64>() / 4.0;
    let (means, within_variance) = cell_statistics(img, &to_image, cells, side_px / grid);
    let threshold = otsu_split(&means)?;
    let (mut black_sum, mut black_n, mut white_sum, mut white_n) = (0.0f32, 0, 0.0f32, 0);
    for &m in &means {
        if m > threshold {
            white_sum += m;
            white_n += 1;
        } else {
            black_sum += m;
            black_n += 1;
        }
    }
    if white_n == 0 || black_n == 0 {
        return None;
    }
    let (black, white) = (black_sum / black_n as f32, white_sum / white_n as f32);
    if white - black < MIN_CELL_CONTRAST {
        return None;
    }
    let is_white = |r: usize, c: usize| means[r * cells + c] > threshold;
    let border: Vec<(usize, usize)> = (0..cells)
        .flat_map(|r| (0..cells).map(move |c| (r, c)))
        .filter(|&(r, c)| r == 0 || r == cells - 1 || c == 0 || c == cells - 1)
        .collect();
    let border_white = border.iter().filter(|&&(r, c)| is_white(r, c)).count();
    let mut bits = 0u64;
    for r in 1..=n {
        for c in 1..=n {
            bits = (bits << 1) | u64::from(is_white(r, c));
        }
    }
    let grand_mean = means.iter().sum::<f32>() / means.len() as f32;
    let between_variance = means.iter().map(|m| (m - grand_mean).powi(2)).sum::<f32>() / means.len() as f32;
    let grid_fit = between_variance / (between_variance + within_variance).max(f32::MIN_POSITIVE);
    let half_span = (white - black) / 2.0;
    let margin = means.iter().map(|&m| ((m - threshold).abs() / half_span).min(1.0)).sum::<f32>() / means.len() as f32;
    Some(Reading {
        bits,
        border_errors: border_white as f64 / border.len() as f64,
        contrast_margin: f64::from(margin),
        grid_fit: f64::from(grid_fit),
    })
}

/// Mean intensity of the central part of each cell, row-major, and the mean
/// variance within cells. A cell's outer 15 % on each side is left out: it
/// blurs into the neighbours.
fn cell_statistics(img: &GrayImage, to_image: &Homography, cells: usize, cell_px: f64) -> (Vec<f32>, f32) {
    let samples = (cell_px * 0.7).round().clamp(3.0, 6.0) as usize;
    let step = 0.7 / samples as f64;
    let mut means = Vec::with_capacity(cells * cells);
    let mut within = 0.0f32;
    for r in 0..cells {
        for c in 0..cells {
            let (mut sum, mut sum_sq) = (0.0f32, 0.0f32);
            for i in 0..samples {
                for j in 0..samples {
                    let u = c as f64 + 0.15 + step * (j as f64 + 0.5);
                    let v = r as f64 + 0.15 + step * (i as f64 + 0.5);
                    let p = to_image.apply(Point::new(u, v));
                    let value = sample_bilinear(img, p.x, p.y);
                    sum += value;
                    sum_sq += value * value;
                }
            }
            let n = (samples * samples) as f32;
            let mean = sum / n;
            means.push(mean);
            within += (sum_sq / n - mean * mean).max(0.0);
        }
    }
    let count = means.len() as f32;
    (means, within / count)
}

/// The split between two classes of values that maximises the between-class
/// variance (Otsu's criterion), searched over the midpoints of sorted values.
fn otsu_split(values: &[f32]) -> Option<f32> {
    let mut sorted = values.to_vec();
    sorted.sort_by(f32::total_cmp);
    let n = sorted.len();
    let total: f32 = sorted.iter().sum();
    let mut below = 0.0f32;
    let mut best = (f32::MIN, None);
    for k in 1..n {
        below += sorted[k - 1];
        let (n0, n1) = (k as f32, (n - k) as f32);
        let (m0, m1) = (below / n0, (total - below) / n1);
        let between = n0 * n1 * (m0 - m1) * (m0 - m1);
        if between > best.0 && sorted[k] > sorted[k - 1] {
            best = (between, Some((sorted[k - 1] + sorted[k]) / 2.0));
        }
    }
    best.1
}

#[cfg(test)]
mod tests {
    use super::*;
    use image::Luma;

    /// A 4×4-bit marker drawn axis-aligned with 10 px cells at offset 10.
    fn drawn(bits: u64) -> GrayImage {
        GrayImage::from_fn(80, 80, |x, y| {
            let (c, r) = ((x as i64 - 10) / 10, (y as i64 - 10) / 10);
            let inside = (0..6).contains(&c) && (0..6).contains(&r) && x >= 10 && y >= 10;
            let white = if !inside {
                true
            } else if r == 0 || c == 0 || r == 5 || c == 5 {
                false
            } else {
                let i = (r - 1) * 4 + (c - 1);
                (bits >> (15 - i)) & 1 == 1
            };
            Luma([if white { 230 } else { 25 }])
        })
    }

    fn frame() -> [Point; 4] {
        [Point::new(10.0, 10.0), Point::new(70.0, 10.0), Point::new(70.0, 70.0), Point::new(10.0, 70.0)]
    }

    #[test]
    fn reads_the_drawn_bits_and_a_black_border() {
        let code = 0b1011_0010_0110_1101;
        let reading = read_cells(&drawn(code), &frame(), 4).unwrap();
        assert_eq!(reading.bits, code);
        assert_eq!(reading.border_errors, 0.0);
        assert!(reading.contrast_margin > 0.95);
        assert!(reading.grid_fit > 0.95, "{}", reading.grid_fit);
    }

    #[test]
    fn a_grid_of_the_wrong_size_fits_worse() {
        let img = drawn(0b1011_0010_0110_1101);
        let right = read_cells(&img, &frame(), 4).unwrap().grid_fit;
        for wrong in [3, 5] {
            let fit = read_cells(&img, &frame(), wrong).map_or(0.0, |r| r.grid_fit);
            assert!(fit < right - 0.05, "{wrong}: {fit} vs {right}");
        }
    }

    #[test]
    fn a_flat_region_has_no_cells() {
        let flat = GrayImage::from_pixel(80, 80, Luma([128]));
        assert!(read_cells(&flat, &frame(), 4).is_none());
    }

    #[test]
    fn otsu_splits_two_clusters() {
        let t = otsu_split(&[10.0, 12.0, 11.0, 200.0, 210.0]).unwrap();
        assert!(t > 12.0 && t < 200.0);
    }
}
