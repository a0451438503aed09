//! The photo's scale from a marker of known printed size: one figure for
//! the photo, and the scale of the marker's plane at any pixel.

use crate::geometry::{Homography, Point};
use serde::Serialize;

/// Opposite sides differing by more than this mean a tilt far beyond what the
/// method allows (the surface should face the camera within ~25°).
pub const MAX_OPPOSITE_SIDE_RATIO: f64 = 1.3;
/// Detections below this quality read their cells too close to the threshold.
pub const MIN_QUALITY: f64 = 0.3;

/// Scale read off one detected marker.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct MarkerScale {
    /// Pixels per millimetre: the mean of the four side lengths in px divided
    /// by the printed side in mm (the same as averaging the eight
    /// corner-to-neighbour distances, as the method's authors do).
    pub px_per_mm: f64,
    /// The longer over the shorter side, taken for whichever pair of opposite
    /// sides differs more: 1 when the camera faces the surface squarely; it
    /// grows with the tilt, and so does the error of a single px/mm figure.
    pub opposite_side_ratio: f64,
}

impl MarkerScale {
    pub fn from_corners(corners: &[Point; 4], side_mm: f64) -> MarkerScale {
        let sides = side_lengths(corners);
        let mean = sides.iter().sum::<f64>() / 4.0;
        let ratio = |a: f64, b: f64| a.max(b) / a.min(b).max(f64::MIN_POSITIVE);
        MarkerScale {
            px_per_mm: mean / side_mm,
            opposite_side_ratio: ratio(sides[0], sides[2]).max(ratio(sides[1], sides[3])),
        }
    }
}

/// The px/mm of the marker's plane anywhere in the photo. A photo taken at
/// a tilt shows the surface at a scale that changes across it (by 2× from
/// edge to edge at 25° with a phone's lens), so one figure read at the marker
/// is wrong, by a quarter at the far edge, for texture read elsewhere. The
/// marker's corners fix the plane's homography, and with it the local scale.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SurfaceScale {
    /// Photo px → plane mm.
    to_plane: Homography,
    /// The determinant of its matrix.
    det: f64,
    /// The sign of its projective denominator at the marker: points where it
    /// differs lie beyond the plane's horizon.
    side: f64,
}

impl SurfaceScale {
    /// From the marker's corners in OpenCV order (clockwise from the
    /// top-left of the printed square) and its printed side; `None` for a
    /// degenerate quadrilateral.
    pub fn from_marker(corners: &[Point; 4], side_mm: f64) -> Option<SurfaceScale> {
        let square =
            [Point::new(0.0, 0.0), Point::new(side_mm, 0.0), Point::new(side_mm, side_mm), Point::new(0.0, side_mm)];
        let to_plane = Homography::from_points(corners, &square)?;
        let m = &to_plane.0;
        let det = m[0] * (m[4] * m[8] - m[5] * m[7]) - m[1] * (m[3] * m[8] - m[5] * m[6])
            + m[2] * (m[3] * m[7] - m[4] * m[6]);
        let centre = crate::geometry::mean_point(corners);
        let surface = SurfaceScale { to_plane, det, side: 1.0 };
        let side = surface.denominator(centre).signum();
        (det.is_finite() && det != 0.0 && side != 0.0).then_some(SurfaceScale { side, ..surface })
    }

    /// The scale at photo pixel `p`: `1 / sqrt(|det J|)` of the photo → plane
    /// map there, which for a homography `G` is `sqrt(|w³ / det G|)` with
    /// `w` its denominator at `p`. `None` beyond the plane's horizon.
    pub fn px_per_mm_at(&self, p: Point) -> Option<f64> {
        let w = self.denominator(p);
        (w * self.side > 0.0).then(|| (w.powi(3) / self.det).abs().sqrt())
    }

    /// Photo pixel `p` on the marker's plane, mm from the marker's first corner.
    pub fn plane_point(&self, p: Point) -> Point {
        self.to_plane.apply(p)
    }

    fn denominator(&self, p: Point) -> f64 {
        let m = &self.to_plane.0;
        m[6] * p.x + m[7] * p.y + m[8]
    }
}

/// Lengths of the sides top, right, bottom, left (for corners in OpenCV order).
pub fn side_lengths(corners: &[Point; 4]) -> [f64; 4] {
    std::array::from_fn(|i| corners[i].distance(corners[(i + 1) % 4]))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn square_marker_gives_side_over_mm() {
        let c = [Point::new(10.0, 10.0), Point::new(104.0, 10.0), Point::new(104.0, 104.0), Point::new(10.0, 104.0)];
        let s = MarkerScale::from_corners(&c, 47.0);
        assert!((s.px_per_mm - 2.0).abs() < 1e-12);
        assert!((s.opposite_side_ratio - 1.0).abs() < 1e-12);
    }

    #[test]
    fn a_square_marker_gives_the_same_scale_everywhere() {
        let c = [Point::new(10.0, 10.0), Point::new(104.0, 10.0), Point::new(104.0, 104.0), Point::new(10.0, 104.0)];
        let s = SurfaceScale::from_marker(&c, 47.0).unwrap();
        for p in [Point::new(57.0, 57.0), Point::new(1900.0, 20.0), Point::new(-300.0, 1400.0)] {
            assert!((s.px_per_mm_at(p).unwrap() - 2.0).abs() < 1e-9, "{p:?}");
        }
    }

    /// A plane seen through a known homography: the local scale from the
    /// marker's image matches the Jacobian of that homography far from it.
    #[test]
    fn a_tilted_plane_is_read_at_its_local_scale() {
        // Plane mm → photo px: 4 px/mm at the origin, with perspective.
        let h = Homography([4.0, 0.3, 1000.0, -0.2, 3.8, 750.0, 4e-4, -2.5e-4, 1.0]);
        let side = 50.0;
        let corners = [(0.0, 0.0), (side, 0.0), (side, side), (0.0, side)].map(|(x, y)| h.apply(Point::new(x, y)));
        let s = SurfaceScale::from_marker(&corners, side).unwrap();
        let to_plane = h.inverse().unwrap();
        for p in [Point::new(100.0, 80.0), Point::new(1900.0, 1400.0), Point::new(1500.0, 200.0)] {
            // The Jacobian of photo → plane by central differences.
            let d = 1e-3;
            let dx =
                to_plane.apply(Point::new(p.x + d, p.y)).sub(to_plane.apply(Point::new(p.x - d, p.y))).scale(0.5 / d);
            let dy =
                to_plane.apply(Point::new(p.x, p.y + d)).sub(to_plane.apply(Point::new(p.x, p.y - d))).scale(0.5 / d);
            let expected = 1.0 / dx.cross(dy).abs().sqrt();
            let got = s.px_per_mm_at(p).unwrap();
            assert!((got - expected).abs() < 1e-6 * expected, "{p:?}: {got} vs {expected}");
        }
        let near = s.px_per_mm_at(Point::new(100.0, 80.0)).unwrap();
        let far = s.px_per_mm_at(Point::new(1900.0, 1400.0)).unwrap();
        assert!((far / near - 1.0).abs() > 0.1, "the tilt must show: {near} vs {far}");
    }

    #[test]
    fn points_beyond_the_horizon_have_no_scale() {
        let h = Homography([4.0, 0.0, 1000.0, 0.0, 4.0, 750.0, 0.0, 1e-3, 1.0]);
        let corners = [(0.0, 0.0), (50.0, 0.0), (50.0, 50.0), (0.0, 50.0)].map(|(x, y)| h.apply(Point::new(x, y)));
        let s = SurfaceScale::from_marker(&corners, 50.0).unwrap();
        // The horizon, where the plane's y runs to infinity, is photo y = 4 / 1e-3.
        assert!(s.px_per_mm_at(Point::new(1000.0, 3990.0)).is_some());
        assert_eq!(s.px_per_mm_at(Point::new(1000.0, 4010.0)), None);
    }

    #[test]
    fn trapezoid_reports_its_opposite_side_ratio() {
        let c = [Point::new(0.0, 0.0), Point::new(120.0, 0.0), Point::new(110.0, 100.0), Point::new(10.0, 100.0)];
        let s = MarkerScale::from_corners(&c, 100.0);
        assert!((s.opposite_side_ratio - 1.2).abs() < 1e-12);
    }
}
