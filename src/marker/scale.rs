//! The photo's scale from a marker of known printed size.

use crate::geometry::Point;
use serde::Serialize;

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
    fn trapezoid_reports_its_opposite_side_ratio() {
        let c = [Point::new(0.0, 0.0), Point::new(120.0, 0.0), Point::new(110.0, 100.0), Point::new(10.0, 100.0)];
        let s = MarkerScale::from_corners(&c, 100.0);
        assert!((s.opposite_side_ratio - 1.2).abs() < 1e-12);
    }
}
