//! The centre and spread of a set of values: quantiles (the median among
//! them, robust to the few patches that catch a stain, a joint or a shadow),
//! the mean, the trimmed mean, the quartiles. Plain arithmetic that the
//! estimator, the scale across a photo, training and the reports share.

use serde::Serialize;

/// The centre and spread of a set of values.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Spread {
    pub median: f64,
    pub mean: f64,
    pub p25: f64,
    pub p75: f64,
    /// The mean of the middle 60 % ([`TRIMMED_SHARE`] left out at each end).
    pub trimmed_mean: f64,
}

/// The share of values the spread's trimmed mean leaves out at each end.
pub const TRIMMED_SHARE: f64 = 0.2;

/// The `p`-quantile (`0 ≤ p ≤ 1`) of values already sorted ascending, by
/// linear interpolation between order statistics (Hyndman and Fan's type 7,
/// the default of R and NumPy): at `h = (n − 1) p` it lies between the
/// values ranked `⌊h⌋` and `⌊h⌋ + 1`. Its `p = 0.5` is the usual median,
/// the mean of the two middle values for an even count. `None` when empty.
pub fn quantile(sorted: &[f64], p: f64) -> Option<f64> {
    let last = sorted.len().checked_sub(1)?;
    let h = last as f64 * p.clamp(0.0, 1.0);
    let lo = h.floor() as usize;
    let hi = (lo + 1).min(last);
    Some(sorted[lo] + (h - lo as f64) * (sorted[hi] - sorted[lo]))
}

/// The mean of values already sorted ascending once the lowest and the
/// highest `share` of them are left out (at least one value is kept).
pub fn trimmed_mean(sorted: &[f64], share: f64) -> Option<f64> {
    let n = sorted.len();
    let cut = ((n as f64 * share.clamp(0.0, 0.5)).floor() as usize).min(n.saturating_sub(1) / 2);
    let kept = sorted.get(cut..n - cut)?;
    (!kept.is_empty()).then(|| kept.iter().sum::<f64>() / kept.len() as f64)
}

/// Median, mean, quartiles (see [`quantile`]) and trimmed mean of `values`,
/// in any order, sorted once; `None` when there are none.
pub fn spread(values: &[f64]) -> Option<Spread> {
    let mut sorted = values.to_vec();
    sorted.sort_by(f64::total_cmp);
    Some(Spread {
        median: quantile(&sorted, 0.5)?,
        mean: sorted.iter().sum::<f64>() / sorted.len() as f64,
        p25: quantile(&sorted, 0.25)?,
        p75: quantile(&sorted, 0.75)?,
        trimmed_mean: trimmed_mean(&sorted, TRIMMED_SHARE)?,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() < 1e-12
    }

    #[test]
    fn an_odd_count_has_its_middle_value_as_median() {
        let s = spread(&[3.0, 1.0, 2.0, 5.0, 4.0]).unwrap();
        assert_eq!(s, Spread { median: 3.0, mean: 3.0, p25: 2.0, p75: 4.0, trimmed_mean: 3.0 });
        let s = spread(&[10.0, 1.0, 2.0]).unwrap();
        assert!(close(s.median, 2.0) && close(s.mean, 13.0 / 3.0) && close(s.p25, 1.5) && close(s.p75, 6.0), "{s:?}");
    }

    #[test]
    fn an_even_count_has_the_mean_of_the_middle_two_as_median() {
        let s = spread(&[4.0, 1.0, 3.0, 2.0]).unwrap();
        assert!(close(s.median, 2.5) && close(s.mean, 2.5) && close(s.p25, 1.75) && close(s.p75, 3.25), "{s:?}");
        let s = spread(&[1.0, 100.0]).unwrap();
        assert!(close(s.median, 50.5) && close(s.p25, 25.75) && close(s.p75, 75.25));
    }

    #[test]
    fn one_value_is_its_own_spread_and_none_has_none() {
        assert_eq!(spread(&[7.5]), Some(Spread { median: 7.5, mean: 7.5, p25: 7.5, p75: 7.5, trimmed_mean: 7.5 }));
        assert_eq!(spread(&[]), None);
        assert_eq!(quantile(&[], 0.5), None);
    }

    #[test]
    fn the_trimmed_mean_leaves_out_both_tails() {
        let v = [1.0, 2.0, 3.0, 4.0, 100.0];
        assert_eq!(trimmed_mean(&v, 0.2), Some(3.0));
        assert_eq!(trimmed_mean(&v, 0.0), Some(22.0));
        assert_eq!(trimmed_mean(&[5.0], 0.5), Some(5.0));
        assert_eq!(trimmed_mean(&[1.0, 3.0], 0.5), Some(2.0));
        assert_eq!(trimmed_mean(&[], 0.2), None);
    }

    #[test]
    fn quantiles_run_from_the_minimum_to_the_maximum() {
        let v = [1.0, 2.0, 4.0, 8.0];
        assert_eq!(quantile(&v, 0.0), Some(1.0));
        assert_eq!(quantile(&v, 1.0), Some(8.0));
        assert!(close(quantile(&v, 0.9).unwrap(), 6.8));
    }
}
