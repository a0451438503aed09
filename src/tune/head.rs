//! The network's side of tuning: the features of a photo's examples, the
//! fits of the last layer on them, and the tuned model file.

use super::{AUGMENT, MIN_PHOTOS, PhotoFeatures, TuneSpec, TuneSummary};
use crate::estimate::PredictError;
use crate::model::{ScaleHead, ScaleNet, batch_tensor, mape_loss};
use crate::model_file::{self, ModelFileError, ModelMeta};
use crate::patches::augment::mix;
use crate::site::correction::{PhotoReadings, Verdict};
use crate::site::examples::{PhotoExamples, READ_BATCH};
use burn::module::{Module, Param};
use burn::nn::Linear;
use burn::optim::{AdamConfig, GradientsParams};
use burn::tensor::{Device, Tensor, TensorData};
use image::GrayImage;

/// Why a structure's examples could not tune a model.
#[derive(Debug, thiserror::Error)]
pub enum TuneError {
    #[error("no examples to tune on: take photos of the structure with the marker in them")]
    NoExamples,
    #[error("the examples of {photo} were computed for another model or tuning ({found} values, {expected} expected)")]
    Mismatch { photo: String, found: usize, expected: usize },
    #[error("the tuning was cancelled")]
    Cancelled,
}

/// A model's last layer as tuning starts it, with the layer before it
/// (fixed) and how the output becomes a scale.
#[derive(Debug, Clone)]
pub struct Head {
    dense: Linear,
    output: Linear,
    scale_head: ScaleHead,
    output_scale: f64,
}

/// A structure's tuned layer and how it was earned.
#[derive(Debug, Clone)]
pub struct Tuning {
    /// The layer fitted on every photo.
    pub output: Linear,
    pub summary: TuneSummary,
}

impl Head {
    /// The head of the model file `bytes`, as trained (unfolded), on `device`.
    pub fn of_model(bytes: &[u8], name: &str, device: &Device) -> Result<Head, ModelFileError> {
        let (meta, _) = model_file::verify(bytes, name)?;
        let mut net = meta.network.init(device);
        model_file::load_weights(&mut net, bytes, name, meta.half_precision)?;
        let net = net.valid();
        let (dense, output) = net.head_layers();
        Ok(Head {
            dense: dense.clone(),
            output: output.clone(),
            scale_head: meta.head,
            output_scale: meta.output_scale,
        })
    }

    /// Values per feature row: the head's width.
    pub fn width(&self) -> usize {
        self.output.weight.dims()[0]
    }

    /// The features of one photo's examples: `net` (the same model, folded
    /// for inference) up to its pooled features, then the fixed first layer
    /// of the head, for each example in `spec.views` views.
    pub fn features(
        &self,
        net: &ScaleNet,
        examples: &PhotoExamples,
        marker_mm: f64,
        spec: &TuneSpec,
        device: &Device,
    ) -> Result<PhotoFeatures, PredictError> {
        let mut rows = Vec::with_capacity(spec.views * examples.len() * self.width());
        for view in 0..spec.views {
            let inputs: Vec<Vec<f32>> = (0..examples.len()).map(|i| view_input(examples, i, view, spec.seed)).collect();
            for batch in inputs.chunks(READ_BATCH) {
                let pooled = net.pooled_features(batch_tensor(batch, examples.input_px, device)?);
                let values = self.dense.forward(pooled).into_data().try_to_vec::<f32>();
                rows.extend(values.map_err(|e| PredictError(format!("{e:?}")))?);
            }
        }
        Ok(PhotoFeatures {
            photo: examples.photo.clone(),
            width: self.width(),
            views: spec.views,
            labels: examples.labels_for_marker(marker_mm),
            rows,
        })
    }

    /// The tuned layer for these photos, checked on each left out in turn.
    /// `progress(fits done, fits in all)` is called after each fit; it
    /// returns false to cancel.
    pub fn tune(
        &self,
        photos: &[PhotoFeatures],
        spec: &TuneSpec,
        device: &Device,
        progress: &mut dyn FnMut(usize, usize) -> bool,
    ) -> Result<Tuning, TuneError> {
        let photos: Vec<&PhotoFeatures> = photos.iter().filter(|p| !p.labels.is_empty()).collect();
        if photos.is_empty() {
            return Err(TuneError::NoExamples);
        }
        if let Some(p) = photos.iter().find(|p| p.width != self.width() || !p.is_whole()) {
            let expected = p.views * p.labels.len() * self.width();
            return Err(TuneError::Mismatch { photo: p.photo.clone(), found: p.rows.len(), expected });
        }
        let checked = photos.len() >= MIN_PHOTOS;
        let fits = if checked { photos.len() + 1 } else { 1 };
        let before: Vec<f64> = photos.iter().filter_map(|p| self.error_on(&self.output, p)).collect();
        let error_before = mean(&before);
        let mut held_out = Vec::new();
        if checked {
            for k in 0..photos.len() {
                let others: Vec<&PhotoFeatures> =
                    photos.iter().enumerate().filter(|(i, _)| *i != k).map(|(_, p)| *p).collect();
                let layer = self.fit(&others, spec, device);
                held_out.extend(self.error_on(&layer, photos[k]));
                if !progress(k + 1, fits) {
                    return Err(TuneError::Cancelled);
                }
            }
        }
        let output = self.fit(&photos, spec, device);
        if !progress(fits, fits) {
            return Err(TuneError::Cancelled);
        }
        let error_after = checked.then(|| mean(&held_out));
        let verdict = match error_after {
            None => Verdict::TooFew,
            Some(after) if after < error_before => Verdict::Better,
            Some(_) => Verdict::NotBetter,
        };
        let examples = photos.iter().map(|p| p.labels.len()).sum();
        Ok(Tuning {
            output,
            summary: TuneSummary { photos: photos.len(), examples, error_before, error_after, verdict },
        })
    }

    /// The per-photo error (%) of `layer`'s reading of `photo`'s examples
    /// as they are: the median of prediction / label, as the quick
    /// correction measures a photo.
    fn error_on(&self, layer: &Linear, photo: &PhotoFeatures) -> Option<f64> {
        let device = layer.weight.device();
        let x = rows_tensor(photo.plain_rows(), photo.width, &device);
        let scale = self.scale_head.scale(layer.forward(x)).mul_scalar(self.output_scale);
        let predicted: Vec<f64> = scale.into_data().try_to_vec::<f32>().ok()?.into_iter().map(f64::from).collect();
        PhotoReadings { photo: photo.photo.clone(), labels: photo.labels.clone(), predicted }.error()
    }

    /// The last layer fitted on every view of `photos`' examples, starting
    /// from (and pulled toward) the model's own.
    fn fit(&self, photos: &[&PhotoFeatures], spec: &TuneSpec, device: &Device) -> Linear {
        let autodiff = device.clone().autodiff();
        let (mut rows, mut labels) = (Vec::new(), Vec::new());
        for p in photos {
            rows.extend_from_slice(&p.rows);
            for _ in 0..p.views {
                labels.extend(p.labels.iter().map(|&l| l as f32));
            }
        }
        let n = labels.len();
        let x = rows_tensor(&rows, self.width(), &autodiff);
        let y = Tensor::<2>::from_data(TensorData::new(labels, [n, 1]), &autodiff);
        let mut layer = linear_on(&self.output, &autodiff);
        let start = layer.weight.val().detach();
        let mut optim = AdamConfig::new().init();
        for _ in 0..spec.steps {
            let predicted = self.scale_head.scale(layer.forward(x.clone())).mul_scalar(self.output_scale);
            let change = layer.weight.val().sub(start.clone());
            let pull = change.clone().mul(change).sum().mul_scalar(spec.anchor);
            let loss = mape_loss(predicted, y.clone()).add(pull);
            let grads = GradientsParams::from_grads(loss.backward(), &layer);
            layer = optim.step(spec.learning_rate, layer, grads);
        }
        linear_on(&layer.valid(), device)
    }
}

/// Example `i` of `examples` in view `view`: as it is for view 0, else
/// augmented by a draw that depends on the seed, the view, the photo's name
/// and the example.
fn view_input(examples: &PhotoExamples, i: usize, view: usize, seed: u64) -> Vec<f32> {
    if view == 0 {
        return examples.input(i);
    }
    let side = examples.input_px as usize;
    let pixels = examples.pixels[i * side * side..(i + 1) * side * side].to_vec();
    let img = GrayImage::from_raw(examples.input_px, examples.input_px, pixels).expect("a whole example");
    let item = crate::site::examples::name_hash(&examples.photo) ^ i as u64;
    AUGMENT.draw(mix(seed, view as u64, item)).network_input(&img)
}

fn rows_tensor(rows: &[f32], width: usize, device: &Device) -> Tensor<2> {
    Tensor::from_data(TensorData::new(rows.to_vec(), [rows.len() / width, width]), device)
}

/// A copy of `layer` on `device`, its weights as plain values (on an
/// autodiff device: fresh leaves to train).
fn linear_on(layer: &Linear, device: &Device) -> Linear {
    let copy = |t: Tensor<2>| Tensor::<2>::from_data(t.into_data(), device);
    let bias = layer.bias.as_ref().map(|b| Param::from_tensor(Tensor::<1>::from_data(b.val().into_data(), device)));
    Linear { weight: Param::from_tensor(copy(layer.weight.val())), bias }
}

fn mean(values: &[f64]) -> f64 {
    if values.is_empty() { f64::NAN } else { values.iter().sum::<f64>() / values.len() as f64 }
}

/// The model file `bytes` with its last layer replaced by `tuning`'s, and
/// its note saying so. The rest, the interval's fit included, is kept.
pub fn tuned_model_bytes(
    bytes: &[u8],
    name: &str,
    tuning: &Tuning,
    structure: &str,
) -> Result<Vec<u8>, ModelFileError> {
    let (meta, _) = model_file::verify(bytes, name)?;
    let device = tuning.output.weight.device();
    let mut net = meta.network.init(&device);
    model_file::load_weights(&mut net, bytes, name, meta.half_precision)?;
    let net = net.valid().with_scale_head(meta.head).with_output_layer(tuning.output.clone());
    let meta = ModelMeta { note: tuned_note(&meta.note, structure, &tuning.summary), ..meta };
    model_file::to_bytes(&net, &meta)
}

/// The note of a tuned model: what it was tuned on, then the starting
/// model's note, within the note's bound.
fn tuned_note(start: &str, structure: &str, summary: &TuneSummary) -> String {
    let structure: String = structure.chars().filter(|c| !c.is_control()).take(200).collect();
    let after = summary.error_after.map_or("unchecked".to_owned(), |e| format!("{e:.1} %"));
    let line = format!(
        "last layer tuned to {structure} on {} photos ({} examples); held-out error {:.1} % → {after}",
        summary.photos, summary.examples, summary.error_before
    );
    let note = if start.is_empty() { line } else { format!("{line}\n{start}") };
    note.chars().take(model_file::MAX_TEXT_CHARS).collect()
}

#[cfg(test)]
#[path = "tests.rs"]
mod tests;
