//! A photo's scale in px/mm, with the range it is known to and where it came
//! from, and the conversion of pixel sizes to millimetres through it.

use std::fmt;

use serde::{Deserialize, Serialize};

use crate::geometry::Point;

/// Where a scale came from. The app always shows it next to the number,
/// because a marker, a texture estimate and a hand-drawn reference deserve
/// different trust.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum ScaleSource {
    /// A printed marker found in the photo (its dictionary by OpenCV's name
    /// without `DICT_`, e.g. `5X5_100`).
    Marker { dictionary: String, id: u32 },
    /// The texture estimator: how many patches it read and which backend ran.
    Texture { patches: u32, backend: String },
    /// A line the user drew over a known length, as ImageJ's Set Scale.
    Reference { length_mm: f64 },
}

impl fmt::Display for ScaleSource {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ScaleSource::Marker { dictionary, id } => write!(f, "marker {dictionary} #{id}"),
            ScaleSource::Texture { patches, backend } => {
                write!(f, "texture estimate from {patches} patches ({backend})")
            }
            ScaleSource::Reference { length_mm } => write!(f, "reference line of {length_mm} mm"),
        }
    }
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
        let scale = Scale { px_per_mm, low, high, source };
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

    fn texture() -> ScaleSource {
        ScaleSource::Texture { patches: 50, backend: "cpu".into() }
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
