//! Where a patch may lie: exclusion polygons grown by a safety margin, and the
//! exact tests of a patch's square against the image bounds and against them.
//!
//! The tests treat every shape as a closed set, so a patch that merely touches
//! an exclusion's outline counts as touching it.

use crate::geometry::{self, Point};

/// The smallest axis-aligned box holding a set of points.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bounds {
    pub min: Point,
    pub max: Point,
}

impl Bounds {
    /// The box of `points`; an empty slice gives an empty (inverted) box that
    /// overlaps nothing.
    pub fn of(points: &[Point]) -> Bounds {
        let mut b = Bounds {
            min: Point::new(f64::INFINITY, f64::INFINITY),
            max: Point::new(f64::NEG_INFINITY, f64::NEG_INFINITY),
        };
        for p in points {
            b.min = Point::new(b.min.x.min(p.x), b.min.y.min(p.y));
            b.max = Point::new(b.max.x.max(p.x), b.max.y.max(p.y));
        }
        b
    }

    /// Whether the two closed boxes share at least one point.
    pub fn overlaps(&self, o: &Bounds) -> bool {
        self.min.x <= o.max.x && o.min.x <= self.max.x && self.min.y <= o.max.y && o.min.y <= self.max.y
    }
}

/// The convex hull of `points` (Andrew's monotone chain), with collinear
/// points dropped. Fewer than three distinct points give those points.
pub fn convex_hull(points: &[Point]) -> Vec<Point> {
    let mut pts: Vec<Point> = points.iter().copied().filter(|p| p.x.is_finite() && p.y.is_finite()).collect();
    pts.sort_by(|a, b| a.x.total_cmp(&b.x).then(a.y.total_cmp(&b.y)));
    pts.dedup();
    if pts.len() < 3 {
        return pts;
    }
    let turn = |o: Point, a: Point, b: Point| a.sub(o).cross(b.sub(o));
    let mut hull: Vec<Point> = Vec::with_capacity(pts.len() * 2);
    for pass in 0..2 {
        let start = hull.len();
        let ordered: Box<dyn Iterator<Item = &Point>> =
            if pass == 0 { Box::new(pts.iter()) } else { Box::new(pts.iter().rev()) };
        for &p in ordered {
            while hull.len() >= start + 2 && turn(hull[hull.len() - 2], hull[hull.len() - 1], p) <= 0.0 {
                hull.pop();
            }
            hull.push(p);
        }
        hull.pop();
    }
    hull
}

/// Directions used to approximate a disc by a polygon when growing shapes.
const GROW_DIRECTIONS: usize = 16;

/// The convex hull of `poly` grown outward by `margin` px: a convex polygon
/// that contains every point within `margin` of `poly`.
///
/// Each vertex is replaced by a regular 16-gon circumscribing the disc of
/// radius `margin` around it, and the hull of all of them is taken. That
/// contains the exact grown region (the hull's Minkowski sum with the disc)
/// and exceeds it by at most 2 % of the margin, without the long spikes that
/// mitred offsets give at sharp corners. It works for any input: a marker's
/// quadrilateral, a concave ROI (grown as its hull, which only excludes more),
/// a crack's polyline or a single point.
pub fn grow_outward(poly: &[Point], margin: f64) -> Vec<Point> {
    let hull = convex_hull(poly);
    if margin <= 0.0 || !margin.is_finite() {
        return hull;
    }
    let step = std::f64::consts::TAU / GROW_DIRECTIONS as f64;
    let radius = margin / (step / 2.0).cos();
    let spread: Vec<Point> = hull
        .iter()
        .flat_map(|&v| {
            (0..GROW_DIRECTIONS).map(move |k| {
                let a = (k as f64 + 0.5) * step;
                v.add(Point::new(a.cos(), a.sin()).scale(radius))
            })
        })
        .collect();
    convex_hull(&spread)
}

/// A marker's outline grown by `margin_sides` times its mean side length:
/// a margin that covers the same share of the printed sheet (quiet zone,
/// paper) however near or far the photo was taken.
pub fn grow_marker(corners: &[Point], margin_sides: f64) -> Vec<Point> {
    let mean_side = if corners.is_empty() { 0.0 } else { geometry::perimeter(corners) / corners.len() as f64 };
    grow_outward(corners, margin_sides * mean_side)
}

/// Whether every point lies in the image `[0, width] × [0, height]`. For a
/// convex shape such as a patch's square, its corners decide.
pub fn inside_image(points: &[Point], width: f64, height: f64) -> bool {
    points.iter().all(|p| p.x >= 0.0 && p.x <= width && p.y >= 0.0 && p.y <= height)
}

/// Whether the closed segments `p0–p1` and `q0–q1` share a point (crossing,
/// touching at an end, or overlapping along a common line).
pub fn segments_touch(p0: Point, p1: Point, q0: Point, q1: Point) -> bool {
    let side = |a: Point, b: Point, c: Point| b.sub(a).cross(c.sub(a));
    let d1 = side(q0, q1, p0);
    let d2 = side(q0, q1, p1);
    let d3 = side(p0, p1, q0);
    let d4 = side(p0, p1, q1);
    if ((d1 > 0.0 && d2 < 0.0) || (d1 < 0.0 && d2 > 0.0)) && ((d3 > 0.0 && d4 < 0.0) || (d3 < 0.0 && d4 > 0.0)) {
        return true;
    }
    let within = |a: Point, b: Point, c: Point| {
        c.x >= a.x.min(b.x) && c.x <= a.x.max(b.x) && c.y >= a.y.min(b.y) && c.y <= a.y.max(b.y)
    };
    (d1 == 0.0 && within(q0, q1, p0))
        || (d2 == 0.0 && within(q0, q1, p1))
        || (d3 == 0.0 && within(p0, p1, q0))
        || (d4 == 0.0 && within(p0, p1, q1))
}

/// Whether two closed polygons (convex or not) share any point: some pair of
/// edges touches, or one lies wholly inside the other.
pub fn polygons_touch(a: &[Point], b: &[Point]) -> bool {
    if a.is_empty() || b.is_empty() || !Bounds::of(a).overlaps(&Bounds::of(b)) {
        return false;
    }
    let edges = |p: &[Point]| {
        let n = p.len();
        (0..n).map(move |i| (p[i], p[(i + 1) % n])).collect::<Vec<_>>()
    };
    let (ea, eb) = (edges(a), edges(b));
    if ea.iter().any(|&(p0, p1)| eb.iter().any(|&(q0, q1)| segments_touch(p0, p1, q0, q1))) {
        return true;
    }
    geometry::contains(b, a[0]) || geometry::contains(a, b[0])
}

/// Distance from `p` to the closed segment `a–b`.
pub fn distance_to_segment(p: Point, a: Point, b: Point) -> f64 {
    let d = b.sub(a);
    let len2 = d.dot(d);
    let t = if len2 > 0.0 { (p.sub(a).dot(d) / len2).clamp(0.0, 1.0) } else { 0.0 };
    p.distance(a.add(d.scale(t)))
}

/// Distance from `p` to the closed polygon `poly`: 0 inside it, else the
/// distance to its outline.
pub fn distance_to_polygon(poly: &[Point], p: Point) -> f64 {
    let n = poly.len();
    if n == 0 {
        return f64::INFINITY;
    }
    if n >= 3 && geometry::contains(poly, p) {
        return 0.0;
    }
    (0..n).map(|i| distance_to_segment(p, poly[i], poly[(i + 1) % n])).fold(f64::INFINITY, f64::min)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn square(x: f64, y: f64, s: f64) -> Vec<Point> {
        vec![Point::new(x, y), Point::new(x + s, y), Point::new(x + s, y + s), Point::new(x, y + s)]
    }

    #[test]
    fn hull_drops_inner_and_collinear_points() {
        let mut pts = square(0.0, 0.0, 2.0);
        pts.extend([Point::new(1.0, 1.0), Point::new(1.0, 0.0), Point::new(0.0, 0.0)]);
        let hull = convex_hull(&pts);
        assert_eq!(hull.len(), 4);
        assert!((geometry::signed_area(&hull).abs() - 4.0).abs() < 1e-12);
    }

    #[test]
    fn grown_polygon_holds_every_point_within_the_margin_and_little_more() {
        let marker =
            vec![Point::new(100.0, 100.0), Point::new(200.0, 110.0), Point::new(190.0, 210.0), Point::new(95.0, 200.0)];
        let margin = 25.0;
        let grown = grow_outward(&marker, margin);
        assert!(geometry::is_convex(&grown));
        for i in 0..720 {
            let a = i as f64 * std::f64::consts::TAU / 720.0;
            let dir = Point::new(a.cos(), a.sin());
            for v in &marker {
                // Points just inside the margin around each vertex are held...
                assert!(geometry::contains(&grown, v.add(dir.scale(margin * 0.999))));
            }
            // ...and points well beyond it, from the centre outward, are not.
            let far = Point::new(147.0, 155.0).add(dir.scale(200.0));
            assert!(!geometry::contains(&grown, far));
        }
        for v in &grown {
            let d = distance_to_polygon(&marker, *v);
            assert!(d >= margin - 1e-9 && d <= margin * 1.021, "vertex at {d}");
        }
    }

    #[test]
    fn a_marker_grows_by_a_share_of_its_side() {
        let grown = grow_marker(&square(0.0, 0.0, 100.0), 0.5);
        assert!(geometry::contains(&grown, Point::new(-49.0, 50.0)));
        assert!(!geometry::contains(&grown, Point::new(-52.0, 50.0)));
    }

    #[test]
    fn a_point_or_a_segment_grows_into_a_polygon() {
        let dot = grow_outward(&[Point::new(5.0, 5.0)], 2.0);
        assert!(geometry::contains(&dot, Point::new(6.9, 5.0)));
        let line = grow_outward(&[Point::new(0.0, 0.0), Point::new(10.0, 0.0)], 1.0);
        assert!(geometry::contains(&line, Point::new(5.0, 0.99)));
        assert!(!geometry::contains(&line, Point::new(5.0, 1.1)));
    }

    #[test]
    fn segments_cross_touch_and_miss() {
        let p = |x, y| Point::new(x, y);
        assert!(segments_touch(p(0.0, 0.0), p(2.0, 2.0), p(0.0, 2.0), p(2.0, 0.0)));
        assert!(segments_touch(p(0.0, 0.0), p(1.0, 1.0), p(1.0, 1.0), p(3.0, 0.0)), "shared end");
        assert!(segments_touch(p(0.0, 0.0), p(2.0, 0.0), p(1.0, 0.0), p(3.0, 0.0)), "collinear overlap");
        assert!(!segments_touch(p(0.0, 0.0), p(1.0, 0.0), p(2.0, 0.0), p(3.0, 0.0)), "collinear apart");
        assert!(!segments_touch(p(0.0, 0.0), p(1.0, 1.0), p(0.0, 1.0), p(0.4, 0.6)));
    }

    #[test]
    fn polygons_touch_by_edges_by_containment_and_not_when_apart() {
        let big = square(0.0, 0.0, 10.0);
        assert!(polygons_touch(&big, &square(8.0, 8.0, 5.0)), "overlapping corners");
        assert!(polygons_touch(&big, &square(3.0, 3.0, 2.0)), "inside");
        assert!(polygons_touch(&square(3.0, 3.0, 2.0), &big), "around");
        assert!(polygons_touch(&big, &square(10.0, 2.0, 3.0)), "sharing an edge");
        assert!(!polygons_touch(&big, &square(10.5, 2.0, 3.0)));
        // A concave L-shape whose notch holds a small square without touching it.
        let l_shape = vec![
            Point::new(0.0, 0.0),
            Point::new(10.0, 0.0),
            Point::new(10.0, 4.0),
            Point::new(4.0, 4.0),
            Point::new(4.0, 10.0),
            Point::new(0.0, 10.0),
        ];
        assert!(!polygons_touch(&l_shape, &square(6.0, 6.0, 3.0)));
        assert!(polygons_touch(&l_shape, &square(3.0, 6.0, 3.0)));
    }

    #[test]
    fn distances_to_polygons() {
        let sq = square(0.0, 0.0, 10.0);
        assert_eq!(distance_to_polygon(&sq, Point::new(5.0, 5.0)), 0.0);
        assert!((distance_to_polygon(&sq, Point::new(13.0, 14.0)) - 5.0).abs() < 1e-12);
        assert!((distance_to_polygon(&sq, Point::new(5.0, -2.0)) - 2.0).abs() < 1e-12);
    }
}
