//! Crack-width severity grades (IAEA): I up to 0.2 mm, II up to 1.0 mm,
//! III above, and how a width whose range crosses a boundary is graded.

use std::fmt;

use serde::{Deserialize, Serialize};

/// A crack's severity grade by its width.
#[allow(clippy::upper_case_acronyms, reason = "the grades are written as Roman numerals")]
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
pub enum CrackGrade {
    /// Width ≤ 0.2 mm.
    I,
    /// 0.2 mm < width ≤ 1.0 mm.
    II,
    /// Width > 1.0 mm.
    III,
}

/// Widths this close above a boundary are still graded below it. A width is
/// px / (px/mm), and that division can land a hair above a boundary the
/// drawn width sits exactly on (0.2 becoming 0.20000000000000004); a
/// nanometre is far below anything a photo resolves.
const BOUNDARY_SLACK_MM: f64 = 1e-9;

impl CrackGrade {
    /// The widest crack of grade I, in mm.
    pub const I_MAX_MM: f64 = 0.2;
    /// The widest crack of grade II, in mm.
    pub const II_MAX_MM: f64 = 1.0;

    /// The grade of a crack `width_mm` wide; each boundary belongs to the
    /// lower grade (0.2 mm is I, 1.0 mm is II).
    pub fn of(width_mm: f64) -> CrackGrade {
        if width_mm <= Self::I_MAX_MM + BOUNDARY_SLACK_MM {
            CrackGrade::I
        } else if width_mm <= Self::II_MAX_MM + BOUNDARY_SLACK_MM {
            CrackGrade::II
        } else {
            CrackGrade::III
        }
    }

    /// The grades a width anywhere in `[low_mm, high_mm]` could have, as
    /// `(lowest, highest)`; equal when the range sits inside one grade.
    pub fn range_of(low_mm: f64, high_mm: f64) -> (CrackGrade, CrackGrade) {
        (CrackGrade::of(low_mm), CrackGrade::of(high_mm))
    }

    /// "I", "II" or "III".
    pub fn label(self) -> &'static str {
        match self {
            CrackGrade::I => "I",
            CrackGrade::II => "II",
            CrackGrade::III => "III",
        }
    }

    /// The widths the grade covers, for a legend.
    pub fn band(self) -> &'static str {
        match self {
            CrackGrade::I => "≤ 0.2 mm",
            CrackGrade::II => "0.2–1.0 mm",
            CrackGrade::III => "> 1.0 mm",
        }
    }
}

impl fmt::Display for CrackGrade {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.label())
    }
}

/// The grade as shown to the inspector: "II" when the whole range has one
/// grade, "II (I–II)" when it straddles a boundary, so a borderline crack is
/// never reported with more confidence than the scale allows.
pub fn format_grade(grade: CrackGrade, range: (CrackGrade, CrackGrade)) -> String {
    if range.0 == range.1 { grade.to_string() } else { format!("{grade} ({}–{})", range.0, range.1) }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn boundaries_belong_to_the_lower_grade() {
        assert_eq!(CrackGrade::of(0.0), CrackGrade::I);
        assert_eq!(CrackGrade::of(0.2), CrackGrade::I);
        assert_eq!(CrackGrade::of(0.2000001), CrackGrade::II);
        assert_eq!(CrackGrade::of(1.0), CrackGrade::II);
        assert_eq!(CrackGrade::of(1.0000001), CrackGrade::III);
        assert_eq!(CrackGrade::of(25.0), CrackGrade::III);
    }

    #[test]
    fn float_noise_at_a_boundary_does_not_change_the_grade() {
        let noisy = 0.1 + 0.2 - 0.1;
        assert!(noisy > 0.2, "the sum should land just above 0.2: {noisy}");
        assert_eq!(CrackGrade::of(noisy), CrackGrade::I);
    }

    #[test]
    fn straddling_ranges_show_both_grades() {
        let range = CrackGrade::range_of(0.18, 0.23);
        assert_eq!(range, (CrackGrade::I, CrackGrade::II));
        assert_eq!(format_grade(CrackGrade::of(0.21), range), "II (I–II)");
        assert_eq!(format_grade(CrackGrade::II, CrackGrade::range_of(0.3, 0.9)), "II");
        assert_eq!(format_grade(CrackGrade::II, CrackGrade::range_of(0.1, 1.5)), "II (I–III)");
    }

    #[test]
    fn grades_order_by_severity() {
        assert!(CrackGrade::I < CrackGrade::II && CrackGrade::II < CrackGrade::III);
        assert_eq!(CrackGrade::III.band(), "> 1.0 mm");
    }
}
