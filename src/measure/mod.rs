//! Physical sizes of the ROIs an inspector draws on a photo, with honest
//! ranges.
//!
//! This module owns the step from image geometry to millimetres: the ROI
//! kinds ([`Roi`]), the photo's scale with its range and source ([`Scale`]),
//! the measurement of each ROI through that scale ([`measure`]), the IAEA
//! crack-width grades ([`CrackGrade`]), how sizes are written for people
//! ([`format_length`], [`format_area`]), the results table with its CSV
//! export ([`ResultRow`], [`results_csv`]), and the scale across a photo
//! taken at a tilt ([`ScaleField`], fitted to a texture estimate's patches),
//! which a ROI is measured at where it lies; and the objects of known size
//! a reference line may span ([`REFERENCE_OBJECTS`]).
//!
//! Every size carries the range its scale allows. A scale of `p` px/mm known
//! to lie in `[low, high]` turns `L` px into `L / p` mm, somewhere in
//! `[L / high, L / low]`, and `A` px² into `A / p²` mm², in
//! `[A / high², A / low²]`: a larger px/mm means a smaller object.
//!
//! Shapes without a meaningful size (a line whose ends coincide, a polygon
//! with fewer than three distinct points, no area or a self-crossing outline)
//! are refused with an error naming the ROI kind and the reason, never
//! measured as zero.

pub mod field;
mod format;
mod grade;
mod reference;
mod roi;
mod scale;
mod table;

use serde::{Deserialize, Serialize};

pub use field::ScaleField;
pub use format::{format_area, format_length, format_sig};
pub use grade::{CrackGrade, format_grade};
pub use reference::{REFERENCE_OBJECTS, ReferenceObject, parse_mm, reference_object, reference_object_of};
pub use roi::{Roi, RoiKind};
pub use scale::{Perspective, Scale, ScaleError, ScaleSource};
pub use table::{RESULTS_HEADER, ResultRow, results_csv};

use roi::PixelSize;

/// What a measurement's numbers are in.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Unit {
    Millimetre,
    SquareMillimetre,
}

impl Unit {
    pub fn symbol(self) -> &'static str {
        match self {
            Unit::Millimetre => "mm",
            Unit::SquareMillimetre => "mm²",
        }
    }
}

/// One ROI's physical size, with its range.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Measurement {
    pub kind: RoiKind,
    /// The size in [`Measurement::unit`]: a length in mm (lines, polylines,
    /// widths) or an area in mm² (polygons, rectangles).
    pub value_mm: f64,
    /// The smallest size the scale's range allows, in the same unit.
    pub low_mm: f64,
    /// The largest size the scale's range allows, in the same unit.
    pub high_mm: f64,
    pub unit: Unit,
    /// The outline's length in mm as `(value, low, high)`, for polygons and
    /// rectangles.
    pub perimeter: Option<(f64, f64, f64)>,
    /// The crack grade by the measured width, for width gauges.
    pub grade: Option<CrackGrade>,
    /// The lowest and highest grade across the width's range, for width
    /// gauges; they differ when the range straddles a grade boundary.
    pub grade_range: Option<(CrackGrade, CrackGrade)>,
    /// The scale it was measured at: the photo's, or on a photo with a
    /// perspective, the scale where the ROI lies.
    pub px_per_mm: f64,
}

impl Measurement {
    /// The size as shown, e.g. "142 mm (128–156 mm)" or "1.42 m²".
    pub fn value_text(&self) -> String {
        match self.unit {
            Unit::Millimetre => format_length(self.value_mm, self.low_mm, self.high_mm),
            Unit::SquareMillimetre => format_area(self.value_mm, self.low_mm, self.high_mm),
        }
    }

    /// The perimeter as shown, where there is one.
    pub fn perimeter_text(&self) -> Option<String> {
        self.perimeter.map(|(value, low, high)| format_length(value, low, high))
    }

    /// The grade as shown, "II" or "II (I–II)", where there is one.
    pub fn grade_text(&self) -> Option<String> {
        Some(format_grade(self.grade?, self.grade_range?))
    }
}

/// Why an ROI could not be measured.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MeasureError {
    #[error("{kind}: point {point} is not a finite position ({x}, {y})")]
    NotFinite { kind: RoiKind, point: usize, x: f64, y: f64 },
    #[error("{kind}: needs at least {need} distinct points, has {got}")]
    TooFewPoints { kind: RoiKind, got: usize, need: usize },
    #[error("{kind}: its two ends are the same point, so it has no length")]
    ZeroLength { kind: RoiKind },
    #[error("{kind}: {reason}, so it encloses no area")]
    ZeroArea { kind: RoiKind, reason: &'static str },
    #[error(
        "{kind}: its outline crosses itself (the edge from point {} to {} meets the edge from point {} to {}); \
         redraw it without crossings",
        .edge.0, .edge.1, .other.0, .other.1
    )]
    SelfIntersecting { kind: RoiKind, edge: (usize, usize), other: (usize, usize) },
    #[error("cannot measure with this scale: {0}")]
    Scale(#[from] ScaleError),
}

/// The physical size of `roi` through `scale`: a length for lines,
/// polylines and width gauges (a width is graded too), an area with its
/// perimeter for polygons and rectangles. Where the scale has a
/// perspective, the ROI is measured where it lies: carried onto the
/// marker's plane (exact in every direction, as foreshortening is not), or
/// at the texture field's scale at its centre; its range is the scale's
/// range there. The scale is checked first, since one read back from
/// storage may not have come through its constructors.
pub fn measure(roi: &Roi, scale: &Scale) -> Result<Measurement, MeasureError> {
    scale.check()?;
    let kind = roi.kind();
    let size_px = roi.pixel_size()?;
    let local = scale.at(roi.centre());
    local.check()?;
    let on_plane = match scale.perspective.as_ref().and_then(|p| p.plane()) {
        Some(plane) => Some(roi.size_through(|p| plane.plane_point(p))?),
        None => None,
    };
    // The length in mm of `px` image pixels (`mm` on the plane when carried
    // there), with its range from the local scale's.
    let length = |px: f64, mm: Option<f64>| {
        let value = mm.unwrap_or(px / local.px_per_mm);
        (value, value * local.px_per_mm / local.high, value * local.px_per_mm / local.low)
    };
    let measurement = match size_px {
        PixelSize::Length(px) => {
            let mm = match on_plane {
                Some(PixelSize::Length(mm)) => Some(mm),
                _ => None,
            };
            let (value, low, high) = length(px, mm);
            let graded = kind == RoiKind::Width;
            Measurement {
                kind,
                value_mm: value,
                low_mm: low,
                high_mm: high,
                unit: Unit::Millimetre,
                perimeter: None,
                grade: graded.then(|| CrackGrade::of(value)),
                grade_range: graded.then(|| CrackGrade::range_of(low, high)),
                px_per_mm: px / value,
            }
        }
        PixelSize::Area { area, perimeter } => {
            let (area_mm2, perimeter_mm) = match on_plane {
                Some(PixelSize::Area { area, perimeter }) => (Some(area), Some(perimeter)),
                _ => (None, None),
            };
            let value = area_mm2.unwrap_or(area / (local.px_per_mm * local.px_per_mm));
            let (lo, hi) = (local.px_per_mm / local.high, local.px_per_mm / local.low);
            Measurement {
                kind,
                value_mm: value,
                low_mm: value * lo * lo,
                high_mm: value * hi * hi,
                unit: Unit::SquareMillimetre,
                perimeter: Some(length(perimeter, perimeter_mm)),
                grade: None,
                grade_range: None,
                px_per_mm: (area / value).sqrt(),
            }
        }
    };
    Ok(measurement)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Point;

    fn p(x: f64, y: f64) -> Point {
        Point::new(x, y)
    }

    fn exact(px_per_mm: f64) -> Scale {
        Scale::exact(px_per_mm, ScaleSource::Marker { dictionary: "ARUCO_ORIGINAL".into(), id: 3 }).unwrap()
    }

    fn ranged(px_per_mm: f64, low: f64, high: f64) -> Scale {
        Scale::with_range(
            px_per_mm,
            low,
            high,
            ScaleSource::Texture { patches: 50, backend: "WebGPU".into(), model: None, corrected: None },
        )
        .unwrap()
    }

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() <= 1e-12 * a.abs().max(b.abs()).max(1.0)
    }

    #[test]
    fn line_3_4_5() {
        let m = measure(&Roi::Line { a: p(0.0, 0.0), b: p(30.0, 40.0) }, &exact(10.0)).unwrap();
        assert_eq!((m.value_mm, m.low_mm, m.high_mm), (5.0, 5.0, 5.0));
        assert_eq!((m.kind, m.unit), (RoiKind::Line, Unit::Millimetre));
        assert_eq!((m.perimeter, m.grade, m.grade_range), (None, None, None));
        assert_eq!(m.value_text(), "5.00 mm");
    }

    #[test]
    fn on_a_tilted_photo_an_roi_is_measured_at_the_scale_where_it_lies() {
        // Plane mm → photo px at 4 px/mm at the origin, the scale falling to the right.
        let h = crate::geometry::Homography([4.0, 0.0, 100.0, 0.0, 4.0, 100.0, 2e-4, 0.0, 1.0]);
        let corners = [(0.0, 0.0), (50.0, 0.0), (50.0, 50.0), (0.0, 50.0)].map(|(x, y)| h.apply(Point::new(x, y)));
        let marker = crate::marker::MarkerScale::from_corners(&corners, 50.0).px_per_mm;
        let scale = exact(marker).with_perspective(Perspective::Marker { corners, side_mm: 50.0 });
        // 100 mm of the surface along x, far from the marker, and its image.
        let (a, b) = (h.apply(p(300.0, 100.0)), h.apply(p(400.0, 100.0)));
        let m = measure(&Roi::Line { a, b }, &scale).unwrap();
        assert!((m.value_mm - 100.0).abs() < 1e-6, "{} mm", m.value_mm);
        assert!(m.low_mm < m.value_mm && m.value_mm < m.high_mm && m.px_per_mm < 0.9 * marker, "{m:?}");
        // The marker's one figure would be off by more than a tenth.
        let flat = measure(&Roi::Line { a, b }, &exact(marker)).unwrap();
        assert!((flat.value_mm - 100.0).abs() > 10.0, "{} mm", flat.value_mm);
        assert!(close(flat.px_per_mm, marker));
        // A 100 × 50 mm patch of the surface drawn as a rectangle's image.
        let square = Roi::Polygon {
            points: [(300.0, 100.0), (400.0, 100.0), (400.0, 150.0), (300.0, 150.0)]
                .map(|(x, y)| h.apply(p(x, y)))
                .to_vec(),
        };
        let m = measure(&square, &scale).unwrap();
        assert!((m.value_mm - 5000.0).abs() < 1e-6 && (m.perimeter.unwrap().0 - 300.0).abs() < 1e-6, "{m:?}");
    }

    #[test]
    fn polyline_sums_its_segments() {
        let roi = Roi::Polyline { points: vec![p(0.0, 0.0), p(6.0, 8.0), p(6.0, 18.0)] };
        let m = measure(&roi, &exact(2.0)).unwrap();
        assert_eq!(m.value_mm, 10.0);
        assert_eq!(m.unit, Unit::Millimetre);
    }

    #[test]
    fn unit_square_at_2_px_per_mm_is_a_quarter_mm2() {
        let roi = Roi::Polygon { points: vec![p(0.0, 0.0), p(1.0, 0.0), p(1.0, 1.0), p(0.0, 1.0)] };
        let m = measure(&roi, &exact(2.0)).unwrap();
        assert_eq!((m.value_mm, m.unit), (0.25, Unit::SquareMillimetre));
        assert_eq!(m.perimeter, Some((2.0, 2.0, 2.0)));
        assert_eq!(m.value_text(), "0.250 mm²");
        assert_eq!(m.perimeter_text().as_deref(), Some("2.00 mm"));
    }

    #[test]
    fn rectangle_from_any_two_opposite_corners() {
        let scale = exact(4.0);
        let a = measure(&Roi::Rect { a: p(10.0, 20.0), b: p(50.0, 80.0) }, &scale).unwrap();
        let b = measure(&Roi::Rect { a: p(50.0, 20.0), b: p(10.0, 80.0) }, &scale).unwrap();
        assert_eq!(a.value_mm, 40.0 * 60.0 / 16.0);
        assert_eq!(a.perimeter, Some((50.0, 50.0, 50.0)));
        assert_eq!(a, b);
    }

    #[test]
    fn width_is_measured_and_graded() {
        let m = measure(&Roi::Width { a: p(100.0, 100.0), b: p(103.0, 104.0) }, &exact(10.0)).unwrap();
        assert_eq!(m.value_mm, 0.5);
        assert_eq!(m.grade, Some(CrackGrade::II));
        assert_eq!(m.grade_range, Some((CrackGrade::II, CrackGrade::II)));
        assert_eq!(m.grade_text().as_deref(), Some("II"));
    }

    #[test]
    fn length_range_comes_from_the_opposite_ends_of_the_scale_range() {
        // 100 px at 10 px/mm in [8, 12.5]: 10 mm in [8, 12.5] mm.
        let m = measure(&Roi::Line { a: p(0.0, 0.0), b: p(100.0, 0.0) }, &ranged(10.0, 8.0, 12.5)).unwrap();
        assert_eq!((m.value_mm, m.low_mm, m.high_mm), (10.0, 8.0, 12.5));
        assert!(m.low_mm < m.value_mm && m.value_mm < m.high_mm);
    }

    #[test]
    fn area_range_widens_with_the_square_of_the_scale() {
        // 100 × 100 px at 10 px/mm in [8, 12.5]: 100 mm² in [64, 156.25] mm².
        let square = Roi::Polygon { points: vec![p(0.0, 0.0), p(100.0, 0.0), p(100.0, 100.0), p(0.0, 100.0)] };
        let m = measure(&square, &ranged(10.0, 8.0, 12.5)).unwrap();
        assert!(close(m.value_mm, 100.0) && close(m.low_mm, 64.0) && close(m.high_mm, 156.25), "{m:?}");
        let (per, per_low, per_high) = m.perimeter.unwrap();
        assert!(close(per, 40.0) && close(per_low, 32.0) && close(per_high, 50.0), "{m:?}");
    }

    #[test]
    fn reference_scale_measures_what_it_was_drawn_over() {
        // A 200 px reference over 50 mm; a 120 px polyline is then 30 mm.
        let scale = Scale::from_reference(p(0.0, 0.0), p(120.0, 160.0), 50.0).unwrap();
        let roi = Roi::Polyline { points: vec![p(0.0, 0.0), p(60.0, 0.0), p(60.0, 60.0)] };
        let m = measure(&roi, &scale).unwrap();
        assert!(close(m.value_mm, 30.0));
        assert_eq!((m.low_mm, m.high_mm), (m.value_mm, m.value_mm));
    }

    #[test]
    fn width_range_straddling_a_boundary_reports_both_grades() {
        // 2 px at 10 px/mm in [8, 12.5]: 0.2 mm (I) in [0.16, 0.25] mm (I–II).
        let m = measure(&Roi::Width { a: p(0.0, 0.0), b: p(2.0, 0.0) }, &ranged(10.0, 8.0, 12.5)).unwrap();
        assert_eq!(m.grade, Some(CrackGrade::I));
        assert_eq!(m.grade_range, Some((CrackGrade::I, CrackGrade::II)));
        assert_eq!(m.grade_text().as_deref(), Some("I (I–II)"));
        // 3.5 px: 0.35 mm in [0.28, 0.4375] mm, all grade II.
        let m = measure(&Roi::Width { a: p(0.0, 0.0), b: p(3.5, 0.0) }, &ranged(10.0, 8.0, 12.5)).unwrap();
        assert_eq!(m.grade_text().as_deref(), Some("II"));
    }

    #[test]
    fn degenerate_rois_name_the_kind_and_the_reason() {
        let scale = exact(2.0);
        let q = p(5.0, 5.0);
        let err = |roi: Roi| measure(&roi, &scale).unwrap_err().to_string();
        assert_eq!(err(Roi::Line { a: q, b: q }), "line: its two ends are the same point, so it has no length");
        assert_eq!(err(Roi::Width { a: q, b: q }), "width gauge: its two ends are the same point, so it has no length");
        assert_eq!(err(Roi::Polyline { points: vec![q] }), "polyline: needs at least 2 distinct points, has 1");
        assert_eq!(err(Roi::Polyline { points: vec![] }), "polyline: needs at least 2 distinct points, has 0");
        assert_eq!(
            err(Roi::Polygon { points: vec![q, p(6.0, 6.0)] }),
            "polygon: needs at least 3 distinct points, has 2"
        );
        assert_eq!(
            err(Roi::Rect { a: q, b: p(5.0, 40.0) }),
            "rectangle: its corners share a row or a column of the image, so it encloses no area"
        );
        assert!(
            err(Roi::Polygon { points: vec![p(0.0, 0.0), p(2.0, 2.0), p(2.0, 0.0), p(0.0, 2.0)] })
                .starts_with("polygon: its outline crosses itself")
        );
    }

    #[test]
    fn a_scale_broken_after_construction_is_refused() {
        let mut scale = exact(2.0);
        scale.low = 3.0;
        let err = measure(&Roi::Line { a: p(0.0, 0.0), b: p(1.0, 0.0) }, &scale).unwrap_err();
        assert!(matches!(err, MeasureError::Scale(ScaleError::OutsideRange { .. })));
        assert_eq!(
            err.to_string(),
            "cannot measure with this scale: the scale 2 px/mm lies outside its own range 3–2 px/mm"
        );
    }

    #[test]
    fn measurement_round_trips_through_json() {
        let m = measure(&Roi::Width { a: p(0.0, 0.0), b: p(2.0, 0.0) }, &ranged(10.0, 8.0, 12.5)).unwrap();
        let json = serde_json::to_string(&m).unwrap();
        assert!(json.contains(r#""unit":"millimetre""#), "{json}");
        assert_eq!(serde_json::from_str::<Measurement>(&json).unwrap(), m);
    }
}
