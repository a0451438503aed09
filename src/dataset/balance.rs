//! Balancing the patches over the range of image scales.
//!
//! The photos' scales (px/mm) are binned into a histogram over their range
//! (10 bins by default, as the method's authors do): bins of equal ratio by
//! default, or of equal width as the authors' were (see [`BinSpacing`]),
//! and every non-empty bin gets the same number of patches, shared as evenly
//! as possible among its photos: a photo alone in its bin gives as many
//! patches as a whole crowded bin. So the network sees every part of the
//! scale range equally often, and a loss that favours the common scales
//! gains nothing. (The authors' own version weighted photos by their bin's
//! count, which their notes say leaves the bins unequal; here the per-bin
//! totals are equal by construction.)

use rand::SeedableRng;
use rand::seq::SliceRandom;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use std::fmt;

use super::Split;

/// How the bins divide the range of scales.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "snake_case")]
pub enum BinSpacing {
    /// Bins of equal ratio (equal width in ln px/mm). The network's error is
    /// a ratio (its loss is in log units), so every bin then asks for the
    /// same relative precision: at 0.5–2.5 px/mm equal-width bins give the
    /// 0.4–0.6 px/mm bin as many patches as the 2.4–2.6 one although it is
    /// five times wider in ratio, and the low scales are learnt worst.
    #[default]
    Log,
    /// Bins of equal width in px/mm, as the method's authors binned.
    Linear,
}

impl BinSpacing {
    /// What manifests written before there was a choice used.
    pub fn linear() -> Self {
        BinSpacing::Linear
    }
}

/// Bins over a range of scales.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ScaleBins {
    /// `bins + 1` ascending edges in px/mm; the last bin includes its upper edge.
    pub edges: Vec<f64>,
}

impl ScaleBins {
    /// `bins` bins spanning the smallest to the largest of `scales`, spaced
    /// as `spacing` says (equal width where a scale is not positive).
    pub fn spanning(scales: &[f64], bins: usize, spacing: BinSpacing) -> ScaleBins {
        let lo = scales.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = scales.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let (lo, hi) = if lo.is_finite() { (lo, hi) } else { (0.0, 0.0) };
        let bins = bins.max(1);
        let at = |t: f64| match spacing {
            BinSpacing::Log if lo > 0.0 => lo * (hi / lo).powf(t),
            _ => lo + (hi - lo) * t,
        };
        let edges = (0..=bins).map(|i| if i == bins { hi } else { at(i as f64 / bins as f64) }).collect();
        ScaleBins { edges }
    }

    pub fn count(&self) -> usize {
        self.edges.len() - 1
    }

    /// The bin holding `scale` (values beyond the range go to the end bins).
    pub fn bin_of(&self, scale: f64) -> usize {
        let (lo, hi) = (self.edges[0], self.edges[self.count()]);
        if hi <= lo {
            return 0;
        }
        // The inner edges at or below `scale`: bins of any spacing.
        self.edges[1..self.count()].partition_point(|&edge| edge <= scale)
    }

    /// How many of `scales` fall in each bin.
    pub fn histogram(&self, scales: impl IntoIterator<Item = f64>) -> Vec<usize> {
        let mut h = vec![0; self.count()];
        for s in scales {
            h[self.bin_of(s)] += 1;
        }
        h
    }
}

/// `total` split among `members` as evenly as possible: each gets
/// `total / members`, and a seeded choice of `total % members` of them one more.
pub fn even_shares(total: usize, members: usize, seed: u64) -> Vec<usize> {
    if members == 0 {
        return Vec::new();
    }
    let mut order: Vec<usize> = (0..members).collect();
    order.shuffle(&mut ChaCha8Rng::seed_from_u64(seed));
    let mut shares = vec![total / members; members];
    for &i in &order[..total % members] {
        shares[i] += 1;
    }
    shares
}

/// The histogram of one split before (photos per bin) and after (patches per bin).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SplitBalance {
    pub split: Split,
    pub photos_per_bin: Vec<usize>,
    pub patches_per_bin: Vec<usize>,
}

/// The balance of every split over the same bins.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BalanceReport {
    pub bins: ScaleBins,
    pub splits: Vec<SplitBalance>,
}

impl fmt::Display for BalanceReport {
    /// A table: one line per bin, photos (before) and patches (after) per split.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let heads: Vec<String> = self.splits.iter().map(|s| format!("{} photos → patches", s.split)).collect();
        let widths: Vec<usize> = heads.iter().map(|h| h.chars().count()).collect();
        write!(f, "{:>4}  {:>13}", "bin", "px/mm")?;
        for h in &heads {
            write!(f, "  {h}")?;
        }
        writeln!(f)?;
        let row = |f: &mut fmt::Formatter<'_>, bin: &str, range: &str, cells: Vec<(usize, usize)>| -> fmt::Result {
            write!(f, "{bin:>4}  {range:>13}")?;
            for ((photos, patches), w) in cells.into_iter().zip(&widths) {
                write!(f, "  {:>w$}", format!("{photos} → {patches}"))?;
            }
            writeln!(f)
        };
        for b in 0..self.bins.count() {
            let range = format!("{:.3}–{:.3}", self.bins.edges[b], self.bins.edges[b + 1]);
            row(
                f,
                &(b + 1).to_string(),
                &range,
                self.splits.iter().map(|s| (s.photos_per_bin[b], s.patches_per_bin[b])).collect(),
            )?;
        }
        let totals =
            self.splits.iter().map(|s| (s.photos_per_bin.iter().sum(), s.patches_per_bin.iter().sum())).collect();
        row(f, "all", "", totals)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bins_span_the_range_and_hold_their_ends() {
        let bins = ScaleBins::spanning(&[2.0, 3.0, 12.0], 10, BinSpacing::Linear);
        assert_eq!(bins.count(), 10);
        assert_eq!(bins.edges[0], 2.0);
        assert_eq!(bins.edges[10], 12.0);
        assert_eq!(bins.bin_of(2.0), 0);
        assert_eq!(bins.bin_of(12.0), 9);
        assert_eq!(bins.bin_of(3.0), 1);
        assert_eq!(bins.bin_of(2.999), 0);
        assert_eq!(bins.histogram([2.0, 3.0, 12.0, 11.9]), vec![1, 1, 0, 0, 0, 0, 0, 0, 0, 2]);
        // One scale only: everything in the first bin.
        let flat = ScaleBins::spanning(&[4.0, 4.0], 10, BinSpacing::Log);
        assert_eq!(flat.bin_of(4.0), 0);
    }

    #[test]
    fn log_bins_are_of_equal_ratio() {
        let bins = ScaleBins::spanning(&[0.5, 1.0, 8.0], 4, BinSpacing::Log);
        for (edge, want) in bins.edges.iter().zip([0.5, 1.0, 2.0, 4.0, 8.0]) {
            assert!((edge - want).abs() < 1e-12, "{:?}", bins.edges);
        }
        assert_eq!(bins.histogram([0.5, 0.99, 1.0, 3.9, 4.1, 8.0, 9.0]), vec![2, 1, 1, 3]);
        // A range reaching 0 cannot be spaced by ratio: equal widths instead.
        assert_eq!(ScaleBins::spanning(&[0.0, 4.0], 2, BinSpacing::Log).edges, vec![0.0, 2.0, 4.0]);
    }

    #[test]
    fn the_report_shows_photos_before_and_patches_after_per_bin() {
        let report = BalanceReport {
            bins: ScaleBins::spanning(&[1.0, 3.0], 2, BinSpacing::Linear),
            splits: vec![SplitBalance {
                split: Split::Train,
                photos_per_bin: vec![5, 1],
                patches_per_bin: vec![40, 40],
            }],
        };
        let text = report.to_string();
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines.len(), 4, "{text}");
        assert!(lines[0].ends_with("train photos → patches"));
        assert!(lines[1].contains("1.000–2.000") && lines[1].ends_with("5 → 40"), "{text}");
        assert!(lines[2].ends_with("1 → 40"), "{text}");
        assert!(lines[3].starts_with(" all") && lines[3].ends_with("6 → 80"), "{text}");
    }

    #[test]
    fn even_shares_add_up_and_differ_by_at_most_one() {
        for (total, n) in [(400, 3), (400, 400), (7, 10), (0, 4), (1000, 1)] {
            let s = even_shares(total, n, 11);
            assert_eq!(s.iter().sum::<usize>(), total);
            assert!(s.iter().max().unwrap() - s.iter().min().unwrap() <= 1, "{s:?}");
        }
        assert_eq!(even_shares(7, 10, 3), even_shares(7, 10, 3));
        assert!(even_shares(5, 0, 1).is_empty());
    }
}
