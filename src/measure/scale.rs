//! A photo's scale in px/mm, with the range it is known to and where it came
//! from, and the conversion of pixel sizes to millimetres through it.

use std::fmt;

use serde::{Deserialize, Serialize};

use super::ScaleField;
use crate::geometry::Point;
use crate::marker::SurfaceScale;

/// Where a scale came from. The app always shows it next to the number,
/// because a marker, a texture estimate and a hand-drawn reference deserve
/// different trust.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum ScaleSource {
    /// A printed marker found in the photo (its dictionary by OpenCV's name
    /// without `DICT_`, e.g. `5X5_100`).
    Marker { dictionary: String, id: u32 },
    /// The texture estimator: how many patches it read, which backend ran
    /// and, where it was kept, the model file's name (a texture scale is as
    /// good as its model, and a reopened inspection may have used another).
    Texture {
        patches: u32,
        backend: String,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        model: Option<String>,
        /// The structure's correction applied to the model's reading, in
        /// words ("corrected ×0.870 for “Bridge A12” (8 photos)").
        #[serde(default, skip_serializing_if = "Option::is_none")]
        corrected: Option<String>,
    },
    /// A line the user drew over a known length, as ImageJ's Set Scale.
    Reference { length_mm: f64 },
}

impl fmt::Display for ScaleSource {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ScaleSource::Marker { dictionary, id } => write!(f, "marker {dictionary} #{id}"),
            ScaleSource::Texture { patches, backend, model, corrected } => {
                match model {
                    None => write!(f, "texture estimate from {patches} patches ({backend})")?,
                    Some(model) => {
                        write!(f, "texture estimate of the model “{model}” from {patches} patches ({backend})")?
                    }
                }
                match corrected {
                    Some(how) => write!(f, ", {how}"),
                    None => Ok(()),
                }
            }
            ScaleSource::Reference { length_mm } => write!(f, "reference line of {length_mm} mm"),
        }
    }
}

/// How the scale changes across a photo of a surface seen at a tilt: a
/// defect far from where the scale was read is measured at its own scale
/// ([`Scale::at`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Perspective {
    /// The surface's plane, fixed by the marker's four corners (OpenCV
    /// order) and its printed side.
    Marker { corners: [Point; 4], side_mm: f64 },
    /// Fitted to the texture estimate's patch scales.
    Texture { field: ScaleField },
}

/// The uncertainty assumed of each detected marker corner coordinate, px:
/// three times the detector's worst median corner error on synthetic photos
/// (0.1 px blurred, BENCHMARKS.md), for the lens distortion and print
/// defects of real ones. Extrapolating a small marker's perspective across
/// a photo multiplies it, and the local scale's range says by how much.
pub const MARKER_CORNER_SD_PX: f64 = 0.3;

impl Perspective {
    /// The surface's plane, where a marker fixes it.
    pub fn plane(&self) -> Option<SurfaceScale> {
        match self {
            Perspective::Marker { corners, side_mm } => SurfaceScale::from_marker(corners, *side_mm),
            Perspective::Texture { .. } => None,
        }
    }

    /// The scale at `p` over the scale where the figure was read (the
    /// marker's centre; for the texture, the photo's median, which the field
    /// replaces), with its standard deviation; `None` where the plane gives
    /// no scale.
    fn ratio(&self, p: Point, px_per_mm: f64) -> Option<(f64, f64)> {
        match self {
            Perspective::Marker { corners, side_mm } => {
                let ratio = marker_ratio(corners, *side_mm, p)?;
                // How the ratio moves with each corner coordinate, by finite differences.
                let step = 0.05;
                let mut variance = 0.0;
                for i in 0..8 {
                    let mut moved = *corners;
                    let c = &mut moved[i / 2];
                    if i % 2 == 0 {
                        c.x += step
                    } else {
                        c.y += step
                    }
                    let d = (marker_ratio(&moved, *side_mm, p)? - ratio) / step;
                    variance += d * d;
                }
                Some((ratio, MARKER_CORNER_SD_PX * variance.sqrt()))
            }
            Perspective::Texture { field } => Some((field.px_per_mm_at(p) / px_per_mm, 0.0)),
        }
        .filter(|(r, sd)| r.is_finite() && *r > 0.0 && sd.is_finite())
    }
}

/// The plane's scale at `p` over its scale at the marker's centre.
fn marker_ratio(corners: &[Point; 4], side_mm: f64, p: Point) -> Option<f64> {
    let plane = SurfaceScale::from_marker(corners, side_mm)?;
    let centre = crate::geometry::mean_point(corners);
    Some(plane.px_per_mm_at(p)? / plane.px_per_mm_at(centre)?)
}

/// Pixels per millimetre, with the range the true value lies in.
///
/// A larger px/mm means a smaller object for the same pixels, so the upper
/// bound `high` gives the *lower* bound of every physical size; see
/// [`Scale::length_mm`] and [`Scale::area_mm2`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Scale {
    pub px_per_mm: f64,
    pub low: f64,
    pub high: f64,
    pub source: ScaleSource,
    /// How it changes across the photo, when the photo shows a tilt.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub perspective: Option<Perspective>,
}

/// Why a scale cannot be used.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ScaleError {
    #[error("the scale's {which} ({value} px/mm) is not a finite number")]
    NotFinite { which: &'static str, value: f64 },
    #[error("the scale's {which} ({value} px/mm) must be more than zero")]
    NotPositive { which: &'static str, value: f64 },
    #[error("the scale {px_per_mm} px/mm lies outside its own range {low}–{high} px/mm")]
    OutsideRange { px_per_mm: f64, low: f64, high: f64 },
    #[error("the reference line's ends must be finite image coordinates, got ({}, {}) and ({}, {})", .a.x, .a.y, .b.x, .b.y)]
    ReferenceNotFinite { a: Point, b: Point },
    #[error("the reference line has zero length in the image; draw it over the known length")]
    ReferenceZeroLength,
    #[error("the reference length must be a positive number of millimetres, got {length_mm}")]
    ReferenceLength { length_mm: f64 },
}

impl Scale {
    /// A scale known exactly (its range is the value itself), such as one
    /// read off a marker.
    pub fn exact(px_per_mm: f64, source: ScaleSource) -> Result<Scale, ScaleError> {
        Scale::with_range(px_per_mm, px_per_mm, px_per_mm, source)
    }

    /// A scale with the range its true value lies in, e.g. the texture
    /// estimator's median with the spread of its patches.
    pub fn with_range(px_per_mm: f64, low: f64, high: f64, source: ScaleSource) -> Result<Scale, ScaleError> {
        let scale = Scale { px_per_mm, low, high, source, perspective: None };
        scale.check()?;
        Ok(scale)
    }

    /// The scale set by a line from `a` to `b` (image px) drawn over a known
    /// `length_mm`: its pixel length over its millimetres, as ImageJ's Set
    /// Scale. Taken as exact: how precisely the ends were placed is the
    /// user's to judge.
    pub fn from_reference(a: Point, b: Point, length_mm: f64) -> Result<Scale, ScaleError> {
        if ![a.x, a.y, b.x, b.y].iter().all(|v| v.is_finite()) {
            return Err(ScaleError::ReferenceNotFinite { a, b });
        }
        if !(length_mm.is_finite() && length_mm > 0.0) {
            return Err(ScaleError::ReferenceLength { length_mm });
        }
        let length_px = a.distance(b);
        if length_px == 0.0 {
            return Err(ScaleError::ReferenceZeroLength);
        }
        Scale::exact(length_px / length_mm, ScaleSource::Reference { length_mm })
    }

    /// Checks that the three numbers are finite, positive and ordered
    /// `low ≤ px_per_mm ≤ high`. The constructors do this; a scale read back
    /// from storage or built field by field is checked again before use.
    pub fn check(&self) -> Result<(), ScaleError> {
        for (which, value) in [("value", self.px_per_mm), ("lower bound", self.low), ("upper bound", self.high)] {
            if !value.is_finite() {
                return Err(ScaleError::NotFinite { which, value });
            }
            if value <= 0.0 {
                return Err(ScaleError::NotPositive { which, value });
            }
        }
        if !(self.low <= self.px_per_mm && self.px_per_mm <= self.high) {
            return Err(ScaleError::OutsideRange { px_per_mm: self.px_per_mm, low: self.low, high: self.high });
        }
        Ok(())
    }

    /// The same scale, changing across the photo as `perspective` says.
    pub fn with_perspective(self, perspective: Perspective) -> Scale {
        Scale { perspective: Some(perspective), ..self }
    }

    /// The scale at photo pixel `p`: value and range moved by the
    /// perspective's ratio there, the range widened to two standard
    /// deviations of that ratio (the same scale without a perspective, or
    /// where the plane gives none).
    pub fn at(&self, p: Point) -> Scale {
        let (r, sd) = self.perspective.as_ref().and_then(|persp| persp.ratio(p, self.px_per_mm)).unwrap_or((1.0, 0.0));
        let px_per_mm = self.px_per_mm * r;
        Scale {
            px_per_mm,
            low: (self.low * r).min(self.px_per_mm * (r - 2.0 * sd)).max(px_per_mm * 0.5),
            high: (self.high * r).max(self.px_per_mm * (r + 2.0 * sd)),
            source: self.source.clone(),
            perspective: None,
        }
    }

    /// Whether the range is a single value.
    pub fn is_exact(&self) -> bool {
        self.low == self.high
    }

    /// A length of `px` image pixels in mm, as `(value, low, high)`: the
    /// bounds come from the opposite ends of the scale's range
    /// (`px / high ≤ px / px_per_mm ≤ px / low`).
    pub fn length_mm(&self, px: f64) -> (f64, f64, f64) {
        (px / self.px_per_mm, px / self.high, px / self.low)
    }

    /// An area of `px2` square pixels in mm², as `(value, low, high)`: the
    /// scale enters squared, so the range widens twice as fast as a length's.
    pub fn area_mm2(&self, px2: f64) -> (f64, f64, f64) {
        let sq = |s: f64| s * s;
        (px2 / sq(self.px_per_mm), px2 / sq(self.high), px2 / sq(self.low))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::marker::MarkerScale;

    fn texture() -> ScaleSource {
        ScaleSource::Texture { patches: 50, backend: "cpu".into(), model: None, corrected: None }
    }

    #[test]
    fn a_marker_plane_moves_the_scale_across_a_tilted_photo() {
        // Plane mm → photo px, the scale falling off to the right.
        let h = crate::geometry::Homography([4.0, 0.0, 200.0, 0.0, 4.0, 200.0, 3e-4, 0.0, 1.0]);
        let corners = [(0.0, 0.0), (50.0, 0.0), (50.0, 50.0), (0.0, 50.0)].map(|(x, y)| h.apply(Point::new(x, y)));
        let marker = MarkerScale::from_corners(&corners, 50.0).px_per_mm;
        let s = Scale::exact(marker, ScaleSource::Marker { dictionary: "ARUCO_ORIGINAL".into(), id: 1 })
            .unwrap()
            .with_perspective(Perspective::Marker { corners, side_mm: 50.0 });
        let plane = SurfaceScale::from_marker(&corners, 50.0).unwrap();
        let centre = crate::geometry::mean_point(&corners);
        assert!((s.at(centre).px_per_mm - marker).abs() < 1e-12);
        let far = Point::new(1800.0, 900.0);
        let local = s.at(far);
        let want = marker * plane.px_per_mm_at(far).unwrap() / plane.px_per_mm_at(centre).unwrap();
        assert!((local.px_per_mm - want).abs() < 1e-9 && local.perspective.is_none());
        // Far from a 200 px marker, its corners' uncertainty leaves a few % of range.
        let (lo, hi) = (local.low / local.px_per_mm, local.high / local.px_per_mm);
        assert!(lo < 0.995 && lo > 0.9 && hi > 1.005 && hi < 1.1, "{lo} {hi}");
        // A marker a quarter the size leaves a wider range at the same place.
        let small = corners.map(|c| centre.add(c.sub(centre).scale(0.25)));
        let s_small = Scale::exact(marker, s.source.clone())
            .unwrap()
            .with_perspective(Perspective::Marker { corners: small, side_mm: 12.5 });
        let l = s_small.at(far);
        assert!(l.high / l.px_per_mm - 1.0 > 2.0 * (hi - 1.0), "{l:?}");
        assert!(local.px_per_mm < 0.9 * marker, "{} vs {marker}", local.px_per_mm);
        // A length there reads longer than through the marker's one figure.
        assert!(local.length_mm(100.0).0 > s.length_mm(100.0).0 * 1.1);
    }

    #[test]
    fn a_texture_field_sets_the_scale_and_keeps_the_ranges_share() {
        let points: Vec<(Point, f64)> = (0..60)
            .map(|i| {
                let p = Point::new(100.0 + (i % 10) as f64 * 200.0, 100.0 + (i / 10) as f64 * 250.0);
                (p, 4.0 * (1.0 + 0.3 * (p.x - 1000.0) / 2000.0).powf(1.5))
            })
            .collect();
        let field = ScaleField::fit(&points, 2000, 1500).unwrap();
        let s = Scale::with_range(4.0, 3.6, 4.4, texture()).unwrap().with_perspective(Perspective::Texture { field });
        let p = Point::new(1900.0, 700.0);
        let local = s.at(p);
        assert!((local.px_per_mm - field.px_per_mm_at(p)).abs() < 1e-12);
        assert!(
            (local.low / local.px_per_mm - 0.9).abs() < 1e-12 && (local.high / local.px_per_mm - 1.1).abs() < 1e-12
        );
        // Without a perspective a scale is the same everywhere.
        let flat = Scale::with_range(4.0, 3.6, 4.4, texture()).unwrap();
        assert_eq!(flat.at(p), flat);
    }

    #[test]
    fn a_stored_scale_without_a_perspective_reads_back() {
        let json =
            r#"{"px_per_mm": 4.0, "low": 4.0, "high": 4.0, "source": {"kind": "reference", "length_mm": 100.0}}"#;
        let s: Scale = serde_json::from_str(json).unwrap();
        assert_eq!(s.perspective, None);
        assert!(!serde_json::to_string(&s).unwrap().contains("perspective"));
    }

    #[test]
    fn exact_scale_has_a_single_value_range() {
        let s = Scale::exact(4.0, ScaleSource::Marker { dictionary: "5X5_100".into(), id: 7 }).unwrap();
        assert_eq!((s.low, s.px_per_mm, s.high), (4.0, 4.0, 4.0));
        assert!(s.is_exact());
        assert_eq!(s.source.to_string(), "marker 5X5_100 #7");
    }

    #[test]
    fn bad_numbers_are_refused_by_name() {
        assert!(matches!(Scale::exact(f64::NAN, texture()), Err(ScaleError::NotFinite { which: "value", .. })));
        assert!(matches!(
            Scale::with_range(2.0, 1.0, f64::INFINITY, texture()),
            Err(ScaleError::NotFinite { which: "upper bound", .. })
        ));
        assert!(matches!(Scale::exact(0.0, texture()), Err(ScaleError::NotPositive { which: "value", .. })));
        assert!(matches!(
            Scale::with_range(2.0, -1.0, 3.0, texture()),
            Err(ScaleError::NotPositive { which: "lower bound", .. })
        ));
    }

    #[test]
    fn value_outside_its_range_is_refused() {
        let err = Scale::with_range(5.0, 1.0, 3.0, texture()).unwrap_err();
        assert_eq!(err, ScaleError::OutsideRange { px_per_mm: 5.0, low: 1.0, high: 3.0 });
        assert_eq!(err.to_string(), "the scale 5 px/mm lies outside its own range 1–3 px/mm");
        // Bounds given the wrong way round are refused too.
        assert!(Scale::with_range(2.0, 3.0, 1.0, texture()).is_err());
    }

    #[test]
    fn reference_line_sets_px_per_length() {
        // A 3-4-5 line of 50 px over 25 mm: 2 px/mm.
        let s = Scale::from_reference(Point::new(10.0, 10.0), Point::new(40.0, 50.0), 25.0).unwrap();
        assert!((s.px_per_mm - 2.0).abs() < 1e-12);
        assert!(s.is_exact());
        assert_eq!(s.source, ScaleSource::Reference { length_mm: 25.0 });
    }

    #[test]
    fn degenerate_reference_is_refused() {
        let p = Point::new(3.0, 4.0);
        assert_eq!(Scale::from_reference(p, p, 10.0), Err(ScaleError::ReferenceZeroLength));
        let q = Point::new(13.0, 4.0);
        assert_eq!(Scale::from_reference(p, q, 0.0), Err(ScaleError::ReferenceLength { length_mm: 0.0 }));
        assert!(matches!(Scale::from_reference(p, q, -5.0), Err(ScaleError::ReferenceLength { .. })));
        assert!(matches!(Scale::from_reference(p, q, f64::NAN), Err(ScaleError::ReferenceLength { .. })));
        let nan = Point::new(f64::NAN, 0.0);
        assert!(matches!(Scale::from_reference(nan, q, 5.0), Err(ScaleError::ReferenceNotFinite { .. })));
    }

    #[test]
    fn higher_px_per_mm_bounds_the_size_from_below() {
        let s = Scale::with_range(10.0, 8.0, 12.5, texture()).unwrap();
        assert_eq!(s.length_mm(100.0), (10.0, 8.0, 12.5));
        let (v, lo, hi) = s.area_mm2(10_000.0);
        assert_eq!(v, 100.0);
        assert_eq!(lo, 64.0);
        assert!((hi - 156.25).abs() < 1e-12);
    }

    #[test]
    fn scale_round_trips_through_json_with_its_source() {
        let s = Scale::with_range(3.5, 3.0, 4.0, texture()).unwrap();
        let json = serde_json::to_string(&s).unwrap();
        assert!(json.contains(r#""kind":"texture""#), "{json}");
        assert_eq!(serde_json::from_str::<Scale>(&json).unwrap(), s);
    }
}
