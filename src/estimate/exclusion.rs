//! Where background patches must not go: the ROIs, whose content is the
//! defect rather than the surface's texture, and the markers, whose print
//! would tell the network a scale of its own.
//!
//! Each becomes one convex polygon, grown outward so that a patch touching
//! none of them keeps its margin. Concave outlines are grown as their hull,
//! which only excludes more.

use crate::geometry::Point;
use crate::marker::Detection;
use crate::measure::Roi;
use crate::patches::{grow_marker, grow_outward};

/// The outline points an ROI covers: its two ends for lines and width
/// gauges, its vertices for polylines and polygons, the four corners of a
/// rectangle.
fn roi_points(roi: &Roi) -> Vec<Point> {
    match roi {
        Roi::Line { a, b } | Roi::Width { a, b } => vec![*a, *b],
        Roi::Polyline { points } | Roi::Polygon { points } => points.clone(),
        Roi::Rect { a, b } => vec![*a, Point::new(b.x, a.y), *b, Point::new(a.x, b.y)],
    }
}

/// The region within `margin_px` of an ROI, as a convex polygon (empty for
/// an ROI without points).
pub fn roi_exclusion(roi: &Roi, margin_px: f64) -> Vec<Point> {
    grow_outward(&roi_points(roi), margin_px)
}

/// A detected marker grown by `margin` times its mean side.
pub fn marker_exclusion(marker: &Detection, margin: f64) -> Vec<Point> {
    grow_marker(&marker.corners, margin)
}

/// Every region a patch must keep clear of, ROIs first, empty ones left out.
pub fn exclusions(rois: &[Roi], markers: &[Detection], roi_margin_px: f64, marker_margin: f64) -> Vec<Vec<Point>> {
    let from_rois = rois.iter().map(|r| roi_exclusion(r, roi_margin_px));
    let from_markers = markers.iter().map(|m| marker_exclusion(m, marker_margin));
    from_rois.chain(from_markers).filter(|p| !p.is_empty()).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry;

    #[test]
    fn a_line_is_excluded_with_its_margin_on_every_side() {
        let line = Roi::Line { a: Point::new(100.0, 100.0), b: Point::new(300.0, 100.0) };
        let zone = roi_exclusion(&line, 20.0);
        for inside in [Point::new(200.0, 119.0), Point::new(81.0, 100.0), Point::new(300.0, 81.0)] {
            assert!(geometry::contains(&zone, inside), "{inside:?}");
        }
        for outside in [Point::new(200.0, 125.0), Point::new(75.0, 100.0)] {
            assert!(!geometry::contains(&zone, outside), "{outside:?}");
        }
    }

    #[test]
    fn a_rectangle_is_excluded_whole() {
        let rect = Roi::Rect { a: Point::new(400.0, 300.0), b: Point::new(100.0, 100.0) };
        let zone = roi_exclusion(&rect, 0.0);
        assert!(geometry::contains(&zone, Point::new(250.0, 200.0)));
        assert!((geometry::signed_area(&zone).abs() - 300.0 * 200.0).abs() < 1e-6);
    }

    #[test]
    fn a_marker_margin_scales_with_its_side() {
        let corners = [Point::new(0.0, 0.0), Point::new(100.0, 0.0), Point::new(100.0, 100.0), Point::new(0.0, 100.0)];
        let m = Detection { id: 3, dictionary: "4X4_50", corners, quality: 1.0, corrected_bits: 0 };
        let zone = marker_exclusion(&m, 0.5);
        assert!(geometry::contains(&zone, Point::new(-49.0, 50.0)));
        assert!(!geometry::contains(&zone, Point::new(-52.0, 50.0)));
    }

    #[test]
    fn empty_rois_are_left_out() {
        let rois = [Roi::Polyline { points: vec![] }, Roi::Width { a: Point::new(5.0, 5.0), b: Point::new(9.0, 5.0) }];
        assert_eq!(exclusions(&rois, &[], 10.0, 0.5).len(), 1);
    }
}
