//! What the page and the analysis worker say to each other. Every message
//! is a plain object with a `kind`, one of [`Ask`]'s (page → worker) or of
//! [`Answer`]'s (worker → page), which both sides match.
//!
//! The page posts `{ id, kind: "analyse", file }` (a `File`, which the
//! structured clone passes without copying its bytes). The worker answers
//! with plain objects `{ id, kind, text, bitmap? }`: `kind` is `"progress"`
//! (text: a [`Stage`] name), `"done"` (text: an [`Analysis`] as JSON,
//! bitmap: a preview transferred, when the browser could make one) or
//! `"failed"` (text: the message for the user). The worker's loader
//! (`www/worker.js`) posts `{ kind: "ready" }` once the module runs.
//!
//! A texture estimate of the photo analysed last is asked for with
//! `{ id, kind: "estimate", photo, model, prefer, workers }` (`photo`: the analysis's
//! id; `model`: the model file's URL; `prefer`: `"auto"`, `"webgpu"` or `"cpu"`;
//! `workers`: `"auto"` or how many workers' copies of the network may read
//! its patches, this one included: see [`crate::inference::spread`]) and
//! stopped with `{ id, kind: "cancel" }`. Its answers are
//! `"estimate-progress"` (text: `done/total` patches), `"estimate-done"`
//! (text: a [`TextureEstimate`] as JSON) and `"estimate-failed"`. `{ id,
//! kind: "warm", model, prefer, workers }`, sent when a photo is shown, starts that
//! model before the button is pressed (or finds it started): `"warmed"`
//! (text: an [`EngineReady`] as JSON) or `"warm-failed"`.
//!
//! Models: `{ id, kind: "model-info", model, name, imported }` asks what the
//! model file at URL `model` is; `{ id, kind: "model-import", model, name,
//! bytes }` checks an imported file's bytes in full and keeps them under URL
//! `model`. Both are answered by `"model"` (text: a [`ModelInfo`] as JSON)
//! or `"model-failed"` (text: why, for the user).
//!
//! Calibration to a structure: `{ id, kind: "examples", file, markers,
//! marker_mm, model, name }` (`markers`: the record's [`FoundMarker`]s as
//! JSON) cuts a kept marker photo into examples for the model at `model`;
//! the answer is `"examples"` (text: a [`PhotoExamples`](crate::site::PhotoExamples)
//! as JSON, `bytes`: its pixels, transferred) or `"examples-failed"` (text:
//! why). `{ id, kind: "calibrate", model, prefer, sets, pixels }` (`sets`:
//! [`CalibrationSet`]s as JSON, `pixels`: an array of each set's pixels)
//! reads them with the model and fits the structure's correction:
//! `"calibrate-progress"` (text: `done/total` examples), then `"calibrated"`
//! (text: a [`Correction`](crate::site::Correction) as JSON) or
//! `"calibrate-failed"`.
//!
//! Tuning a model to a structure: `{ id, kind: "features", model, set,
//! pixels }` (`set`: one [`CalibrationSet`] as JSON, `pixels`: its pixels)
//! computes what the model's last layer reads of that photo's examples:
//! `"features"` (text: a [`PhotoFeatures`](crate::tune::PhotoFeatures)
//! as JSON, `bytes`: its rows, transferred) or `"features-failed"`. `{ id,
//! kind: "tune", model, name, structure, features, rows }` (`features`: the
//! photos' features as a JSON array, `rows`: an array of their rows' bytes)
//! fits the layer, checked on each photo left out in turn:
//! `"tune-progress"` (text: `done/total` fits), then `"tuned"` (text: a
//! [`TuneSummary`](crate::tune::TuneSummary) as JSON, `bytes`: the
//! tuned model file when it earned its use) or `"tune-failed"`.

use crate::geometry::Point;
use serde::{Deserialize, Serialize};

/// An enum of the names the protocol sends (a direction's message kinds, an
/// analysis's stages): each one's string, and the one a string names.
macro_rules! kinds {
    ($(#[$doc:meta])* $name:ident { $($(#[$vdoc:meta])* $variant:ident = $text:literal,)+ }) => {
        $(#[$doc])*
        #[derive(Debug, Clone, Copy, PartialEq, Eq)]
        pub enum $name {
            $($(#[$vdoc])* $variant,)+
        }

        impl $name {
            pub const ALL: &[$name] = &[$($name::$variant,)+];

            /// The string sent for it.
            pub const fn name(self) -> &'static str {
                match self {
                    $($name::$variant => $text,)+
                }
            }

            /// The one a string names, if any.
            pub fn from_name(text: &str) -> Option<$name> {
                $name::ALL.iter().copied().find(|k| k.name() == text)
            }
        }
    };
}

kinds! {
    /// What the page asks of the worker.
    Ask {
        /// Decode a photo and search it for markers.
        Analyse = "analyse",
        /// Estimate the texture scale of the photo analysed last.
        Estimate = "estimate",
        /// Stop the estimate under way.
        Cancel = "cancel",
        /// Start a model for the estimates to come, if it is not started.
        Warm = "warm",
        /// Describe the model file at a URL.
        ModelInfo = "model-info",
        /// Check an imported model file in full and keep it.
        ModelImport = "model-import",
        /// Cut a kept marker photo into examples for a model.
        Examples = "examples",
        /// Read a structure's examples with a model and fit its correction.
        Calibrate = "calibrate",
        /// Compute the features of one photo's examples for tuning a model.
        Features = "features",
        /// Tune a model's last layer on a structure's features.
        Tune = "tune",
        /// (To a helper worker, from the analysis worker.) Load a model and
        /// read batches of it from now on.
        HelperStart = "helper-start",
        /// (To a helper worker.) Keep this photo for the batches to come.
        HelperPhoto = "helper-photo",
        /// (To a helper worker.) Cut one batch of patches from the kept photo and read them.
        Predict = "predict",
    }
}

kinds! {
    /// What the worker tells the page.
    Answer {
        /// The worker's module runs and takes messages.
        Ready = "ready",
        Progress = "progress",
        Done = "done",
        Failed = "failed",
        EstimateProgress = "estimate-progress",
        EstimateDone = "estimate-done",
        EstimateFailed = "estimate-failed",
        Warmed = "warmed",
        WarmFailed = "warm-failed",
        Model = "model",
        ModelFailed = "model-failed",
        Examples = "examples",
        ExamplesFailed = "examples-failed",
        CalibrateProgress = "calibrate-progress",
        Calibrated = "calibrated",
        CalibrateFailed = "calibrate-failed",
        Features = "features",
        FeaturesFailed = "features-failed",
        TuneProgress = "tune-progress",
        Tuned = "tuned",
        TuneFailed = "tune-failed",
        HelperReady = "helper-ready",
        HelperFailed = "helper-failed",
        Predicted = "predicted",
        PredictFailed = "predict-failed",
    }
}

/// One marker found in the photo, as the page keeps it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FoundMarker {
    pub id: u32,
    pub dictionary: String,
    /// Outer corners in photo pixels (display orientation): TL, TR, BR, BL.
    pub corners: [Point; 4],
    pub quality: f64,
    pub corrected_bits: u32,
}

impl From<&crate::marker::Detection> for FoundMarker {
    fn from(d: &crate::marker::Detection) -> Self {
        FoundMarker {
            id: d.id,
            dictionary: d.dictionary.to_string(),
            corners: d.corners,
            quality: d.quality,
            corrected_bits: d.corrected_bits,
        }
    }
}

/// The outcome of decoding one photo and searching it for markers.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Analysis {
    /// Size of the decoded photo in display orientation, px.
    pub width: u32,
    pub height: u32,
    pub markers: Vec<FoundMarker>,
    pub decode_ms: f64,
    pub detect_ms: f64,
    /// Where the work ran: always "worker" (the page never decodes or
    /// searches a photo itself); kept in the record and shown to the tests
    /// as `data-ran-in`, which prove that the work left the page.
    pub ran_in: String,
}

kinds! {
    /// The steps of an analysis, reported as they start (the `text` of a
    /// `"progress"` answer).
    Stage {
        Reading = "reading",
        Decoding = "decoding",
        Detecting = "detecting",
    }
}

impl Stage {
    /// What the page shows while this step runs.
    pub fn label(self) -> &'static str {
        match self {
            Stage::Reading => "Reading the file…",
            Stage::Decoding => "Decoding the photo…",
            Stage::Detecting => "Looking for markers…",
        }
    }
}

/// A texture estimate as the page shows it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TextureEstimate {
    /// The median of the patch scales, px/mm.
    pub px_per_mm: f64,
    pub mean: f64,
    pub p25: f64,
    pub p75: f64,
    pub patches: usize,
    /// Lower and upper px/mm of the estimate's interval, and the share of
    /// photos like the model's validation ones it holds the truth for (none:
    /// the patches' quartiles, uncalibrated). Estimates kept from before
    /// the interval read as the quartiles.
    #[serde(default)]
    pub interval: Option<[f64; 2]>,
    #[serde(default)]
    pub coverage: Option<f64>,
    /// Where the photo is unlike what the model was checked on.
    #[serde(default)]
    pub warnings: Vec<String>,
    /// Each patch's centre (photo pixels), side and scale, for drawing.
    pub per_patch: Vec<[f64; 4]>,
    /// "webgpu" or "cpu".
    pub backend: String,
    /// Why the CPU ran although WebGPU was preferred.
    pub fallback: Option<String>,
    /// Workers whose copy of the network read patches (0 in estimates kept
    /// from before it was recorded).
    #[serde(default)]
    pub workers: usize,
    /// Wall time of the estimate, ms.
    pub ms: f64,
    /// The model that made it, as the page knew it when the estimate came
    /// back (the worker does not say); none in estimates kept from before.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub model: Option<UsedModel>,
    /// The structure's correction applied to it, if one was; every figure
    /// above is corrected already.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub correction: Option<AppliedCorrection>,
}

/// A structure's correction as a texture estimate carries it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AppliedCorrection {
    /// What the model's readings were multiplied by.
    pub factor: f64,
    /// The structure, as the inspector named it.
    pub structure: String,
    /// The model file it was fitted for.
    pub model: String,
    pub photos: usize,
    /// Mean per-photo error on the structure's photos left out in turn,
    /// before and after, %.
    pub error_before: f64,
    pub error_after: f64,
}

impl AppliedCorrection {
    /// The correction `c` of `structure` for `model`, if it earned its use.
    pub fn of(c: &crate::site::Correction, structure: &str, model: &str) -> Option<AppliedCorrection> {
        Some(AppliedCorrection {
            factor: c.factor,
            structure: structure.to_owned(),
            model: model.to_owned(),
            photos: c.photos,
            error_before: c.error_before,
            error_after: c.error_after.filter(|_| c.is_used())?,
        })
    }

    /// "corrected ×0.870 for “Bridge A12” (8 photos)".
    pub fn describe(&self) -> String {
        let photos = if self.photos == 1 { "1 photo".to_owned() } else { format!("{} photos", self.photos) };
        format!("corrected ×{:.3} for “{}” ({photos})", self.factor, self.structure)
    }
}

impl TextureEstimate {
    /// This estimate with `correction` applied (any earlier one undone first).
    pub fn corrected(self, correction: AppliedCorrection) -> TextureEstimate {
        let mut e = self.uncorrected();
        let k = correction.factor;
        e.scale_by(k);
        e.correction = Some(correction);
        e
    }

    /// This estimate as the model read it, without a structure's correction.
    pub fn uncorrected(mut self) -> TextureEstimate {
        if let Some(c) = self.correction.take() {
            self.scale_by(1.0 / c.factor);
        }
        self
    }

    fn scale_by(&mut self, k: f64) {
        for v in [&mut self.px_per_mm, &mut self.mean, &mut self.p25, &mut self.p75] {
            *v *= k;
        }
        if let Some([lo, hi]) = &mut self.interval {
            *lo *= k;
            *hi *= k;
        }
        for p in &mut self.per_patch {
            p[3] *= k;
        }
    }
}

/// One photo's examples as the page sends them to be read: the examples
/// (their pixels apart), the marker side the inspection uses now and its
/// ROIs, which examples must keep clear of.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CalibrationSet {
    pub examples: crate::site::PhotoExamples,
    pub marker_mm: f64,
    pub rois: Vec<crate::measure::Roi>,
}

/// A model started in the worker ahead of an estimate, for the photo shown.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EngineReady {
    /// The analysis id of the photo it was started for.
    pub photo: u32,
    /// The model file's URL.
    pub model: String,
    /// Where the estimates will run: "cpu" or "webgpu".
    pub backend: String,
    /// How long starting it took (reading the file, loading and checking
    /// it, the WebGPU warm-up); `None`: it was started already.
    pub started_ms: Option<f64>,
}

/// The model a texture estimate came from, kept with the estimate.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct UsedModel {
    /// The model file's name.
    pub name: String,
    pub imported: bool,
    /// Its error on held-out photos, in a line, as the model panel shows it.
    pub accuracy: String,
}

impl From<&ModelInfo> for UsedModel {
    fn from(m: &ModelInfo) -> Self {
        UsedModel { name: m.name.clone(), imported: m.imported, accuracy: m.accuracy.clone() }
    }
}

#[cfg(feature = "net")]
impl From<&crate::inference::ScaleEstimate> for TextureEstimate {
    fn from(s: &crate::inference::ScaleEstimate) -> Self {
        let e = &s.estimate;
        TextureEstimate {
            px_per_mm: e.px_per_mm,
            mean: e.mean,
            p25: e.p25,
            p75: e.p75,
            patches: e.patches,
            interval: Some(s.confidence.interval),
            coverage: s.confidence.coverage,
            warnings: s.confidence.warnings.clone(),
            per_patch: e
                .per_patch
                .iter()
                .map(|p| [p.patch.centre.x, p.patch.centre.y, p.patch.size_px, f64::from(p.px_per_mm)])
                .collect(),
            backend: s.backend.to_string(),
            fallback: s.fallback.clone(),
            workers: s.workers,
            ms: s.ms,
            model: None,
            correction: None,
        }
    }
}

/// A model file as the page describes it: what it is, and how far to trust it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ModelInfo {
    /// The file's name (the bundled one is "demo.lise").
    pub name: String,
    /// Absolute URL the worker loads it from.
    pub url: String,
    pub imported: bool,
    /// Network, input, patch size, scale range and training data, in a line.
    pub summary: String,
    /// Its error on held-out photos, in a line.
    pub accuracy: String,
}

#[cfg(feature = "net")]
impl ModelInfo {
    pub fn new(name: &str, url: &str, imported: bool, meta: &crate::model_file::ModelMeta) -> ModelInfo {
        let accuracy = match (&meta.test_error, meta.validation_mape) {
            (Some(t), _) => format!(
                "On {} held-out photos: median error {:.1} %, {:.0} % of photos within 20 %.",
                t.images,
                t.median_aggregated_median,
                t.within_20_percent * 100.0
            ),
            (None, Some(v)) => format!("Validation error {v:.1} % per patch; not tested on held-out photos."),
            (None, None) => "No accuracy recorded in the file.".into(),
        };
        ModelInfo { name: name.into(), url: url.into(), imported, summary: meta.summary(), accuracy }
    }
}
