//! Tuning a model to a structure as the analysis worker runs it
//! ([`crate::tune`]), on the CPU: the features of one photo's examples
//! per request, so that the page keeps each as it comes (a reload loses at
//! most the photo under way), then the fits on all of them at once.

use super::texture::model_bytes;
use crate::app::protocol::CalibrationSet;
use crate::estimate::EstimateOptions;
use crate::model_file::{self, LoadedModel};
use crate::tune::{Head, PhotoFeatures, TuneSpec, rows_from_bytes, rows_to_bytes, tuned_model_bytes};
use burn::tensor::Device;
use std::cell::RefCell;
use std::rc::Rc;

/// A model as tuning needs it: its file, the network folded for the
/// features, and its head as trained.
struct Tunable {
    url: String,
    bytes: Vec<u8>,
    model: LoadedModel,
    head: Head,
}

thread_local! {
    /// The model tuned last: every photo's features ask for it again.
    static TUNABLE: RefCell<Option<Rc<Tunable>>> = const { RefCell::new(None) };
}

async fn tunable(url: &str) -> Result<Rc<Tunable>, String> {
    if let Some(kept) = TUNABLE.with(|t| t.borrow().clone()).filter(|t| t.url == url) {
        return Ok(kept);
    }
    let bytes = model_bytes(url).await?;
    let name = url.rsplit('/').next().unwrap_or(url);
    let device = Device::flex();
    let model = model_file::from_bytes(&bytes, name, &device).map_err(|e| e.to_string())?;
    let head = Head::of_model(&bytes, name, &device).map_err(|e| e.to_string())?;
    let tunable = Rc::new(Tunable { url: url.to_owned(), bytes, model, head });
    TUNABLE.with(|t| *t.borrow_mut() = Some(tunable.clone()));
    Ok(tunable)
}

/// The features of one photo's examples (those clear of its ROIs) for the
/// model at `model_url`: their JSON and their rows' bytes.
pub async fn features_of(model_url: &str, set: &str, pixels: Vec<u8>) -> Result<(String, Vec<u8>), String> {
    let mut set: CalibrationSet =
        serde_json::from_str(set).map_err(|e| format!("the page sent unreadable examples ({e})"))?;
    set.examples.pixels = pixels;
    if !set.examples.is_whole() {
        return Err(format!("the examples of {} are damaged: cut them again", set.examples.photo));
    }
    let examples = set.examples.away_from(&set.rois, EstimateOptions::default().roi_margin_px);
    let tunable = tunable(model_url).await?;
    let input_px = tunable.model.meta.network.input_px as u32;
    if examples.input_px != input_px {
        return Err(format!(
            "the examples of {} were cut for a {} px input, but the model reads {input_px} px",
            examples.photo, examples.input_px
        ));
    }
    let features = tunable
        .head
        .features(&tunable.model.net, &examples, set.marker_mm, &TuneSpec::default(), &Device::flex())
        .map_err(|e| format!("the model could not read the examples ({})", e.0))?;
    let json = serde_json::to_string(&features).map_err(|e| e.to_string())?;
    Ok((json, rows_to_bytes(&features.rows)))
}

/// The tuning of the model at `model_url` (named `name`) to `structure` on
/// the photos' features (`features`: their JSON array, `rows`: each one's
/// rows); progress in fits. The summary's JSON, and the tuned model file
/// when the tuning earned its use.
pub async fn tune(
    model_url: &str,
    name: &str,
    structure: &str,
    features: &str,
    rows: Vec<Vec<u8>>,
    on_progress: &mut dyn FnMut(usize, usize),
) -> Result<(String, Option<Vec<u8>>), String> {
    let mut photos: Vec<PhotoFeatures> =
        serde_json::from_str(features).map_err(|e| format!("the page sent unreadable features ({e})"))?;
    if photos.len() != rows.len() {
        return Err(format!("the page sent {} photos' features but {} of rows", photos.len(), rows.len()));
    }
    for (photo, bytes) in photos.iter_mut().zip(rows) {
        photo.rows = rows_from_bytes(&bytes).unwrap_or_default();
    }
    let model = tunable(model_url).await?;
    let tuning = model
        .head
        .tune(&photos, &TuneSpec::default(), &Device::flex(), &mut |done, total| {
            on_progress(done, total);
            true
        })
        .map_err(|e| e.to_string())?;
    let json = serde_json::to_string(&tuning.summary).map_err(|e| e.to_string())?;
    if !tuning.summary.is_used() {
        return Ok((json, None));
    }
    let bytes = tuned_model_bytes(&model.bytes, name, &tuning, structure).map_err(|e| e.to_string())?;
    Ok((json, Some(bytes)))
}
