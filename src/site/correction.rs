//! The quick correction: one factor on a model's output for a structure,
//! the median of label / prediction over the structure's examples (as
//! `lise calibrate` fits a model's output scale), and the check that earns
//! it its place: each photo in turn is read with the factor fitted on the
//! others, and the factor is used only if those held-out readings beat the
//! model's own.

use serde::{Deserialize, Serialize};

/// Photos needed before a correction can be checked on one it was not fitted on.
pub const MIN_PHOTOS: usize = 2;
/// The largest correction either way: beyond it the model has not learnt
/// the structure's scales, and only training on them helps.
pub const MAX_FACTOR: f64 = 2.0;

/// One photo's examples as a model read them.
#[derive(Debug, Clone, PartialEq)]
pub struct PhotoReadings {
    pub photo: String,
    /// The truth of each example, px/mm.
    pub labels: Vec<f64>,
    /// The model's reading of each, px/mm, in the same order.
    pub predicted: Vec<f64>,
}

impl PhotoReadings {
    /// The photo's error, %: how far its reading is from its truth.
    pub fn error(&self) -> Option<f64> {
        self.relative_reading().map(|r| 100.0 * (r - 1.0).abs())
    }

    /// The photo's reading relative to its truth: the median of
    /// prediction / label over its examples (1 when it reads right).
    fn relative_reading(&self) -> Option<f64> {
        let mut r: Vec<f64> = pairs(&self.predicted, &self.labels).map(|(p, l)| p / l).collect();
        r.sort_by(f64::total_cmp);
        crate::stats::quantile(&r, 0.5)
    }
}

/// Whether a correction should be used.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Verdict {
    /// It beat the model on photos it was not fitted on.
    Better,
    /// It did not: the model reads this structure as well without it.
    NotBetter,
    /// Too few photos to check it on one it was not fitted on.
    TooFew,
}

/// A structure's correction and how it was earned.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Correction {
    /// What the model's readings are multiplied by.
    pub factor: f64,
    pub photos: usize,
    pub examples: usize,
    /// The 10th and 90th percentiles of the photos' own factors.
    pub spread: [f64; 2],
    /// Mean per-photo error of the model as it is, %.
    pub error_before: f64,
    /// Mean per-photo error with the factor fitted on the other photos, %;
    /// none with fewer than [`MIN_PHOTOS`].
    pub error_after: Option<f64>,
    pub verdict: Verdict,
}

/// Why no correction could be fitted.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CorrectionError {
    #[error("no examples to calibrate on: take photos of the structure with the marker in them")]
    NoExamples,
    #[error(
        "the model reads this structure {times:.2}× too {way} (from {photos} photos): a correction goes up to \
         {MAX_FACTOR}×, so the model has not learnt these scales; tune it on the structure's photos instead"
    )]
    TooFar { times: f64, way: &'static str, photos: usize },
}

/// `label / prediction`'s median over usable pairs: the factor that makes
/// the median example read right.
pub fn correction_factor(predicted: &[f64], labels: &[f64]) -> Option<f64> {
    let mut ratios: Vec<f64> = pairs(predicted, labels).map(|(p, l)| l / p).collect();
    ratios.sort_by(f64::total_cmp);
    crate::stats::quantile(&ratios, 0.5)
}

fn pairs<'a>(predicted: &'a [f64], labels: &'a [f64]) -> impl Iterator<Item = (f64, f64)> + 'a {
    predicted
        .iter()
        .zip(labels)
        .map(|(&p, &l)| (p, l))
        .filter(|(p, l)| p.is_finite() && *p > 0.0 && l.is_finite() && *l > 0.0)
}

impl Correction {
    /// The correction `readings` give, checked photo by photo.
    pub fn fit(readings: &[PhotoReadings]) -> Result<Correction, CorrectionError> {
        let photos: Vec<&PhotoReadings> = readings.iter().filter(|r| r.relative_reading().is_some()).collect();
        let all = |except: Option<usize>| {
            let (mut p, mut l) = (Vec::new(), Vec::new());
            for (_, r) in photos.iter().enumerate().filter(|(i, _)| Some(*i) != except) {
                p.extend_from_slice(&r.predicted);
                l.extend_from_slice(&r.labels);
            }
            (p, l)
        };
        let (predicted, labels) = all(None);
        let factor = correction_factor(&predicted, &labels).ok_or(CorrectionError::NoExamples)?;
        if !(1.0 / MAX_FACTOR..=MAX_FACTOR).contains(&factor) {
            let (way, times) = if factor > 1.0 { ("low", factor) } else { ("high", 1.0 / factor) };
            return Err(CorrectionError::TooFar { times, way, photos: photos.len() });
        }
        let relative: Vec<f64> = photos.iter().filter_map(|r| r.relative_reading()).collect();
        let error = |f: f64, rel: f64| 100.0 * (f * rel - 1.0).abs();
        let error_before = relative.iter().map(|&r| error(1.0, r)).sum::<f64>() / relative.len() as f64;
        let error_after = (photos.len() >= MIN_PHOTOS).then(|| {
            let held_out = (0..photos.len()).map(|k| {
                let (p, l) = all(Some(k));
                error(correction_factor(&p, &l).unwrap_or(1.0), relative[k])
            });
            held_out.sum::<f64>() / photos.len() as f64
        });
        let mut own: Vec<f64> = relative.iter().map(|r| 1.0 / r).collect();
        own.sort_by(f64::total_cmp);
        let q = |p| crate::stats::quantile(&own, p).unwrap_or(factor);
        let verdict = match error_after {
            None => Verdict::TooFew,
            Some(after) if after < error_before => Verdict::Better,
            Some(_) => Verdict::NotBetter,
        };
        Ok(Correction {
            factor,
            photos: photos.len(),
            examples: labels.len(),
            spread: [q(0.1), q(0.9)],
            error_before,
            error_after,
            verdict,
        })
    }

    pub fn is_used(&self) -> bool {
        self.verdict == Verdict::Better
    }

    /// How the model reads the structure, in words: "reads 14 % high".
    pub fn reading(&self) -> String {
        let off = 100.0 * (1.0 / self.factor - 1.0);
        if off.abs() < 0.05 {
            "reads right".into()
        } else {
            format!("reads {:.0} % {}", off.abs(), if off > 0.0 { "high" } else { "low" })
        }
    }

    /// The sentence the app shows for it.
    pub fn summary(&self) -> String {
        let photos = if self.photos == 1 { "1 photo".to_owned() } else { format!("{} photos", self.photos) };
        match (self.verdict, self.error_after) {
            (Verdict::Better, Some(after)) => format!(
                "Texture {} on this structure: corrected ×{:.3} from {photos} ({} examples); on each photo left out \
                 in turn the error falls from {:.1} % to {:.1} %.",
                self.reading(),
                self.factor,
                self.examples,
                self.error_before,
                after
            ),
            (Verdict::NotBetter, Some(after)) => format!(
                "Texture {} on this structure, but a correction from {photos} did not read the photos left out in \
                 turn better ({:.1} % against the model's {:.1} %): the model is used as it is.",
                self.reading(),
                after,
                self.error_before
            ),
            _ => format!(
                "Texture {} on this structure, from {photos}: take at least {MIN_PHOTOS} photos with the marker to \
                 check a correction on a photo it was not fitted on; the model is used as it is.",
                self.reading()
            ),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A photo whose examples the model reads `reading` times their truth,
    /// with a little scatter.
    fn photo(name: &str, truth: f64, reading: f64) -> PhotoReadings {
        let labels: Vec<f64> = (0..11).map(|i| truth * (1.0 + 0.01 * f64::from(i - 5))).collect();
        let predicted =
            labels.iter().enumerate().map(|(i, l)| l * reading * (1.0 + 0.02 * ((i % 3) as f64 - 1.0))).collect();
        PhotoReadings { photo: name.into(), labels, predicted }
    }

    #[test]
    fn a_model_that_reads_a_structure_high_is_corrected_and_the_correction_is_earned() {
        let readings = [photo("a", 3.0, 1.15), photo("b", 5.0, 1.13), photo("c", 4.0, 1.16)];
        let c = Correction::fit(&readings).unwrap();
        assert!((c.factor - 1.0 / 1.15).abs() < 0.01, "{c:?}");
        assert_eq!((c.photos, c.examples), (3, 33));
        assert_eq!(c.verdict, Verdict::Better);
        assert!(c.error_before > 12.0 && c.error_after.unwrap() < 2.0, "{c:?}");
        assert!(c.spread[0] <= c.factor && c.factor <= c.spread[1]);
        assert_eq!(c.reading(), "reads 15 % high");
        assert!(
            c.summary().starts_with("Texture reads 15 % high on this structure: corrected ×0.870 from 3 photos"),
            "{}",
            c.summary()
        );
    }

    #[test]
    fn a_correction_that_does_not_beat_the_model_on_held_out_photos_is_not_used() {
        // Right on average, scattered either way: no factor helps a photo it was not fitted on.
        let readings = [photo("a", 3.0, 1.10), photo("b", 3.0, 0.91), photo("c", 3.0, 1.0)];
        let c = Correction::fit(&readings).unwrap();
        assert_eq!(c.verdict, Verdict::NotBetter, "{c:?}");
        assert!(!c.is_used());
        assert!(c.summary().contains("the model is used as it is"), "{}", c.summary());
    }

    #[test]
    fn one_photo_cannot_earn_a_correction_and_a_far_one_is_refused() {
        let c = Correction::fit(&[photo("a", 3.0, 1.2)]).unwrap();
        assert_eq!((c.verdict, c.error_after), (Verdict::TooFew, None));
        let far = Correction::fit(&[photo("a", 3.0, 2.6), photo("b", 3.0, 2.4)]).unwrap_err();
        assert!(far.to_string().contains("2.50× too high"), "{far}");
        assert_eq!(Correction::fit(&[]), Err(CorrectionError::NoExamples));
    }

    #[test]
    fn the_factor_is_the_median_of_label_over_prediction_skipping_unusable_pairs() {
        let f = correction_factor(&[1.0, 2.0, f64::NAN, 0.0, 4.0], &[2.0, 2.0, 1.0, 1.0, 2.0]).unwrap();
        assert_eq!(f, 1.0);
        assert_eq!(correction_factor(&[], &[]), None);
    }
}
