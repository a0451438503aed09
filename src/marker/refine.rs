//! Sub-pixel corners by edge-line fitting.
//!
//! A marker's outer edges are straight lines in the photo (a homography keeps
//! lines straight), and each is seen along its whole length, while a corner is
//! a single blurred point. So each side's edge is located to a fraction of a
//! pixel at many places along it (the steepest dark-to-bright step across the
//! edge), a line is fitted through those points, and the corners are where the
//! fitted lines meet. Near the corners the edge is left out: blur bends it.

use crate::geometry::{Point, line_intersection};
use crate::photo::sample_bilinear;
use image::GrayImage;

/// Step between intensity samples across an edge, in pixels.
const PROFILE_STEP: f64 = 0.25;
/// Share of each side, at each end, not used for the fit.
const CORNER_EXCLUSION: f64 = 0.12;

/// Refined corners (same order as given), or `None` when an edge cannot be
/// located or the fit moves a corner further than about a cell.
/// `initial_error` is how far off, in pixels, the given corners may be.
pub(crate) fn refine_corners(
    img: &GrayImage,
    corners: &[Point; 4],
    n_cells: usize,
    initial_error: f64,
) -> Option<[Point; 4]> {
    let side = crate::marker::scale::side_lengths(corners).iter().sum::<f64>() / 4.0;
    let cell = side / n_cells as f64;
    let max_shift = cell.max(1.5).max(1.5 * initial_error);
    let mut current = *corners;
    // Wide searches first (a coarse corner may be off by most of a cell, and
    // one bad corner tilts two sides), then a narrow one around the last fit.
    // Never wider than 1.2 cells: two cells in, a black bit next to a white
    // one makes an edge as strong as the marker's own.
    let wide = (0.6 * cell).max(2.0).max((1.5 * initial_error).min(1.2 * cell));
    for reach in [wide, wide, (0.25 * cell).clamp(1.5, 4.0)] {
        let lines: Vec<(Point, Point)> =
            (0..4).map(|i| fit_edge(img, current[i], current[(i + 1) % 4], reach)).collect::<Option<_>>()?;
        let mut next = current;
        for i in 0..4 {
            let (a0, a1) = lines[(i + 3) % 4];
            let (b0, b1) = lines[i];
            next[i] = line_intersection(a0, a1, b0, b1)?;
        }
        current = next;
    }
    let moved_too_far = current.iter().zip(corners).any(|(a, b)| a.distance(*b) > max_shift);
    (!moved_too_far).then_some(current)
}

/// The edge from `a` to `b` (corners clockwise on screen, so the marker lies
/// to the right of the direction of travel) as two points on the fitted line.
fn fit_edge(img: &GrayImage, a: Point, b: Point, reach: f64) -> Option<(Point, Point)> {
    let length = a.distance(b);
    let dir = b.sub(a).scale(1.0 / length);
    let outward = Point::new(dir.y, -dir.x);
    let count = (length * (1.0 - 2.0 * CORNER_EXCLUSION) / 1.5).clamp(6.0, 80.0) as usize;
    let mut points = Vec::with_capacity(count);
    for k in 0..count {
        let t = CORNER_EXCLUSION + (1.0 - 2.0 * CORNER_EXCLUSION) * (k as f64 + 0.5) / count as f64;
        let base = a.add(b.sub(a).scale(t));
        if let Some((offset, strength)) = edge_offset(img, base, outward, reach) {
            points.push((base.add(outward.scale(offset)), strength));
        }
    }
    if points.len() < count / 2 || points.len() < 4 {
        return None;
    }
    let line = fit_line(&points)?;
    // One round of outlier removal: edge points a texture grain pulled aside.
    let residuals: Vec<f64> = points.iter().map(|(p, _)| distance_to_line(*p, line)).collect();
    let mut sorted = residuals.clone();
    sorted.sort_by(f64::total_cmp);
    let limit = (3.0 * sorted[sorted.len() / 2]).max(0.3);
    let kept: Vec<(Point, f64)> =
        points.iter().zip(&residuals).filter(|(_, r)| **r <= limit).map(|(p, _)| *p).collect();
    if kept.len() < 4 {
        return Some(line);
    }
    fit_line(&kept)
}

/// Where, along `outward` from `base` within ±`reach`, the marker's dark
/// border gives way to the bright margin: the centroid of the intensity rise
/// around its steepest point, and the steepest rise per pixel. For a step
/// blurred by any symmetric kernel, or area-sampled by the sensor, that
/// centroid is the edge itself, also between samples.
fn edge_offset(img: &GrayImage, base: Point, outward: Point, reach: f64) -> Option<(f64, f64)> {
    let steps = (reach / PROFILE_STEP).ceil() as i64;
    let profile: Vec<f64> = (-steps - 1..=steps + 1)
        .map(|k| {
            let p = base.add(outward.scale(k as f64 * PROFILE_STEP));
            f64::from(sample_bilinear(img, p.x, p.y))
        })
        .collect();
    // slope[i] is the rise at offset (i - steps) · PROFILE_STEP.
    let slope: Vec<f64> =
        (1..profile.len() - 1).map(|i| (profile[i + 1] - profile[i - 1]) / (2.0 * PROFILE_STEP)).collect();
    let (peak, &best) = slope.iter().enumerate().max_by(|a, b| a.1.total_cmp(b.1))?;
    // A real edge rises by a clear margin; texture noise gives small slopes.
    if best < 4.0 {
        return None;
    }
    let floor = 0.2 * best;
    let mut lo = peak;
    while lo > 0 && slope[lo - 1] > floor {
        lo -= 1;
    }
    let mut hi = peak;
    while hi + 1 < slope.len() && slope[hi + 1] > floor {
        hi += 1;
    }
    let (weighted, total) = (lo..=hi).fold((0.0, 0.0), |(wsum, tot), i| (wsum + i as f64 * slope[i], tot + slope[i]));
    let offset = (weighted / total - steps as f64) * PROFILE_STEP;
    Some((offset, best))
}

/// Weighted total-least-squares line through the points, as two points on it.
fn fit_line(points: &[(Point, f64)]) -> Option<(Point, Point)> {
    let total: f64 = points.iter().map(|(_, w)| w).sum();
    if total <= 0.0 {
        return None;
    }
    let cx = points.iter().map(|(p, w)| p.x * w).sum::<f64>() / total;
    let cy = points.iter().map(|(p, w)| p.y * w).sum::<f64>() / total;
    let (mut sxx, mut sxy, mut syy) = (0.0, 0.0, 0.0);
    for (p, w) in points {
        let (dx, dy) = (p.x - cx, p.y - cy);
        sxx += w * dx * dx;
        sxy += w * dx * dy;
        syy += w * dy * dy;
    }
    // Direction of the principal axis of the scatter.
    let angle = 0.5 * (2.0 * sxy).atan2(sxx - syy);
    let centre = Point::new(cx, cy);
    let dir = Point::new(angle.cos(), angle.sin());
    Some((centre, centre.add(dir)))
}

fn distance_to_line(p: Point, (a, b): (Point, Point)) -> f64 {
    let d = b.sub(a);
    (p.sub(a).cross(d) / d.norm()).abs()
}

#[cfg(test)]
mod tests {
    use super::*;
    use image::Luma;

    /// A dark square with exact edges at 20.3 and 70.3 (x) and 15.6 and 65.6
    /// (y), area-sampled so edge pixels take partial values.
    fn square() -> GrayImage {
        let cover = |lo: f64, hi: f64, p: u32| ((p as f64 + 1.0).min(hi) - (p as f64).max(lo)).clamp(0.0, 1.0);
        GrayImage::from_fn(100, 90, |x, y| {
            let a = cover(20.3, 70.3, x) * cover(15.6, 65.6, y);
            Luma([(220.0 - 190.0 * a).round() as u8])
        })
    }

    #[test]
    fn corners_land_on_the_true_edges() {
        let rough = [Point::new(21.0, 16.5), Point::new(69.0, 15.0), Point::new(71.0, 66.0), Point::new(19.5, 64.8)];
        let fine = refine_corners(&square(), &rough, 7, 1.0).unwrap();
        let truth = [Point::new(20.3, 15.6), Point::new(70.3, 15.6), Point::new(70.3, 65.6), Point::new(20.3, 65.6)];
        for (f, t) in fine.iter().zip(&truth) {
            assert!(f.distance(*t) < 0.05, "{f:?} vs {t:?}");
        }
    }

    #[test]
    fn a_flat_image_has_no_edges() {
        let flat = GrayImage::from_pixel(100, 90, Luma([100]));
        let rough = [Point::new(20.0, 15.0), Point::new(70.0, 15.0), Point::new(70.0, 65.0), Point::new(20.0, 65.0)];
        assert!(refine_corners(&flat, &rough, 7, 1.0).is_none());
    }
}
