//! The spread of the texture patches' estimates as equal-width bins, for
//! the small bar chart under the texture estimate: a single figure with a
//! range hides whether the patches agree or fall into two camps.

/// Bin counts over `[lo, hi]`, each bin `(hi - lo) / counts.len()` wide.
#[derive(Debug, Clone, PartialEq)]
pub struct Histogram {
    pub lo: f64,
    pub hi: f64,
    pub counts: Vec<usize>,
}

/// How many bins suit `n` values: about √n, between 4 and 16 (50 patches
/// give 8).
pub fn bin_count(n: usize) -> usize {
    ((n as f64).sqrt().ceil() as usize).clamp(4, 16)
}

/// The histogram of the finite values in `values`, in [`bin_count`] bins
/// from the least to the greatest; `None` without any. When all are equal
/// the range is widened a little around them so the bars still have width.
pub fn histogram(values: &[f64]) -> Option<Histogram> {
    let finite: Vec<f64> = values.iter().copied().filter(|v| v.is_finite()).collect();
    let (mut lo, mut hi) = finite.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), &v| (l.min(v), h.max(v)));
    if finite.is_empty() {
        return None;
    }
    if hi - lo <= f64::EPSILON * hi.abs().max(1.0) {
        let pad = (hi.abs() * 0.01).max(1e-6);
        (lo, hi) = (lo - pad, hi + pad);
    }
    let mut counts = vec![0; bin_count(finite.len())];
    let n = counts.len();
    for v in finite {
        let i = (((v - lo) / (hi - lo)) * n as f64).floor() as usize;
        counts[i.min(n - 1)] += 1;
    }
    Some(Histogram { lo, hi, counts })
}

impl Histogram {
    /// Where `v` lies along the axis, 0 at `lo` and 1 at `hi` (clamped).
    pub fn position(&self, v: f64) -> f64 {
        ((v - self.lo) / (self.hi - self.lo)).clamp(0.0, 1.0)
    }

    /// The counts as a comma-separated list, as the page exposes them.
    pub fn counts_text(&self) -> String {
        self.counts.iter().map(|c| c.to_string()).collect::<Vec<_>>().join(",")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_value_lands_in_one_bin_the_greatest_in_the_last() {
        let values: Vec<f64> = (0..50).map(|i| 2.0 + f64::from(i) * 0.02).collect();
        let h = histogram(&values).unwrap();
        assert_eq!(h.counts.len(), 8);
        assert_eq!(h.counts.iter().sum::<usize>(), 50);
        assert_eq!((h.lo, h.hi), (2.0, 2.0 + 49.0 * 0.02));
        assert!(h.counts[7] >= 1);
        assert_eq!(h.counts_text().split(',').count(), 8);
    }

    #[test]
    fn two_camps_show_as_two_peaks() {
        let mut values = vec![2.0; 20];
        values.extend(vec![4.0; 30]);
        let h = histogram(&values).unwrap();
        assert_eq!(h.counts[0], 20);
        assert_eq!(h.counts[7], 30);
        assert_eq!(h.counts[1..7].iter().sum::<usize>(), 0);
        assert_eq!(h.position(3.0), 0.5);
        assert_eq!(h.position(9.0), 1.0);
    }

    #[test]
    fn equal_or_missing_values_are_handled() {
        assert_eq!(histogram(&[]), None);
        assert_eq!(histogram(&[f64::NAN]), None);
        let h = histogram(&[3.0, 3.0, 3.0]).unwrap();
        assert!(h.lo < 3.0 && h.hi > 3.0);
        assert_eq!(h.counts.iter().sum::<usize>(), 3);
        assert_eq!(bin_count(1), 4);
        assert_eq!(bin_count(10_000), 16);
    }
}
