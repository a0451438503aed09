//! Candidate quadrilaterals: dark convex four-sided outlines that might be a
//! marker's black border, found level by level in an image pyramid.
//!
//! Each pyramid level looks only for outlines whose sides span a fixed range
//! of that level's pixels (`LEVEL_SIDE_MIN..LEVEL_SIDE_MAX`): a marker is found
//! at the level where it appears 12–30 px wide, so one small threshold window
//! serves every marker size (where OpenCV runs several windows at full
//! resolution), and the full-resolution level only has to look for the
//! smallest markers. On large photos even that is skipped: the half-size
//! level points out the small dark regions that could be tiny markers, and
//! full resolution is searched only around them.

use super::components::{Component, Components, threshold_dark};
use crate::geometry::{self, Point};
use image::GrayImage;
use imageproc::contours::{BorderType, find_contours};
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
/// Share of the smallest marker side searched for that an outline may measure.
const SIDE_SLACK: f64 = 0.85;
/// Regions up to this extent (px) are mostly dark inside after thresholding:
/// about twice the threshold window.
const FILLED_EXTENT_MAX: f64 = 4.0 * THRESHOLD_RADIUS as f64;
/// Grey levels between a hinted region's mean and the brightest pixel around it.
const HINT_MIN_CONTRAST: f64 = 60.0;
/// Polygon tolerance for hints, as a share of the region's box perimeter.
const HINT_POLYGON_TOLERANCE: f64 = 0.08;
/// Photos above this many pixels are not searched whole at full resolution:
/// the half-size level's small dark regions say where to look.
const FULL_SEARCH_MAX_PIXELS: u64 = 6_000_000;
/// Full-resolution pixels searched around a hinted region on each side.
const HINT_PADDING: u32 = 6 + THRESHOLD_RADIUS;

/// A quadrilateral that may be a marker, in full-resolution coordinates.
#[derive(Debug, Clone)]
pub(crate) struct Candidate {
    /// Corners clockwise on screen, starting anywhere.
    pub corners: [Point; 4],
    /// Pyramid level it was found on (0 = full resolution): its corners may
    /// be off by about 2^level pixels.
    pub level: usize,
}

/// A level of the image pyramid and the outline sizes it is responsible for.
struct Level {
    image: GrayImage,
    /// Full-resolution pixels per level pixel.
    scale: f64,
    /// Accepted side range, in level pixels.
    side_range: (f64, f64),
    /// Smallest side (level px) of the regions below `side_range` to report
    /// as hints for a full-resolution search, if any.
    hint_min_side: Option<f64>,
}

/// All candidate quadrilaterals for markers with sides of at least
/// `min_side_px` full-resolution pixels.
pub(crate) fn find_candidates(img: &GrayImage, min_side_px: f64, threshold_delta: i32) -> Vec<Candidate> {
    let full_search = u64::from(img.width()) * u64::from(img.height()) <= FULL_SEARCH_MAX_PIXELS;
    let levels = pyramid(img, min_side_px, full_search);
    let indexed: Vec<(usize, &Level)> = levels.iter().enumerate().collect();
    crate::parallel::flat_map(&indexed, |&(index, level)| {
        let (quads, hints) = scan(&level.image, level.side_range, level.hint_min_side, threshold_delta);
        let mut found: Vec<Candidate> =
            quads.into_iter().map(|q| Candidate { corners: q.map(|p| p.scale(level.scale)), level: index }).collect();
        if !hints.is_empty() {
            // The same lower bound as a whole full-resolution search, and up
            // to the level's own range so the two overlap.
            let sides = ((SIDE_SLACK * min_side_px).max(4.0), LEVEL_SIDE_MAX.min(LEVEL_SIDE_MIN * level.scale * 1.5));
            found.extend(search_hints(img, &hints, level.scale, sides, threshold_delta));
        }
        found
    })
}

/// Full-resolution search around regions a coarser level found too small for
/// itself (bounding boxes in that level's pixels, `scale` full-resolution
/// pixels each), for sides in `side_range` full-resolution pixels.
fn search_hints(
    img: &GrayImage,
    hints: &[Component],
    scale: f64,
    side_range: (f64, f64),
    delta: i32,
) -> Vec<Candidate> {
    let k = scale as u32;
    crate::parallel::flat_map(hints, |hint| {
        let x0 = (hint.x0 * k).saturating_sub(HINT_PADDING);
        let y0 = (hint.y0 * k).saturating_sub(HINT_PADDING);
        let x1 = (hint.x1 * k + HINT_PADDING).min(img.width());
        let y1 = (hint.y1 * k + HINT_PADDING).min(img.height());
        let crop = crop(img, x0, y0, x1 - x0, y1 - y0);
        let offset = Point::new(f64::from(x0), f64::from(y0));
        let (quads, _) = scan(&crop, side_range, None, delta);
        // A quadrilateral at the crop's edge may be cut by the crop, not the photo.
        let inside = |q: &[Point; 4]| {
            q.iter().all(|p| {
                let at_cut = |v: f64, lo: u32, hi: u32, limit: u32| {
                    (lo > 0 && v < EDGE_MARGIN + 1.0) || (hi < limit && v > f64::from(hi - lo) - EDGE_MARGIN - 1.0)
                };
                !at_cut(p.x, x0, x1, img.width()) && !at_cut(p.y, y0, y1, img.height())
            })
        };
        quads.into_iter().filter(inside).map(|q| Candidate { corners: q.map(|p| p.add(offset)), level: 0 }).collect()
    })
}

/// A copy of the `w × h` region at (`x0`, `y0`), row by row.
fn crop(img: &GrayImage, x0: u32, y0: u32, w: u32, h: u32) -> GrayImage {
    let stride = img.width() as usize;
    let mut pixels = Vec::with_capacity((w * h) as usize);
    for y in y0..y0 + h {
        let start = y as usize * stride + x0 as usize;
        pixels.extend_from_slice(&img.as_raw()[start..start + w as usize]);
    }
    GrayImage::from_raw(w, h, pixels).expect("buffer matches dimensions")
}

/// The levels worth searching: full resolution down to the coarsest, skipping
/// fine levels whose whole side range is below `min_side_px`. Without a
/// `full_search`, full resolution is left out and the half-size level hints
/// at where its smallest markers could be.
fn pyramid(img: &GrayImage, min_side_px: f64, full_search: bool) -> Vec<Level> {
    let mut levels = Vec::new();
    let mut scale = 1.0;
    let mut current: Option<GrayImage> = None;
    loop {
        let image_ref = current.as_ref().unwrap_or(img);
        let coarsest = image_ref.width().max(image_ref.height()) <= COARSEST_LEVEL_SIZE
            || image_ref.width().min(image_ref.height()) < 2 * LEVEL_SIDE_MIN as u32;
        // Outlines measure a little short of the true side (rounded corners,
        // pixel steps): take markers slightly below the smallest asked for.
        let smallest = SIDE_SLACK * min_side_px;
        let lo = if scale == 1.0 { smallest.max(4.0) } else { LEVEL_SIDE_MIN.max(smallest / scale) };
        let hi = if coarsest { f64::INFINITY } else { LEVEL_SIDE_MAX };
        let next = if coarsest { None } else { Some(halve(image_ref)) };
        let searched_here = lo < hi && (full_search || scale > 1.0 || coarsest);
        // The half-size level of a large photo also reports the smaller
        // regions that full resolution would have found.
        let hint_min_side = (!full_search && scale == 2.0 && smallest / 2.0 < lo).then_some(smallest / 2.0);
        if searched_here {
            let image = current.take().unwrap_or_else(|| img.clone());
            levels.push(Level { image, scale, side_range: (lo, hi), hint_min_side });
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
    let sw = img.width() as usize;
    let mut out = vec![0u8; (w * h) as usize];
    if w == 0 || h == 0 {
        return GrayImage::from_raw(w, h, out).expect("buffer matches dimensions");
    }
    let halve_row = |(y, row): (usize, &mut [u8])| {
        let r0 = &img.as_raw()[2 * y * sw..2 * y * sw + 2 * w as usize];
        let r1 = &img.as_raw()[(2 * y + 1) * sw..(2 * y + 1) * sw + 2 * w as usize];
        for ((px, a), b) in row.iter_mut().zip(r0.chunks_exact(2)).zip(r1.chunks_exact(2)) {
            let s = u16::from(a[0]) + u16::from(a[1]) + u16::from(b[0]) + u16::from(b[1]);
            *px = ((s + 2) / 4) as u8;
        }
    };
    #[cfg(not(target_arch = "wasm32"))]
    {
        use rayon::prelude::*;
        out.par_chunks_exact_mut(w as usize).enumerate().for_each(halve_row);
    }
    #[cfg(target_arch = "wasm32")]
    out.chunks_exact_mut(w as usize).enumerate().for_each(halve_row);
    GrayImage::from_raw(w, h, out).expect("buffer matches dimensions")
}

/// Convex quadrilaterals in `image` with sides in `side_range` (its own
/// pixels), and the dark regions with sides from `hint_min_side` up to the
/// range, which are too small to outline here.
fn scan(
    image: &GrayImage,
    side_range: (f64, f64),
    hint_min_side: Option<f64>,
    delta: i32,
) -> (Vec<[Point; 4]>, Vec<Component>) {
    let (lo, hi) = side_range;
    let (w, h) = (image.width(), image.height());
    let binary = threshold_dark(image, THRESHOLD_RADIUS, delta);
    let (components, roots) = Components::label(&binary, w, h);
    // A square of side s spans s to s·√2 along each axis, whatever its turn;
    // tilt stretches that by up to about a half.
    let smallest = hint_min_side.unwrap_or(lo);
    let selected = components.select(&roots, |x0, y0, x1, y1| {
        let extent = f64::from((x1 - x0).max(y1 - y0));
        let inside = x0 > 0 && y0 > 0 && x1 < w && y1 < h;
        inside && extent >= 0.8 * smallest && extent <= 1.6 * hi
    });
    // Each region is a quadrilateral here, a hint for full resolution, or neither.
    let classified = crate::parallel::filter_map(&selected, |c| {
        let extent = f64::from(c.width().max(c.height()));
        // Most texture regions fail this cheap test; only the rest are traced.
        if !roughly_quadrilateral(&components, c, extent) {
            return None;
        }
        if extent >= 0.8 * lo
            && let Some(q) = outline_quadrilateral(&components, c, side_range, f64::from(w), f64::from(h))
        {
            return Some(Ok(q));
        }
        // Up to twice the smallest side, a region may still be a square
        // slightly below the range (its extent grows with its turn, by up to
        // √2), or one whose outline is too coarse here to fit.
        let hint = hint_min_side.is_some() && extent < 2.0 * lo && printed_contrast(image, &components, c);
        hint.then(|| Err(c.clone()))
    });
    let (mut quads, mut hints) = (Vec::new(), Vec::new());
    for item in classified {
        match item {
            Ok(q) => quads.push(q),
            Err(c) => hints.push(c),
        }
    }
    (quads, hints)
}

/// The component's outer outline as a quadrilateral, if it is one.
fn outline_quadrilateral(
    components: &Components,
    c: &Component,
    (lo, hi): (f64, f64),
    w: f64,
    h: f64,
) -> Option<[Point; 4]> {
    let (mask, (ox, oy)) = components.mask(c);
    let outline = find_contours::<i32>(&mask).into_iter().find(|o| o.border_type == BorderType::Outer)?;
    // An outline's length in 8-connected steps is within [perimeter/√2, perimeter].
    let length = outline.points.len() as f64;
    if length < 4.0 * lo * 0.7 || length > 4.0 * hi * 1.5 {
        return None;
    }
    let quad = quadrilateral(&outline.points, lo, hi)?;
    let origin = Point::new(f64::from(ox), f64::from(oy));
    let quad = quad.map(|p| p.add(origin));
    let near_edge =
        quad.iter().any(|p| p.x < EDGE_MARGIN || p.y < EDGE_MARGIN || p.x > w - EDGE_MARGIN || p.y > h - EDGE_MARGIN);
    (!near_edge).then_some(quad)
}

/// Whether a small region's outline is close to a convex quadrilateral, with
/// the loose tolerance its few pixels allow: most texture specks are not,
/// and each hint costs a full-resolution search.
fn roughly_quadrilateral(components: &Components, c: &Component, extent: f64) -> bool {
    let (w, h) = (c.width(), c.height());
    // Regions much wider than the threshold window are dark only along their
    // edges (a ring), so their fill says nothing.
    let check_fill = extent <= FILLED_EXTENT_MAX;
    if w.max(h) > 2 * w.min(h) || (check_fill && f64::from(c.area) < 0.3 * f64::from(w * h)) {
        return false;
    }
    // The region's left ends top to bottom, then its right ends bottom to top:
    // the outline of a convex region, without tracing it pixel by pixel.
    let extents = components.row_extents(c);
    let mut outline: Vec<IPoint> = extents.iter().map(|&(y, x0, _)| IPoint::new(x0 as i32, y as i32)).collect();
    outline.extend(extents.iter().rev().map(|&(y, _, x1)| IPoint::new(x1 as i32, y as i32)));
    let tolerance = HINT_POLYGON_TOLERANCE * 2.0 * f64::from(w + h);
    let poly: Vec<Point> = approximate_closed_outline(&outline, tolerance)
        .iter()
        .map(|p| Point::new(f64::from(p.x) + 0.5, f64::from(p.y) + 0.5))
        .collect();
    let hull_area = geometry::signed_area(&poly).abs() + 0.5 * f64::from(w + h);
    // A few pixels per side may round a corner off into a fifth vertex; a
    // region filling well under half its outline is no square.
    (4..=5).contains(&poly.len()) && (!check_fill || f64::from(c.area) >= 0.5 * hull_area)
}

/// Whether a small dark region is as much darker than the brightest pixels
/// just around it as black print is than its white margin: most dark specks
/// of a surface sit in a mid-grey matrix.
fn printed_contrast(image: &GrayImage, components: &Components, c: &Component) -> bool {
    let dark_mean = components.mean_intensity(image, c);
    let (w, h) = (image.width(), image.height());
    let (x0, y0) = (c.x0.saturating_sub(2), c.y0.saturating_sub(2));
    let (x1, y1) = ((c.x1 + 2).min(w), (c.y1 + 2).min(h));
    let on_ring = |x: u32, y: u32| x < c.x0 || x >= c.x1 || y < c.y0 || y >= c.y1;
    let brightest = (y0..y1)
        .flat_map(|y| (x0..x1).map(move |x| (x, y)))
        .filter(|&(x, y)| on_ring(x, y))
        .map(|(x, y)| image.get_pixel(x, y).0[0])
        .max()
        .unwrap_or(0);
    f64::from(brightest) - dark_mean >= HINT_MIN_CONTRAST
}

/// The outline as a convex quadrilateral with sides in range, if it is one.
type IPoint = imageproc::point::Point<i32>;

fn quadrilateral(points: &[IPoint], lo: f64, hi: f64) -> Option<[Point; 4]> {
    let poly = approximate_closed_outline(points, POLYGON_TOLERANCE * points.len() as f64);
    if poly.len() != 4 {
        return None;
    }
    // Contour points are pixel indices; their centres sit at +0.5.
    let mut quad: [Point; 4] =
        std::array::from_fn(|i| Point::new(f64::from(poly[i].x) + 0.5, f64::from(poly[i].y) + 0.5));
    if geometry::signed_area(&quad) < 0.0 {
        quad.reverse();
    }
    if !geometry::is_convex(&quad) {
        return None;
    }
    let sides: [f64; 4] = std::array::from_fn(|i| quad[i].distance(quad[(i + 1) % 4]));
    let (shortest, longest) = sides.iter().fold((f64::MAX, 0.0f64), |(a, b), &s| (a.min(s), b.max(s)));
    let mean = sides.iter().sum::<f64>() / 4.0;
    // The outline runs through the centres of the region's edge pixels, half
    // a pixel inside its true edge: grow the quadrilateral by that.
    let centre = quad.iter().fold(Point::default(), |a, p| a.add(*p)).scale(0.25);
    let grow = (mean + 1.0) / mean;
    let quad = quad.map(|p| centre.add(p.sub(centre).scale(grow)));
    let mean = mean + 1.0;
    // Tilts up to ~60° still leave the shorter side above a third of the longer.
    (mean >= lo && mean < hi && shortest >= longest / 3.0).then_some(quad)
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
        // The square spans 40..64 exactly.
        let xs: Vec<f64> = c.corners.iter().map(|p| p.x).collect();
        let min_x = xs.iter().cloned().fold(f64::MAX, f64::min);
        let max_x = xs.iter().cloned().fold(f64::MIN, f64::max);
        assert!((min_x - 40.0).abs() <= 0.5 && (max_x - 64.0).abs() <= 0.5, "{:?}", c.corners);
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
    fn small_squares_in_large_photos_are_found_through_hints() {
        let mut img = GrayImage::from_pixel(3200, 2000, Luma([210]));
        for y in 1000..1020 {
            for x in 1500..1520 {
                img.put_pixel(x, y, Luma([30]));
            }
        }
        let levels = pyramid(&img, 16.0, false);
        assert!(levels.iter().all(|l| l.scale > 1.0), "full resolution is not searched whole");
        let found = find_candidates(&img, 16.0, 7);
        let c = found.iter().find(|c| c.level == 0).expect("found at full resolution");
        assert!(c.corners.iter().all(|p| (p.x - 1500.0).abs() < 1.0 || (p.x - 1520.0).abs() < 1.0), "{:?}", c.corners);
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
        let levels = pyramid(&img, 100.0, true);
        assert!(levels.iter().all(|l| l.side_range.1 * l.scale >= 100.0));
        assert!(levels.last().unwrap().side_range.1.is_infinite());
    }
}
