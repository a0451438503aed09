//! How far to trust one photo's estimate: an interval that holds the truth
//! at a stated rate, and warnings when the photo is unlike what the model
//! was checked on.
//!
//! The interval comes from the photo's own patches, scaled by what
//! validation photos showed. A photo's estimate is the median of `n` patch
//! readings whose log spread is `s` (the interquartile range of their logs
//! over 1.349, a robust standard deviation), so its own standard error is
//! about `s / √n`. On the validation photos the error `ln(truth /
//! estimate)` in units of that standard error has quantiles that also carry
//! what the spread misses (the texture's bias, shared by all of a photo's
//! patches); [`Reliability`] keeps them, and the interval for a new photo is
//! its estimate times `exp(q · s / √n)` at the lower and upper quantile.
//! Where the model has none, the interval is the patches' quartiles and the
//! estimate says it is uncalibrated.

use super::Estimate;
use crate::stats::quantile;
use serde::{Deserialize, Serialize};

/// The share of photos the interval is made to hold the truth for.
pub const COVERAGE: f64 = 0.8;

/// Fewest validation photos a reliability is fitted from.
pub const MIN_PHOTOS: usize = 8;

/// What validation photos showed about a model's photo estimates.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Reliability {
    /// Photos it was fitted on.
    pub photos: usize,
    /// The interval's target coverage (0–1).
    pub coverage: f64,
    /// Lower and upper quantile of `ln(truth / estimate)` over the photo's
    /// standard error `s / √n`, at `(1 − coverage) / 2` and `(1 + coverage) / 2`.
    pub lower: f64,
    pub upper: f64,
    /// The largest log spread `s` of a validation photo's patches, at its
    /// 95th percentile: a photo beyond it is unlike the validation photos.
    pub spread_p95: f64,
    /// Patches per photo when it was fitted.
    pub patches: usize,
}

/// One validation photo's outcome.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Outcome {
    pub estimate: f64,
    pub truth: f64,
    /// Log spread `s` of its patch readings.
    pub spread: f64,
    pub patches: usize,
}

impl Outcome {
    /// The outcome of `estimate` on a photo whose scale is `truth`.
    pub fn of(estimate: &Estimate, truth: f64) -> Outcome {
        Outcome { estimate: estimate.px_per_mm, truth, spread: log_spread(estimate), patches: estimate.patches }
    }

    fn standard_error(&self) -> f64 {
        standard_error(self.spread, self.patches)
    }
}

/// A floor on the log spread, so that a photo whose patches all agree
/// (a tiny or very uniform one) still gets an interval.
const MIN_SPREAD: f64 = 0.01;

/// The standard error `s / √n` of a median of `patches` readings whose log
/// spread is `spread`.
fn standard_error(spread: f64, patches: usize) -> f64 {
    spread.max(MIN_SPREAD) / (patches.max(1) as f64).sqrt()
}

/// The robust standard deviation of the logs of a photo's patch readings.
pub fn log_spread(e: &Estimate) -> f64 {
    let mut logs: Vec<f64> =
        e.per_patch.iter().map(|p| f64::from(p.px_per_mm).ln()).filter(|v| v.is_finite()).collect();
    logs.sort_by(f64::total_cmp);
    match (quantile(&logs, 0.25), quantile(&logs, 0.75)) {
        (Some(a), Some(b)) => (b - a) / 1.349,
        _ => 0.0,
    }
}

impl Reliability {
    /// Fitted to validation photos' outcomes; `None` below [`MIN_PHOTOS`].
    pub fn fit(outcomes: &[Outcome], coverage: f64) -> Option<Reliability> {
        let usable: Vec<&Outcome> =
            outcomes.iter().filter(|o| o.estimate > 0.0 && o.truth > 0.0 && o.spread.is_finite()).collect();
        if usable.len() < MIN_PHOTOS {
            return None;
        }
        let mut t: Vec<f64> = usable.iter().map(|o| (o.truth / o.estimate).ln() / o.standard_error()).collect();
        t.sort_by(f64::total_cmp);
        let mut spreads: Vec<f64> = usable.iter().map(|o| o.spread).collect();
        spreads.sort_by(f64::total_cmp);
        let mut patches: Vec<f64> = usable.iter().map(|o| o.patches as f64).collect();
        patches.sort_by(f64::total_cmp);
        Some(Reliability {
            photos: usable.len(),
            coverage,
            lower: quantile(&t, (1.0 - coverage) / 2.0)?,
            upper: quantile(&t, (1.0 + coverage) / 2.0)?,
            spread_p95: quantile(&spreads, 0.95)?,
            patches: quantile(&patches, 0.5)?.round() as usize,
        })
    }

    pub fn check(&self) -> Result<(), String> {
        let finite = [self.coverage, self.lower, self.upper, self.spread_p95].iter().all(|v| v.is_finite());
        if !finite || self.lower > self.upper || !(0.0..1.0).contains(&self.coverage) || self.spread_p95 < 0.0 {
            return Err(format!("reliability {self:?} is not an interval's calibration"));
        }
        Ok(())
    }
}

/// An estimate's interval and warnings.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Confidence {
    /// Lower and upper px/mm.
    pub interval: [f64; 2],
    /// The share of photos like the validation ones whose truth it holds,
    /// when calibrated; `None`: the patches' quartiles, uncalibrated.
    pub coverage: Option<f64>,
    pub warnings: Vec<String>,
}

/// What a model says about where it can be trusted.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ModelLimits<'a> {
    /// Smallest and largest training label, px/mm.
    pub scale_range: [f64; 2],
    pub reliability: Option<&'a Reliability>,
}

/// The interval and warnings of `e`, from a model with `limits`, for an
/// estimate that asked for `wanted` patches.
pub fn judge(e: &Estimate, limits: ModelLimits, wanted: usize) -> Confidence {
    let spread = log_spread(e);
    let mut warnings = Vec::new();
    let [lo, hi] = limits.scale_range;
    // A tenth beyond the training labels: patches' own zoom and the
    // calibration move readings a little past them without extrapolating.
    if e.px_per_mm < lo / 1.1 || e.px_per_mm > hi * 1.1 {
        warnings.push(format!(
            "{:.3} px/mm is outside the {lo:.3}–{hi:.3} px/mm the model was trained on: the photo is closer or \
             farther than any training photo, or not the surface it was trained on",
            e.px_per_mm
        ));
    }
    if e.patches < wanted.min(50).div_ceil(2) {
        warnings.push(format!(
            "only {} of the {wanted} patches asked for fit outside the shapes and markers: the estimate rests on \
             little texture",
            e.patches
        ));
    }
    let (interval, coverage) = match limits.reliability {
        Some(r) => {
            if spread > r.spread_p95 {
                warnings.push(format!(
                    "the patches disagree more than on 95 % of the validation photos (log spread {spread:.3} against \
                     {:.3}): the surface may be unlike the training photos",
                    r.spread_p95
                ));
            }
            let se = standard_error(spread, e.patches);
            ([e.px_per_mm * (r.lower * se).exp(), e.px_per_mm * (r.upper * se).exp()], Some(r.coverage))
        }
        None => {
            warnings.push(
                "the model has no calibrated interval (run `lise calibrate` on its dataset); the range shown is the \
                 patches' quartiles"
                    .into(),
            );
            ([e.p25, e.p75], None)
        }
    };
    Confidence { interval, coverage, warnings }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::estimate::PatchEstimate;
    use crate::geometry::Point;
    use crate::patches::Patch;

    fn estimate_of(readings: &[f32]) -> Estimate {
        let patch = Patch { centre: Point::new(0.0, 0.0), angle_rad: 0.0, size_px: 10.0 };
        let per_patch: Vec<PatchEstimate> = readings.iter().map(|&r| PatchEstimate { patch, px_per_mm: r }).collect();
        let values: Vec<f64> = readings.iter().map(|&r| f64::from(r)).collect();
        let s = crate::stats::spread(&values).unwrap();
        Estimate {
            px_per_mm: s.median,
            mean: s.mean,
            p25: s.p25,
            p75: s.p75,
            trimmed_mean: s.median,
            patches: readings.len(),
            per_patch,
        }
    }

    #[test]
    fn the_fitted_interval_holds_the_validation_truths_at_its_rate() {
        // Forty photos whose errors are 2 % · k for k = −20…19, all with the same spread.
        let outcomes: Vec<Outcome> = (-20..20)
            .map(|k| Outcome { estimate: 5.0, truth: 5.0 * (0.02 * k as f64).exp(), spread: 0.2, patches: 25 })
            .collect();
        let r = Reliability::fit(&outcomes, 0.8).unwrap();
        assert_eq!(r.photos, 40);
        let held = outcomes
            .iter()
            .filter(|o| {
                let se = o.standard_error();
                let (lo, hi) = (o.estimate * (r.lower * se).exp(), o.estimate * (r.upper * se).exp());
                lo <= o.truth && o.truth <= hi
            })
            .count();
        assert!((31..=34).contains(&held), "{held} of 40");
        assert!(Reliability::fit(&outcomes[..5], 0.8).is_none(), "too few photos");
        assert!(r.check().is_ok());
    }

    #[test]
    fn an_estimate_gets_a_calibrated_interval_and_warnings_when_out_of_range() {
        let e = estimate_of(&[3.9, 4.0, 4.1, 4.0, 4.2, 3.8, 4.0, 4.05, 3.95]);
        let r = Reliability { photos: 30, coverage: 0.8, lower: -2.0, upper: 1.0, spread_p95: 0.5, patches: 9 };
        let limits = ModelLimits { scale_range: [2.0, 10.0], reliability: Some(&r) };
        let c = judge(&e, limits, 9);
        assert!(c.warnings.is_empty(), "{:?}", c.warnings);
        assert!(c.interval[0] < 4.0 && 4.0 < c.interval[1], "{:?}", c.interval);
        assert!(4.0 - c.interval[0] > c.interval[1] - 4.0, "the lower quantile is twice as far");
        assert_eq!(c.coverage, Some(0.8));
        let far = judge(&e, ModelLimits { scale_range: [0.5, 2.5], ..limits }, 9);
        assert!(far.warnings[0].contains("outside the 0.500–2.500 px/mm"), "{:?}", far.warnings);
        let few = judge(&e, limits, 50);
        assert!(few.warnings.iter().any(|w| w.contains("only 9 of the 50 patches")), "{:?}", few.warnings);
    }

    #[test]
    fn disagreeing_patches_and_an_uncalibrated_model_are_said() {
        let e = estimate_of(&[1.0, 2.0, 4.0, 8.0, 3.0, 6.0]);
        let r = Reliability { photos: 30, coverage: 0.8, lower: -1.0, upper: 1.0, spread_p95: 0.1, patches: 6 };
        let c = judge(&e, ModelLimits { scale_range: [0.5, 10.0], reliability: Some(&r) }, 6);
        assert!(c.warnings.iter().any(|w| w.contains("disagree")), "{:?}", c.warnings);
        let u = judge(&e, ModelLimits { scale_range: [0.5, 10.0], reliability: None }, 6);
        assert_eq!((u.interval, u.coverage), ([e.p25, e.p75], None));
        assert!(u.warnings.iter().any(|w| w.contains("no calibrated interval")));
    }
}
