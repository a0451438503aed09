//! The shapes an inspector draws on a photo, in image pixels, and their size
//! in pixels, refusing shapes that have no meaningful size.

use std::fmt;

use serde::{Deserialize, Serialize};

use super::MeasureError;
use crate::geometry::{self, Point};

/// A region of interest on the photo, in image pixels (x right, y down).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Roi {
    /// A straight distance between two points.
    Line { a: Point, b: Point },
    /// An open path, e.g. along a crack; its length is the sum of its segments.
    Polyline { points: Vec<Point> },
    /// A closed outline, e.g. around a spall: area and perimeter.
    Polygon { points: Vec<Point> },
    /// A rectangle, axis-aligned in the image, given by two opposite corners.
    Rect { a: Point, b: Point },
    /// Two points across a crack: its width, which is graded.
    Width { a: Point, b: Point },
}

/// Which kind of [`Roi`] a measurement came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RoiKind {
    Line,
    Polyline,
    Polygon,
    Rect,
    Width,
}

impl RoiKind {
    /// The machine name, as in JSON and the results table's `kind` column.
    pub fn key(self) -> &'static str {
        match self {
            RoiKind::Line => "line",
            RoiKind::Polyline => "polyline",
            RoiKind::Polygon => "polygon",
            RoiKind::Rect => "rect",
            RoiKind::Width => "width",
        }
    }

    /// The name an inspector reads in messages.
    pub fn name(self) -> &'static str {
        match self {
            RoiKind::Line => "line",
            RoiKind::Polyline => "polyline",
            RoiKind::Polygon => "polygon",
            RoiKind::Rect => "rectangle",
            RoiKind::Width => "width gauge",
        }
    }
}

impl fmt::Display for RoiKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// An ROI's size in image pixels.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) enum PixelSize {
    /// A length in px.
    Length(f64),
    /// An area in px² and the outline's length in px.
    Area { area: f64, perimeter: f64 },
}

impl Roi {
    /// Where the ROI lies, for the scale there on a tilted photo: the mean
    /// of its points (a rectangle's centre).
    pub fn centre(&self) -> Point {
        let mean = crate::geometry::mean_point;
        match self {
            Roi::Line { a, b } | Roi::Rect { a, b } | Roi::Width { a, b } => mean(&[*a, *b]),
            Roi::Polyline { points } | Roi::Polygon { points } => mean(points),
        }
    }

    pub fn kind(&self) -> RoiKind {
        match self {
            Roi::Line { .. } => RoiKind::Line,
            Roi::Polyline { .. } => RoiKind::Polyline,
            Roi::Polygon { .. } => RoiKind::Polygon,
            Roi::Rect { .. } => RoiKind::Rect,
            Roi::Width { .. } => RoiKind::Width,
        }
    }

    /// The size of the ROI carried onto a plane by `to_plane` (a rectangle
    /// as its four corners), in the plane's units, or why it has none.
    pub(super) fn size_through(&self, to_plane: impl Fn(Point) -> Point) -> Result<PixelSize, MeasureError> {
        let map = |points: &[Point]| points.iter().map(|&p| to_plane(p)).collect::<Vec<_>>();
        let carried = match self {
            Roi::Line { a, b } => Roi::Line { a: to_plane(*a), b: to_plane(*b) },
            Roi::Width { a, b } => Roi::Width { a: to_plane(*a), b: to_plane(*b) },
            Roi::Polyline { points } => Roi::Polyline { points: map(points) },
            Roi::Polygon { points } => Roi::Polygon { points: map(points) },
            Roi::Rect { a, b } => Roi::Polygon { points: map(&[*a, Point::new(b.x, a.y), *b, Point::new(a.x, b.y)]) },
        };
        carried.pixel_size()
    }

    /// The size in pixels, or why this shape has none worth reporting.
    pub(super) fn pixel_size(&self) -> Result<PixelSize, MeasureError> {
        let kind = self.kind();
        match self {
            Roi::Line { a, b } | Roi::Width { a, b } => two_point_length(kind, *a, *b).map(PixelSize::Length),
            Roi::Polyline { points } => polyline_length(points).map(PixelSize::Length),
            Roi::Polygon { points } => polygon_size(points),
            Roi::Rect { a, b } => rect_size(*a, *b),
        }
    }
}

fn check_finite(kind: RoiKind, points: &[Point]) -> Result<(), MeasureError> {
    match points.iter().position(|p| !(p.x.is_finite() && p.y.is_finite())) {
        Some(i) => Err(MeasureError::NotFinite { kind, point: i + 1, x: points[i].x, y: points[i].y }),
        None => Ok(()),
    }
}

fn two_point_length(kind: RoiKind, a: Point, b: Point) -> Result<f64, MeasureError> {
    check_finite(kind, &[a, b])?;
    let length = a.distance(b);
    if length == 0.0 {
        return Err(MeasureError::ZeroLength { kind });
    }
    Ok(length)
}

/// The points with consecutive repeats dropped, each with its 0-based index
/// in the input: a double click or a tap that lands twice adds a point the
/// user never meant, and it must not count as a vertex.
fn distinct_run(points: &[Point]) -> Vec<(usize, Point)> {
    let mut kept: Vec<(usize, Point)> = Vec::with_capacity(points.len());
    for (i, &p) in points.iter().enumerate() {
        if kept.last().is_none_or(|&(_, q)| q != p) {
            kept.push((i, p));
        }
    }
    kept
}

fn polyline_length(points: &[Point]) -> Result<f64, MeasureError> {
    let kind = RoiKind::Polyline;
    check_finite(kind, points)?;
    let run = distinct_run(points);
    if run.len() < 2 {
        return Err(MeasureError::TooFewPoints { kind, got: run.len(), need: 2 });
    }
    Ok(run.windows(2).map(|w| w[0].1.distance(w[1].1)).sum())
}

fn rect_size(a: Point, b: Point) -> Result<PixelSize, MeasureError> {
    let kind = RoiKind::Rect;
    check_finite(kind, &[a, b])?;
    let (w, h) = ((b.x - a.x).abs(), (b.y - a.y).abs());
    if w == 0.0 || h == 0.0 {
        return Err(MeasureError::ZeroArea { kind, reason: "its corners share a row or a column of the image" });
    }
    Ok(PixelSize::Area { area: w * h, perimeter: 2.0 * (w + h) })
}

/// Area (shoelace) and perimeter of a simple polygon. A closing point equal
/// to the first is the same vertex, not a new one.
fn polygon_size(points: &[Point]) -> Result<PixelSize, MeasureError> {
    let kind = RoiKind::Polygon;
    check_finite(kind, points)?;
    let mut run = distinct_run(points);
    if run.len() > 1 && run.first().map(|v| v.1) == run.last().map(|v| v.1) {
        run.pop();
    }
    if run.len() < 3 {
        return Err(MeasureError::TooFewPoints { kind, got: run.len(), need: 3 });
    }
    let vertices: Vec<Point> = run.iter().map(|v| v.1).collect();
    if is_flat(&vertices) {
        return Err(MeasureError::ZeroArea { kind, reason: "its points lie on one line" });
    }
    if let Some((e, f)) = first_crossing(&vertices) {
        let n = run.len();
        let number = |i: usize| run[i % n].0 + 1;
        return Err(MeasureError::SelfIntersecting {
            kind,
            edge: (number(e), number(e + 1)),
            other: (number(f), number(f + 1)),
        });
    }
    Ok(PixelSize::Area { area: geometry::signed_area(&vertices).abs(), perimeter: geometry::perimeter(&vertices) })
}

/// Whether every point lies on the line through the first point and the
/// point farthest from it (to a relative 1e-9, far below a pixel).
fn is_flat(points: &[Point]) -> bool {
    let p0 = points[0];
    let far = points.iter().copied().max_by(|a, b| a.distance(p0).total_cmp(&b.distance(p0))).unwrap_or(p0);
    let dir = far.sub(p0);
    let span = dir.norm();
    span == 0.0 || points.iter().all(|p| (dir.cross(p.sub(p0)) / span).abs() <= 1e-9 * span)
}

/// The first pair of edges (edge `i` runs from vertex `i` to `i + 1`) that
/// meet anywhere but at the vertex two neighbouring edges share. The
/// shoelace area of such an outline counts some parts twice or with the
/// wrong sign, so it is refused rather than measured. O(n²): hand-drawn
/// outlines have tens of vertices.
fn first_crossing(poly: &[Point]) -> Option<(usize, usize)> {
    let n = poly.len();
    let edge = |i: usize| (poly[i], poly[(i + 1) % n]);
    for i in 0..n {
        for j in i + 1..n {
            let ((p1, p2), (q1, q2)) = (edge(i), edge(j));
            let meet = if j == i + 1 {
                folds_back(p1, p2, q2)
            } else if i == 0 && j == n - 1 {
                folds_back(p2, p1, q1)
            } else {
                segments_meet(p1, p2, q1, q2)
            };
            if meet {
                return Some((i, j));
            }
        }
    }
    None
}

/// Whether the two edges leaving the shared vertex `s` towards `a` and `c`
/// overlap: they point the same way along one line.
fn folds_back(a: Point, s: Point, c: Point) -> bool {
    let (u, v) = (a.sub(s), c.sub(s));
    u.cross(v).abs() <= 1e-12 * u.norm() * v.norm() && u.dot(v) > 0.0
}

/// Which side of the line `a → b` the point `c` lies on (0 on it).
fn orientation(a: Point, b: Point, c: Point) -> f64 {
    b.sub(a).cross(c.sub(a))
}

/// Whether `c`, known to be on the line through `a` and `b`, lies within the segment.
fn within(a: Point, b: Point, c: Point) -> bool {
    c.x >= a.x.min(b.x) && c.x <= a.x.max(b.x) && c.y >= a.y.min(b.y) && c.y <= a.y.max(b.y)
}

/// Whether the closed segments `p1–p2` and `q1–q2` have any point in common.
fn segments_meet(p1: Point, p2: Point, q1: Point, q2: Point) -> bool {
    let (d1, d2) = (orientation(q1, q2, p1), orientation(q1, q2, p2));
    let (d3, d4) = (orientation(p1, p2, q1), orientation(p1, p2, q2));
    let opposite = |s: f64, t: f64| (s > 0.0 && t < 0.0) || (s < 0.0 && t > 0.0);
    (opposite(d1, d2) && opposite(d3, d4))
        || (d1 == 0.0 && within(q1, q2, p1))
        || (d2 == 0.0 && within(q1, q2, p2))
        || (d3 == 0.0 && within(p1, p2, q1))
        || (d4 == 0.0 && within(p1, p2, q2))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pts(c: &[(f64, f64)]) -> Vec<Point> {
        c.iter().map(|&(x, y)| Point::new(x, y)).collect()
    }

    fn polygon(c: &[(f64, f64)]) -> Result<PixelSize, MeasureError> {
        Roi::Polygon { points: pts(c) }.pixel_size()
    }

    #[test]
    fn polyline_length_sums_its_segments_and_ignores_repeats() {
        let roi = Roi::Polyline { points: pts(&[(0.0, 0.0), (3.0, 4.0), (3.0, 4.0), (3.0, 10.0)]) };
        assert_eq!(roi.pixel_size().unwrap(), PixelSize::Length(11.0));
    }

    #[test]
    fn polygon_area_is_independent_of_winding_and_closing_point() {
        let cw = polygon(&[(0.0, 0.0), (4.0, 0.0), (4.0, 3.0), (0.0, 3.0)]).unwrap();
        let ccw = polygon(&[(0.0, 0.0), (0.0, 3.0), (4.0, 3.0), (4.0, 0.0), (0.0, 0.0)]).unwrap();
        assert_eq!(cw, PixelSize::Area { area: 12.0, perimeter: 14.0 });
        assert_eq!(ccw, cw);
    }

    #[test]
    fn concave_polygon_is_measured() {
        // An L of three unit squares.
        let l = polygon(&[(0.0, 0.0), (2.0, 0.0), (2.0, 1.0), (1.0, 1.0), (1.0, 2.0), (0.0, 2.0)]).unwrap();
        assert_eq!(l, PixelSize::Area { area: 3.0, perimeter: 8.0 });
    }

    #[test]
    fn bow_tie_is_self_intersecting_with_its_edges_named() {
        let err = polygon(&[(0.0, 0.0), (2.0, 2.0), (2.0, 0.0), (0.0, 2.0)]).unwrap_err();
        assert_eq!(err, MeasureError::SelfIntersecting { kind: RoiKind::Polygon, edge: (1, 2), other: (3, 4) });
        assert_eq!(
            err.to_string(),
            "polygon: its outline crosses itself (the edge from point 1 to 2 meets the edge from point 3 to 4); \
             redraw it without crossings"
        );
    }

    #[test]
    fn touching_and_doubling_back_count_as_self_intersection() {
        // Vertex 5 lies on the edge from 1 to 2.
        let touch = polygon(&[(0.0, 0.0), (4.0, 0.0), (4.0, 4.0), (2.0, 1.0), (2.0, 0.0), (0.0, 4.0)]);
        assert!(matches!(touch, Err(MeasureError::SelfIntersecting { .. })), "{touch:?}");
        // A spike: the outline runs out to (6, 0) and straight back.
        let spike = polygon(&[(0.0, 0.0), (4.0, 0.0), (6.0, 0.0), (3.0, 0.0), (3.0, 3.0)]);
        assert!(matches!(spike, Err(MeasureError::SelfIntersecting { .. })), "{spike:?}");
    }

    #[test]
    fn degenerate_polygons_say_why() {
        assert_eq!(
            polygon(&[(0.0, 0.0), (1.0, 1.0), (1.0, 1.0), (0.0, 0.0)]).unwrap_err(),
            MeasureError::TooFewPoints { kind: RoiKind::Polygon, got: 2, need: 3 }
        );
        let flat = polygon(&[(0.0, 0.0), (1.0, 1.0), (3.0, 3.0)]).unwrap_err();
        assert_eq!(flat.to_string(), "polygon: its points lie on one line, so it encloses no area");
    }

    #[test]
    fn point_numbers_in_errors_refer_to_the_points_as_drawn() {
        // The repeated second point is dropped, yet the crossing edges are
        // still named by the user's own point numbers.
        let err = polygon(&[(0.0, 0.0), (2.0, 2.0), (2.0, 2.0), (2.0, 0.0), (0.0, 2.0)]).unwrap_err();
        assert_eq!(err, MeasureError::SelfIntersecting { kind: RoiKind::Polygon, edge: (1, 2), other: (4, 5) });
    }

    #[test]
    fn non_finite_points_are_named() {
        let roi = Roi::Polyline { points: pts(&[(0.0, 0.0), (f64::NAN, 1.0)]) };
        let err = roi.pixel_size().unwrap_err();
        assert!(matches!(err, MeasureError::NotFinite { kind: RoiKind::Polyline, point: 2, .. }));
        assert_eq!(err.to_string(), "polyline: point 2 is not a finite position (NaN, 1)");
    }

    #[test]
    fn roi_json_is_tagged_by_kind() {
        let roi = Roi::Width { a: Point::new(1.0, 2.0), b: Point::new(3.0, 4.0) };
        let json = serde_json::to_string(&roi).unwrap();
        assert_eq!(json, r#"{"kind":"width","a":{"x":1.0,"y":2.0},"b":{"x":3.0,"y":4.0}}"#);
        assert_eq!(serde_json::from_str::<Roi>(&json).unwrap(), roi);
        for kind in [RoiKind::Line, RoiKind::Polyline, RoiKind::Polygon, RoiKind::Rect, RoiKind::Width] {
            assert_eq!(serde_json::to_string(&kind).unwrap(), format!("\"{}\"", kind.key()));
        }
    }
}
