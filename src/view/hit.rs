//! Which shape, or which of its vertices, a click on the photo means, and
//! the shape with one vertex moved. Everything here is in photo pixels; the
//! caller turns its tolerance from screen pixels into photo pixels (see
//! [`super::Viewport::photo_length`]), so a shape is as easy to hit at any
//! zoom.

use crate::geometry::{Point, contains};
use crate::measure::Roi;

/// What can be selected on the photo: an ROI, by its index, or the
/// reference line.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Target {
    Roi(usize),
    Reference,
}

/// The points a user sees and can drag: a rectangle's four corners, the
/// other shapes' own points.
pub fn vertices(roi: &Roi) -> Vec<Point> {
    match roi {
        Roi::Line { a, b } | Roi::Width { a, b } => vec![*a, *b],
        Roi::Polyline { points } | Roi::Polygon { points } => points.clone(),
        Roi::Rect { a, b } => vec![*a, Point::new(b.x, a.y), *b, Point::new(a.x, b.y)],
    }
}

/// `roi` with its vertex `i` (as [`vertices`] numbers them) at `to`. A
/// rectangle's corner drags the two sides that meet there; the opposite
/// corner stays.
pub fn with_vertex(roi: &Roi, i: usize, to: Point) -> Roi {
    let mut roi = roi.clone();
    match &mut roi {
        Roi::Line { a, b } | Roi::Width { a, b } => match i {
            0 => *a = to,
            1 => *b = to,
            _ => {}
        },
        Roi::Polyline { points } | Roi::Polygon { points } => {
            if let Some(p) = points.get_mut(i) {
                *p = to;
            }
        }
        Roi::Rect { a, b } => match i {
            0 => *a = to,
            1 => (b.x, a.y) = (to.x, to.y),
            2 => *b = to,
            3 => (a.x, b.y) = (to.x, to.y),
            _ => {}
        },
    }
    roi
}

/// The index of the point of `points` nearest to `p`, if within `tolerance`.
pub fn nearest_vertex(points: &[Point], p: Point, tolerance: f64) -> Option<usize> {
    points
        .iter()
        .enumerate()
        .map(|(i, q)| (i, q.distance(p)))
        .filter(|&(_, d)| d <= tolerance)
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .map(|(i, _)| i)
}

/// Distance from `p` to the segment from `a` to `b`.
pub fn distance_to_segment(p: Point, a: Point, b: Point) -> f64 {
    let ab = b.sub(a);
    let len2 = ab.dot(ab);
    let t = if len2 > 0.0 { (p.sub(a).dot(ab) / len2).clamp(0.0, 1.0) } else { 0.0 };
    p.distance(a.add(ab.scale(t)))
}

/// Distance from `p` to the drawn outline of `roi` (its segments, closed
/// for areas).
pub fn distance_to_outline(roi: &Roi, p: Point) -> f64 {
    let points = vertices(roi);
    let closed = matches!(roi, Roi::Polygon { .. } | Roi::Rect { .. });
    let mut d = points.first().map_or(f64::INFINITY, |q| q.distance(p));
    for w in points.windows(2) {
        d = d.min(distance_to_segment(p, w[0], w[1]));
    }
    if closed && points.len() > 2 {
        d = d.min(distance_to_segment(p, points[points.len() - 1], points[0]));
    }
    d
}

/// The shape a click at `p` selects: the one whose outline is nearest
/// within `tolerance`; failing that, an area the click is inside (the
/// smallest, so a spall inside a larger area can still be picked). Among
/// equals the later one wins, as it is drawn on top.
pub fn pick(rois: &[Roi], reference: Option<(Point, Point)>, p: Point, tolerance: f64) -> Option<Target> {
    let mut best: Option<(Target, f64)> = None;
    let mut consider = |t: Target, d: f64| {
        if d <= tolerance && best.is_none_or(|(_, bd)| d <= bd) {
            best = Some((t, d));
        }
    };
    for (i, roi) in rois.iter().enumerate() {
        consider(Target::Roi(i), distance_to_outline(roi, p));
    }
    if let Some((a, b)) = reference {
        consider(Target::Reference, distance_to_segment(p, a, b));
    }
    if best.is_some() {
        return best.map(|(t, _)| t);
    }
    rois.iter()
        .enumerate()
        .filter(|(_, roi)| matches!(roi, Roi::Polygon { .. } | Roi::Rect { .. }))
        .filter(|(_, roi)| contains(&vertices(roi), p))
        .map(|(i, roi)| (i, crate::geometry::signed_area(&vertices(roi)).abs()))
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .map(|(i, _)| Target::Roi(i))
}

/// The vertices of `target`, if it exists.
pub fn target_vertices(rois: &[Roi], reference: Option<(Point, Point)>, target: Target) -> Option<Vec<Point>> {
    match target {
        Target::Roi(i) => rois.get(i).map(vertices),
        Target::Reference => reference.map(|(a, b)| vec![a, b]),
    }
}

/// The vertex of `target` under a click at `p`, if any: what a drag moves.
pub fn grab(
    rois: &[Roi],
    reference: Option<(Point, Point)>,
    target: Target,
    p: Point,
    tolerance: f64,
) -> Option<usize> {
    nearest_vertex(&target_vertices(rois, reference, target)?, p, tolerance)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn p(x: f64, y: f64) -> Point {
        Point::new(x, y)
    }

    fn shapes() -> Vec<Roi> {
        vec![
            Roi::Line { a: p(0.0, 0.0), b: p(100.0, 0.0) },
            Roi::Polygon { points: vec![p(200.0, 200.0), p(400.0, 200.0), p(400.0, 400.0), p(200.0, 400.0)] },
            Roi::Rect { a: p(250.0, 250.0), b: p(300.0, 300.0) },
        ]
    }

    #[test]
    fn segments_measure_the_distance_to_their_nearest_point() {
        assert_eq!(distance_to_segment(p(50.0, 3.0), p(0.0, 0.0), p(100.0, 0.0)), 3.0);
        assert_eq!(distance_to_segment(p(103.0, 4.0), p(0.0, 0.0), p(100.0, 0.0)), 5.0);
        assert_eq!(distance_to_segment(p(3.0, 4.0), p(0.0, 0.0), p(0.0, 0.0)), 5.0);
        // A polygon's closing side counts.
        let square = &shapes()[1];
        assert_eq!(distance_to_outline(square, p(198.0, 300.0)), 2.0);
    }

    #[test]
    fn a_click_picks_the_nearest_outline_within_the_tolerance() {
        let rois = shapes();
        assert_eq!(pick(&rois, None, p(50.0, 4.0), 5.0), Some(Target::Roi(0)));
        assert_eq!(pick(&rois, None, p(50.0, 6.0), 5.0), None, "beyond the tolerance");
        // Inside the big polygon, away from the outlines: the polygon.
        assert_eq!(pick(&rois, None, p(350.0, 350.0), 5.0), Some(Target::Roi(1)));
        // Inside both areas: the smaller, the rectangle.
        assert_eq!(pick(&rois, None, p(275.0, 275.0), 5.0), Some(Target::Roi(2)));
        // An outline near the click beats an area around it.
        assert_eq!(pick(&rois, None, p(203.0, 300.0), 5.0), Some(Target::Roi(1)));
        // The reference line is a target too.
        let reference = Some((p(0.0, 50.0), p(100.0, 50.0)));
        assert_eq!(pick(&rois, reference, p(60.0, 48.0), 5.0), Some(Target::Reference));
        assert_eq!(pick(&rois, reference, p(60.0, 2.0), 5.0), Some(Target::Roi(0)));
    }

    #[test]
    fn the_vertex_under_the_click_is_grabbed() {
        let rois = shapes();
        assert_eq!(grab(&rois, None, Target::Roi(1), p(398.0, 203.0), 5.0), Some(1));
        assert_eq!(grab(&rois, None, Target::Roi(1), p(300.0, 203.0), 5.0), None, "an edge is no vertex");
        // The rectangle's corners that are not stored points count.
        assert_eq!(grab(&rois, None, Target::Roi(2), p(301.0, 249.0), 5.0), Some(1));
        assert_eq!(grab(&rois, None, Target::Roi(7), p(0.0, 0.0), 5.0), None, "no such ROI");
        let reference = Some((p(0.0, 50.0), p(100.0, 50.0)));
        assert_eq!(grab(&rois, reference, Target::Reference, p(99.0, 51.0), 5.0), Some(1));
        // Two vertices within reach: the nearer.
        assert_eq!(nearest_vertex(&[p(0.0, 0.0), p(4.0, 0.0)], p(3.0, 0.0), 5.0), Some(1));
    }

    #[test]
    fn moving_a_vertex_moves_only_that_vertex() {
        let line = Roi::Line { a: p(0.0, 0.0), b: p(100.0, 0.0) };
        assert_eq!(with_vertex(&line, 1, p(30.0, 40.0)), Roi::Line { a: p(0.0, 0.0), b: p(30.0, 40.0) });
        assert_eq!(with_vertex(&line, 5, p(30.0, 40.0)), line, "no such vertex: unchanged");
        let rect = Roi::Rect { a: p(0.0, 0.0), b: p(10.0, 10.0) };
        // The top-right corner: the right side and the top move.
        assert_eq!(with_vertex(&rect, 1, p(12.0, -3.0)), Roi::Rect { a: p(0.0, -3.0), b: p(12.0, 10.0) });
        assert_eq!(with_vertex(&rect, 3, p(-1.0, 11.0)), Roi::Rect { a: p(-1.0, 0.0), b: p(10.0, 11.0) });
        let path = Roi::Polyline { points: vec![p(0.0, 0.0), p(1.0, 1.0), p(2.0, 0.0)] };
        assert_eq!(vertices(&with_vertex(&path, 1, p(1.0, 5.0)))[1], p(1.0, 5.0));
    }
}
