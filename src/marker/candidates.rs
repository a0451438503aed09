//! Candidate quadrilaterals: dark convex four-sided outlines that might be a
//! marker's black border, found level by level in an image pyramid.
//!
//! Each pyramid level looks only for outlines whose sides span a fixed range
//! of that level's pixels (`LEVEL_SIDE_MIN..LEVEL_SIDE_MAX`): a marker is found
//! at the level where it appears 12–30 px wide, so one small threshold window
//! serves every marker size (where OpenCV runs several windows at full
//! resolution), and the full-resolution level only has to look for the
//! smallest markers.

use crate::geometry::{self, Point};
use image::GrayImage;
use imageproc::contours::{find_contours_with_threshold, BorderType};
use imageproc::contrast::adaptive_threshold;
use imageproc::geometry::approximate_polygon_dp;

/// Smallest side, in pixels of the level it is found on, of an outline that
/// is taken as a candidate on any level but full resolution.
const LEVEL_SIDE_MIN: f64 = 12.0;
/// Largest side, in level pixels, before the next coarser level takes over.
/// Above 2× the minimum so consecutive levels overlap.
const LEVEL_SIDE_MAX: f64 = 30.0;
/// The coarsest level is the first whose longer side is at most this.
const COARSEST_LEVEL_SIZE: u32 = 400;
/// Half-width of the adaptive threshold window in level pixels: about half a
/// marker side at the small end of the level's range.
const THRESHOLD_RADIUS: u32 = 7;
/// Polygon approximation tolerance, as a share of the outline's length.
const POLYGON_TOLERANCE: f64 = 0.04;
/// Outlines closer than this (level px) to the image edge are dropped: their
/// border cells cannot be read.
const EDGE_MARGIN: f64 = 2.0;

/// A quadrilateral that may be a marker, in full-resolution coordinates.
#[derive(Debug, Clone)]
pub(crate) struct Candidate {
    /// Corners clockwise on screen, starting anywhere.
    pub corners: [Point; 4],
    /// Pyramid level it was found on (0 = full resolution).
    #[allow(dead_code)] // kept for debugging output
    pub level: usize,
}

/// A level of the image pyramid and the outline sizes it is responsible for.
struct Level {
    image: GrayImage,
    /// Full-resolution pixels per level pixel.
    scale: f64,
    /// Accepted side range, in level pixels.
    side_range: (f64, f64),
}

/// All candidate quadrilaterals for markers with sides of at least
/// `min_side_px` full-resolution pixels.
pub(crate) fn find_candidates(img: &GrayImage, min_side_px: f64, threshold_delta: i32) -> Vec<Candidate> {
    let levels = pyramid(img, min_side_px);
    let per_level = |(index, level): (usize, &Level)| candidates_on_level(level, index, threshold_delta);
    #[cfg(not(target_arch = "wasm32"))]
    {
        use rayon::prelude::*;
        levels.par_iter().enumerate().flat_map_iter(per_level).collect()
    }
    #[cfg(target_arch = "wasm32")]
    {
        levels.iter().enumerate().flat_map(per_level).collect()
    }
}

/// The levels worth searching: full resolution down to the coarsest, skipping
/// fine levels whose whole side range is below `min_side_px`.
fn pyramid(img: &GrayImage, min_side_px: f64) -> Vec<Level> {
    let mut levels = Vec::new();
    let mut scale = 1.0;
    let mut current: Option<GrayImage> = None;
    loop {
        let image_ref = current.as_ref().unwrap_or(img);
        let coarsest = image_ref.width().max(image_ref.height()) <= COARSEST_LEVEL_SIZE
            || image_ref.width().min(image_ref.height()) < 2 * LEVEL_SIDE_MIN as u32;
        let lo = if scale == 1.0 { min_side_px.max(4.0) } else { LEVEL_SIDE_MIN.max(min_side_px / scale) };
        let hi = if coarsest { f64::INFINITY } else { LEVEL_SIDE_MAX };
        let next = if coarsest { None } else { Some(halve(image_ref)) };
        if lo < hi {
            let image = current.take().unwrap_or_else(|| img.clone());
            levels.push(Level { image, scale, side_range: (lo, hi) });
        }
        match next {
            Some(n) => {
                current = Some(n);
                scale *= 2.0;
            }
            None => break,
        }
    }
    levels
}

/// Half-size image by 2×2 area averaging (an odd last row or column is
/// dropped, so level coordinates stay an exact multiple of full resolution).
fn halve(img: &GrayImage) -> GrayImage {
    let (w, h) = (img.width() / 2, img.height() / 2);
    let src = img.as_raw();
    let sw = img.width() as usize;
    let mut out = vec![0u8; (w * h) as usize];
    for (y, row) in out.chunks_exact_mut(w as usize).enumerate() {
        let r0 = &src[2 * y * sw..];
        let r1 = &src[(2 * y + 1) * sw..];
        for (x, px) in row.iter_mut().enumerate() {
            let s = u16::from(r0[2 * x]) + u16::from(r0[2 * x + 1]) + u16::from(r1[2 * x]) + u16::from(r1[2 * x + 1]);
            *px = ((s + 2) / 4) as u8;
        }
    }
    GrayImage::from_raw(w, h, out).expect("buffer matches dimensions")
}

fn candidates_on_level(level: &Level, index: usize, threshold_delta: i32) -> Vec<Candidate> {
    let (lo, hi) = level.side_range;
    // Bright where a pixel is not clearly darker than its neighbourhood; a
    // dark marker border is then a hole in the bright region, and the hole's
    // border runs along the marker's outer edge.
    let binary = adaptive_threshold(&level.image, THRESHOLD_RADIUS, threshold_delta);
    let (w, h) = (f64::from(level.image.width()), f64::from(level.image.height()));
    find_contours_with_threshold::<i32>(&binary, 0)
        .into_iter()
        .filter(|c| c.border_type == BorderType::Hole)
        // An outline's length in 8-connected steps is within [perimeter/√2, perimeter].
        .filter(|c| (c.points.len() as f64) >= 4.0 * lo * 0.7 && (c.points.len() as f64) <= 4.0 * hi * 1.5)
        .filter_map(|c| quadrilateral(&c.points, lo, hi, w, h))
        .map(|quad| Candidate { corners: quad.map(|p| p.scale(level.scale)), level: index })
        .collect()
}

/// The outline as a convex quadrilateral with sides in range, if it is one.
type IPoint = imageproc::point::Point<i32>;

fn quadrilateral(points: &[IPoint], lo: f64, hi: f64, w: f64, h: f64) -> Option<[Point; 4]> {
    let poly = approximate_closed_outline(points, POLYGON_TOLERANCE * points.len() as f64);
    if poly.len() != 4 {
        return None;
    }
    // Contour points are pixel indices; their centres sit at +0.5.
    let mut quad: [Point; 4] = std::array::from_fn(|i| Point::new(f64::from(poly[i].x) + 0.5, f64::from(poly[i].y) + 0.5));
    if geometry::signed_area(&quad) < 0.0 {
        quad.reverse();
    }
    if !geometry::is_convex(&quad) {
        return None;
    }
    let sides: [f64; 4] = std::array::from_fn(|i| quad[i].distance(quad[(i + 1) % 4]));
    let (shortest, longest) = sides.iter().fold((f64::MAX, 0.0f64), |(a, b), &s| (a.min(s), b.max(s)));
    let mean = sides.iter().sum::<f64>() / 4.0;
    // Tilts up to ~60° still leave the shorter side above a third of the longer.
    if mean < lo || mean >= hi || shortest < longest / 3.0 {
        return None;
    }
    let near_edge = quad.iter().any(|p| p.x < EDGE_MARGIN || p.y < EDGE_MARGIN || p.x > w - EDGE_MARGIN || p.y > h - EDGE_MARGIN);
    (!near_edge).then_some(quad)
}

/// Douglas–Peucker approximation of a closed outline. The open-curve
/// algorithm keeps both end points, so the outline is cut in two at points
/// that are vertices of any polygon approximating it: the point farthest from
/// the centroid (a quadrilateral's farthest point from its centre is a
/// corner) and the point farthest from that one.
fn approximate_closed_outline(points: &[IPoint], epsilon: f64) -> Vec<IPoint> {
    if points.len() < 4 {
        return points.to_vec();
    }
    let n = points.len() as f64;
    let cx = points.iter().map(|p| f64::from(p.x)).sum::<f64>() / n;
    let cy = points.iter().map(|p| f64::from(p.y)).sum::<f64>() / n;
    let farthest_from = |x: f64, y: f64| {
        (0..points.len())
            .max_by(|&a, &b| {
                let d = |p: &IPoint| (f64::from(p.x) - x).powi(2) + (f64::from(p.y) - y).powi(2);
                d(&points[a]).total_cmp(&d(&points[b]))
            })
            .unwrap_or(0)
    };
    let first = farthest_from(cx, cy);
    let mut ring = points[first..].to_vec();
    ring.extend_from_slice(&points[..first]);
    let second = farthest_from(f64::from(ring[0].x), f64::from(ring[0].y));
    let second = (second + points.len() - first) % points.len();
    let mut back = ring[second..].to_vec();
    back.push(ring[0]);
    let mut poly = approximate_polygon_dp(&ring[..=second], epsilon, false);
    poly.pop();
    poly.extend(approximate_polygon_dp(&back, epsilon, false));
    poly.pop();
    poly
}

#[cfg(test)]
mod tests {
    use super::*;
    use image::Luma;

    fn dark_square(size: u32, x0: u32, side: u32) -> GrayImage {
        GrayImage::from_fn(size, size, |x, y| {
            let inside = (x0..x0 + side).contains(&x) && (x0..x0 + side).contains(&y);
            Luma([if inside { 20 } else { 220 }])
        })
    }

    #[test]
    fn finds_a_dark_square_at_full_resolution() {
        let img = dark_square(120, 40, 24);
        let found = find_candidates(&img, 8.0, 7);
        assert!(!found.is_empty());
        let c = &found[0];
        // Hole borders run on the bright pixels just outside the square, whose
        // centres are half a pixel outside its true edge.
        let xs: Vec<f64> = c.corners.iter().map(|p| p.x).collect();
        let min_x = xs.iter().cloned().fold(f64::MAX, f64::min);
        let max_x = xs.iter().cloned().fold(f64::MIN, f64::max);
        assert!((min_x - 39.5).abs() <= 1.0 && (max_x - 64.5).abs() <= 1.0, "{:?}", c.corners);
        assert!(geometry::signed_area(&c.corners) > 0.0);
    }

    #[test]
    fn large_squares_are_found_on_a_coarser_level() {
        let img = dark_square(1600, 300, 400);
        let found = find_candidates(&img, 16.0, 7);
        assert!(found.iter().any(|c| c.level > 0), "{found:?}");
        let c = found.iter().find(|c| c.level > 0).unwrap();
        assert!(c.corners.iter().all(|p| (p.x - 300.0).abs() < 12.0 || (p.x - 700.0).abs() < 12.0));
    }

    #[test]
    fn closed_outline_approximation_finds_the_four_corners_wherever_it_starts() {
        // An axis-aligned 20 px square outline, traced from the middle of a side.
        let mut outline: Vec<IPoint> = Vec::new();
        outline.extend((10..20).map(|x| IPoint::new(x, 0)));
        outline.extend((0..20).map(|y| IPoint::new(20, y)));
        outline.extend((0..20).map(|x| IPoint::new(20 - x, 20)));
        outline.extend((0..20).map(|y| IPoint::new(0, 20 - y)));
        outline.extend((0..10).map(|x| IPoint::new(x, 0)));
        let mut poly = approximate_closed_outline(&outline, 2.0);
        poly.sort_by_key(|p| (p.x, p.y));
        assert_eq!(poly, [IPoint::new(0, 0), IPoint::new(0, 20), IPoint::new(20, 0), IPoint::new(20, 20)]);
    }

    #[test]
    fn pyramid_skips_levels_too_fine_for_the_smallest_marker() {
        let img = GrayImage::new(3200, 2400);
        let levels = pyramid(&img, 100.0);
        assert!(levels.iter().all(|l| l.side_range.1 * l.scale >= 100.0));
        assert!(levels.last().unwrap().side_range.1.is_infinite());
    }
}
