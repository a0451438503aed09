//! Sizes as the inspector reads them: a unit that keeps the number short and
//! no more digits than the range supports.
//!
//! The rule, for lengths (mm, cm, m) and areas (mm², cm², m²) alike:
//! - **unit**: the smallest of the three in which the rounded value stays
//!   below 1000 (142 mm stays in mm, 1420 mm is 142 cm, 14 200 mm is
//!   14.2 m; 850 mm² stays in mm², 2500 mm² is 25.0 cm²);
//! - **precision**: the last digit shown is the one the range's half-width
//!   has when rounded to one significant digit, or to two when it begins
//!   with 1 or 2 (one digit would misstate those by up to a third); but never
//!   more than three significant digits of the value, which is all a point
//!   placed by hand on a photo carries. An exact scale (no range) gets
//!   three significant digits;
//! - **range**: both ends in the same unit and to the same digit, after the
//!   value: "142 mm (128–156 mm)". A range that rounds to the value itself
//!   is left out.
//!
//! Non-finite input is shown as "—" rather than as a number.

/// One unit of a family: its symbol and how many mm (or mm²) it holds.
type NamedUnit = (&'static str, f64);

const LENGTH_UNITS: [NamedUnit; 3] = [("mm", 1.0), ("cm", 10.0), ("m", 1_000.0)];
const AREA_UNITS: [NamedUnit; 3] = [("mm²", 1.0), ("cm²", 100.0), ("m²", 1_000_000.0)];

/// A length of `mm` with its range `[low, high]` (all in mm), e.g.
/// "142 mm (128–156 mm)" or "0.35 mm (0.31–0.39 mm)"; see the module doc for the rule.
pub fn format_length(mm: f64, low: f64, high: f64) -> String {
    format_in(&LENGTH_UNITS, mm, low, high)
}

/// An area of `mm2` with its range `[low, high]` (all in mm²), e.g.
/// "0.25 m² (0.20–0.30 m²)"; see the module doc for the rule.
pub fn format_area(mm2: f64, low: f64, high: f64) -> String {
    format_in(&AREA_UNITS, mm2, low, high)
}

fn format_in(units: &[NamedUnit], value: f64, low: f64, high: f64) -> String {
    if ![value, low, high].iter().all(|v| v.is_finite()) {
        return "—".to_string();
    }
    let mut shown = None;
    for &(symbol, size) in units {
        let rounded = Rounded::new(value / size, low / size, high / size);
        let fits = rounded.value().abs() < 1000.0;
        shown = Some((rounded, symbol));
        if fits {
            break;
        }
    }
    let (r, unit) = shown.expect("every unit family has units");
    if r.low == r.value && r.high == r.value {
        format!("{} {unit}", r.text(r.value))
    } else {
        format!("{} {unit} ({}–{} {unit})", r.text(r.value), r.text(r.low), r.text(r.high))
    }
}

/// A value and its range rounded to a common last digit: each is a whole
/// number of steps of `10^exp`.
#[derive(Debug, PartialEq)]
struct Rounded {
    exp: i32,
    value: f64,
    low: f64,
    high: f64,
}

impl Rounded {
    fn new(value: f64, low: f64, high: f64) -> Rounded {
        let cap = significant_digit_exp(value);
        let mut exp = cap.max(range_digit_exp(low, high)).unwrap_or(0);
        // Rounding 999.7 to three digits gives 1000, a fourth digit: one step coarser.
        if Some(exp) == cap && steps(value, exp).round().abs() >= 1000.0 {
            exp += 1;
        }
        let count = |x: f64| steps(x, exp).round() + 0.0; // + 0.0 turns −0 into 0
        Rounded { exp, value: count(value), low: count(low), high: count(high) }
    }

    /// The rounded value in the unit it was rounded in.
    fn value(&self) -> f64 {
        from_steps(self.value, self.exp)
    }

    fn text(&self, count: f64) -> String {
        let decimals = (-self.exp).max(0) as usize;
        format!("{:.*}", decimals, from_steps(count, self.exp))
    }
}

/// The exponent of the third significant digit of `value` (none for 0).
fn significant_digit_exp(value: f64) -> Option<i32> {
    (value != 0.0).then(|| decade(value.abs()).0 - 2)
}

/// The exponent of the last digit the range's half-width supports (none for
/// a range of no width): its first digit, or its second when the first is 1 or 2.
fn range_digit_exp(low: f64, high: f64) -> Option<i32> {
    let half = (high - low).abs() / 2.0;
    (half > 0.0).then(|| {
        let (exp, leading) = decade(half);
        if leading < 3.0 { exp - 1 } else { exp }
    })
}

/// `x > 0` as `(e, m)` with `x = m · 10^e` and `1 ≤ m < 10`.
fn decade(x: f64) -> (i32, f64) {
    let mut exp = x.log10().floor() as i32;
    let mut mantissa = x / 10f64.powi(exp);
    // log10 can be off by one ulp next to a power of ten.
    if mantissa >= 10.0 {
        exp += 1;
        mantissa /= 10.0;
    } else if mantissa < 1.0 {
        exp -= 1;
        mantissa *= 10.0;
    }
    (exp, mantissa)
}

/// `x` in steps of `10^exp`, multiplying by the exact power of ten where the
/// step is below 1 (dividing by 0.01 is not exact; multiplying by 100 is
/// for the short decimals people draw with).
fn steps(x: f64, exp: i32) -> f64 {
    if exp >= 0 { x / 10f64.powi(exp) } else { x * 10f64.powi(-exp) }
}

fn from_steps(count: f64, exp: i32) -> f64 {
    if exp >= 0 { count * 10f64.powi(exp) } else { count / 10f64.powi(-exp) }
}

/// `v` with `digits` significant digits (at least none after the point).
pub fn format_sig(v: f64, digits: i32) -> String {
    if !v.is_finite() || v == 0.0 {
        return format!("{v}");
    }
    let magnitude = v.abs().log10().floor() as i32;
    let decimals = (digits - 1 - magnitude).max(0) as usize;
    format!("{v:.decimals$}")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn range_sets_the_last_digit() {
        assert_eq!(format_length(142.0, 128.0, 156.0), "142 mm (128–156 mm)");
        assert_eq!(format_length(0.35, 0.31, 0.39), "0.35 mm (0.31–0.39 mm)");
        // A half-width of 0.54 starts with 5: one significant digit.
        assert_eq!(format_length(10.0, 9.46, 10.54), "10.0 mm (9.5–10.5 mm)");
        // A half-width of 1.4 starts with 1: two significant digits.
        assert_eq!(format_length(23.31, 21.9, 24.7), "23.3 mm (21.9–24.7 mm)");
    }

    #[test]
    fn never_more_than_three_significant_digits() {
        assert_eq!(format_length(142.37, 142.37, 142.37), "142 mm");
        assert_eq!(format_length(0.34567, 0.34567, 0.34567), "0.346 mm");
        // A narrow range that rounds to the value is left out.
        assert_eq!(format_length(142.0, 141.9, 142.1), "142 mm");
        assert_eq!(format_length(142.0, 141.0, 143.4), "142 mm (141–143 mm)");
    }

    #[test]
    fn unit_is_the_smallest_that_keeps_the_value_below_1000() {
        assert_eq!(format_length(999.0, 999.0, 999.0), "999 mm");
        assert_eq!(format_length(1420.0, 1280.0, 1560.0), "142 cm (128–156 cm)");
        assert_eq!(format_length(14_200.0, 12_800.0, 15_600.0), "14.2 m (12.8–15.6 m)");
        // 999.7 mm would round to a four-digit "1000 mm".
        assert_eq!(format_length(999.7, 999.7, 999.7), "100 cm");
    }

    #[test]
    fn areas_use_square_units() {
        assert_eq!(format_area(0.25, 0.25, 0.25), "0.250 mm²");
        assert_eq!(format_area(850.0, 800.0, 900.0), "850 mm² (800–900 mm²)");
        assert_eq!(format_area(2500.0, 2500.0, 2500.0), "25.0 cm²");
        assert_eq!(format_area(1.42e6, 1.42e6, 1.42e6), "1.42 m²");
        assert_eq!(format_area(250_000.0, 200_000.0, 300_000.0), "0.25 m² (0.20–0.30 m²)");
    }

    #[test]
    fn zero_and_non_finite() {
        assert_eq!(format_length(0.0, 0.0, 0.0), "0 mm");
        assert_eq!(format_length(f64::NAN, 1.0, 2.0), "—");
        assert_eq!(format_area(1.0, 0.5, f64::INFINITY), "—");
    }

    #[test]
    fn decade_splits_exactly_at_powers_of_ten() {
        assert_eq!(decade(1000.0), (3, 1.0));
        assert_eq!(decade(0.001).0, -3);
        assert_eq!(decade(9.99).0, 0);
    }
}
