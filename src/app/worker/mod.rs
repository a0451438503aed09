//! The analysis worker's side: the `lise-worker` module, started by
//! `www/worker.js` inside a dedicated worker, answers the page's requests
//! (see [`crate::app::protocol`]).

pub mod helpers;
pub mod texture;
pub mod tuning;

use crate::app::photo_analysis::{self, now_ms};
use crate::app::protocol::{Answer, Ask, CalibrationSet, FoundMarker, ModelInfo, Stage};
use crate::inference::Prefer;
use crate::marker::Detection;
use crate::model_file;
use crate::site::{Correction, ExampleSpec, cut_examples};
use js_sys::{Array, Object, Reflect};
use std::rc::Rc;
use texture::{Photo, TextureService, model_bytes};
use wasm_bindgen::JsCast;
use wasm_bindgen::prelude::*;
use web_sys::{Blob, DedicatedWorkerGlobalScope, MessageEvent};

thread_local! {
    /// The photo analysed last and the started model, kept for estimates.
    static TEXTURE: Rc<TextureService> = Rc::default();
}

/// Answers every photo (an [`Ask::Analyse`]) with progress and then a result,
/// every estimate request with progress and then an estimate, every warm-up
/// with the started model, and every model request with what the model is.
pub fn serve(scope: DedicatedWorkerGlobalScope) {
    let reply_scope = scope.clone();
    let handler = Closure::<dyn FnMut(MessageEvent)>::new(move |event: MessageEvent| {
        let data = event.data();
        let get = |k: &str| Reflect::get(&data, &k.into()).ok();
        let id = get("id").and_then(|v| v.as_f64()).unwrap_or(0.0) as u32;
        let kind = get("kind").and_then(|v| v.as_string()).unwrap_or_default();
        let scope = reply_scope.clone();
        match Ask::from_name(&kind) {
            Some(Ask::Cancel) => TEXTURE.with(|t| t.cancel(id)),
            Some(ask @ (Ask::HelperStart | Ask::HelperPhoto | Ask::Predict)) => {
                helpers::serve_helper(&scope, ask, &data)
            }
            Some(Ask::Estimate) => {
                let photo = get("photo").and_then(|v| v.as_f64()).unwrap_or(0.0) as u32;
                let model = get("model").and_then(|v| v.as_string()).unwrap_or_default();
                let prefer = Prefer::from_setting(&get("prefer").and_then(|v| v.as_string()).unwrap_or_default());
                let workers = get("workers").and_then(|v| v.as_string()).unwrap_or_default();
                wasm_bindgen_futures::spawn_local(async move {
                    estimate(&scope, id, photo, &model, prefer, &workers).await;
                });
            }
            Some(Ask::Warm) => {
                let photo = get("photo").and_then(|v| v.as_f64()).unwrap_or(0.0) as u32;
                let model = get("model").and_then(|v| v.as_string()).unwrap_or_default();
                let prefer = Prefer::from_setting(&get("prefer").and_then(|v| v.as_string()).unwrap_or_default());
                let workers = get("workers").and_then(|v| v.as_string()).unwrap_or_default();
                wasm_bindgen_futures::spawn_local(async move {
                    let ready = TEXTURE.with(Rc::clone).warm(photo, &model, prefer, &workers).await;
                    match ready.and_then(|r| serde_json::to_string(&r).map_err(|e| e.to_string())) {
                        Ok(json) => post(&scope, id, Answer::Warmed, &json, None),
                        Err(message) => post(&scope, id, Answer::WarmFailed, &message, None),
                    }
                });
            }
            Some(ask @ (Ask::ModelInfo | Ask::ModelImport)) => {
                let text = |k: &str| get(k).and_then(|v| v.as_string()).unwrap_or_default();
                let (url, name) = (text("model"), text("name"));
                let imported = ask == Ask::ModelImport || get("imported").and_then(|v| v.as_bool()).unwrap_or(false);
                let bytes = get("bytes").filter(|b| !b.is_undefined()).map(|b| js_sys::Uint8Array::new(&b).to_vec());
                wasm_bindgen_futures::spawn_local(async move {
                    let info = describe_model(&url, &name, imported, bytes).await;
                    match info.and_then(|i| serde_json::to_string(&i).map_err(|e| e.to_string())) {
                        Ok(json) => post(&scope, id, Answer::Model, &json, None),
                        Err(message) => post(&scope, id, Answer::ModelFailed, &message, None),
                    }
                });
            }
            Some(Ask::Examples) => {
                let text = |k: &str| get(k).and_then(|v| v.as_string()).unwrap_or_default();
                let file = get("file").and_then(|v| v.dyn_into::<Blob>().ok());
                let mm = get("marker_mm").and_then(|v| v.as_f64()).unwrap_or(f64::NAN);
                let (markers, model, name) = (text("markers"), text("model"), text("name"));
                wasm_bindgen_futures::spawn_local(async move {
                    let Some(file) = file else {
                        return post(&scope, id, Answer::ExamplesFailed, "the page sent no photo", None);
                    };
                    match examples_of(&file, &markers, mm, &model, &name).await {
                        Ok((json, pixels)) => {
                            post_bytes(&scope, id, Answer::Examples, &json, pixels, Answer::ExamplesFailed)
                        }
                        Err(message) => post(&scope, id, Answer::ExamplesFailed, &message, None),
                    }
                });
            }
            Some(Ask::Calibrate) => {
                let model = get("model").and_then(|v| v.as_string()).unwrap_or_default();
                let prefer = Prefer::from_setting(&get("prefer").and_then(|v| v.as_string()).unwrap_or_default());
                let sets = get("sets").and_then(|v| v.as_string()).unwrap_or_default();
                let pixels: Vec<Vec<u8>> = get("pixels")
                    .map(|v| Array::from(&v).iter().map(|p| js_sys::Uint8Array::new(&p).to_vec()).collect())
                    .unwrap_or_default();
                wasm_bindgen_futures::spawn_local(async move {
                    match calibrate(&scope, id, &model, prefer, &sets, pixels).await {
                        Ok(json) => post(&scope, id, Answer::Calibrated, &json, None),
                        Err(message) => post(&scope, id, Answer::CalibrateFailed, &message, None),
                    }
                });
            }
            Some(Ask::Features) => {
                let text = |k: &str| get(k).and_then(|v| v.as_string()).unwrap_or_default();
                let (model, set) = (text("model"), text("set"));
                let pixels = get("pixels").map(|p| js_sys::Uint8Array::new(&p).to_vec()).unwrap_or_default();
                wasm_bindgen_futures::spawn_local(async move {
                    match tuning::features_of(&model, &set, pixels).await {
                        Ok((json, rows)) => {
                            post_bytes(&scope, id, Answer::Features, &json, rows, Answer::FeaturesFailed)
                        }
                        Err(message) => post(&scope, id, Answer::FeaturesFailed, &message, None),
                    }
                });
            }
            Some(Ask::Tune) => {
                let text = |k: &str| get(k).and_then(|v| v.as_string()).unwrap_or_default();
                let (model, name, structure, features) =
                    (text("model"), text("name"), text("structure"), text("features"));
                let rows: Vec<Vec<u8>> = get("rows")
                    .map(|v| Array::from(&v).iter().map(|p| js_sys::Uint8Array::new(&p).to_vec()).collect())
                    .unwrap_or_default();
                wasm_bindgen_futures::spawn_local(async move {
                    let mut progress =
                        |done, total| post(&scope, id, Answer::TuneProgress, &format!("{done}/{total}"), None);
                    match tuning::tune(&model, &name, &structure, &features, rows, &mut progress).await {
                        Ok((json, Some(bytes))) => {
                            post_bytes(&scope, id, Answer::Tuned, &json, bytes, Answer::TuneFailed)
                        }
                        Ok((json, None)) => post(&scope, id, Answer::Tuned, &json, None),
                        Err(message) => post(&scope, id, Answer::TuneFailed, &message, None),
                    }
                });
            }
            Some(Ask::Analyse) => {
                let file = get("file").and_then(|v| v.dyn_into::<Blob>().ok());
                wasm_bindgen_futures::spawn_local(async move {
                    match file {
                        Some(file) => run(&scope, id, &file).await,
                        None => post(&scope, id, Answer::Failed, "the page sent no file", None),
                    }
                });
            }
            None => post(
                &scope,
                id,
                Answer::Failed,
                &format!("the page asked for “{kind}”, which this worker does not know"),
                None,
            ),
        }
    });
    scope.set_onmessage(Some(handler.as_ref().unchecked_ref()));
    handler.forget();
}

async fn run(scope: &DedicatedWorkerGlobalScope, id: u32, file: &Blob) {
    post(scope, id, Answer::Progress, Stage::Reading.name(), None);
    let bytes = match photo_analysis::read_bytes(file).await {
        Ok(b) => b,
        Err(message) => return post(scope, id, Answer::Failed, &message, None),
    };
    post(scope, id, Answer::Progress, Stage::Decoding.name(), None);
    let t0 = now_ms();
    let decoded = photo_analysis::decode(&bytes);
    drop(bytes);
    let gray = match decoded {
        Ok(g) => g,
        Err(message) => return post(scope, id, Answer::Failed, &message, None),
    };
    let t1 = now_ms();
    post(scope, id, Answer::Progress, Stage::Detecting.name(), None);
    let detections = photo_analysis::detect_markers(&gray);
    let t2 = now_ms();
    let markers = detections.iter().map(FoundMarker::from).collect();
    let result = photo_analysis::analysis(&gray, markers, t1 - t0, t2 - t1, "worker");
    let preview = photo_analysis::make_preview(file, &gray).await;
    TEXTURE.with(|t| t.keep_photo(Photo { id, gray, markers: detections }));
    match serde_json::to_string(&result) {
        Ok(json) => post(scope, id, Answer::Done, &json, preview.as_ref()),
        Err(e) => post(scope, id, Answer::Failed, &e.to_string(), None),
    }
}

/// What the model at `url` is. With `bytes` (an import) they are checked in
/// full, as they would be loaded, and kept under `url`; otherwise the file
/// is read from where it is kept and only its metadata is read. Either way
/// the bytes stay in the worker for the estimate that usually follows.
async fn describe_model(url: &str, name: &str, imported: bool, bytes: Option<Vec<u8>>) -> Result<ModelInfo, String> {
    let (meta, bytes) = match bytes {
        Some(bytes) => {
            let loaded =
                model_file::from_bytes(&bytes, name, &burn::tensor::Device::flex()).map_err(|e| e.to_string())?;
            crate::app::model_cache::keep(url, &bytes).await?;
            (loaded.meta, bytes)
        }
        // Only the metadata: the estimate that uses the file verifies it whole.
        None => {
            let bytes = model_bytes(url).await?;
            (model_file::read_meta(&bytes, name).map_err(|e| e.to_string())?, bytes)
        }
    };
    TEXTURE.with(|t| t.keep_described(url, bytes));
    let mut info = ModelInfo::new(name, url, imported, &meta);
    // A file that passes the checks carries a checksum from format 3 on.
    if meta.format_version < model_file::CHECKSUM_FORMAT_VERSION {
        info.accuracy
            .push_str(" Its weights carry no checksum (a file from before format 3): they cannot be verified.");
    }
    Ok(info)
}

/// The shortest time between two progress answers of an estimate, ms:
/// each one re-renders the page, whose thread shares the cores with this
/// worker and its helpers (on two cores, rendering the progress of every
/// batch made an estimate on two workers slower than on one).
const PROGRESS_EVERY_MS: f64 = 100.0;

async fn estimate(scope: &DedicatedWorkerGlobalScope, id: u32, photo: u32, model: &str, prefer: Prefer, workers: &str) {
    let texture = TEXTURE.with(Rc::clone);
    let mut last_progress = now_ms();
    let result = texture
        .estimate(id, photo, model, prefer, workers, |p| {
            if p.done < p.total && now_ms() - last_progress >= PROGRESS_EVERY_MS {
                last_progress = now_ms();
                post(scope, id, Answer::EstimateProgress, &format!("{}/{}", p.done, p.total), None)
            }
        })
        .await
        .and_then(|e| serde_json::to_string(&e).map_err(|e| e.to_string()));
    match result {
        Ok(json) => post(scope, id, Answer::EstimateDone, &json, None),
        Err(message) => post(scope, id, Answer::EstimateFailed, &message, None),
    }
}

/// A kept marker photo cut into examples for the model at `model`: their
/// JSON and their pixels.
async fn examples_of(
    file: &Blob,
    markers: &str,
    marker_mm: f64,
    model: &str,
    name: &str,
) -> Result<(String, Vec<u8>), String> {
    let found: Vec<FoundMarker> =
        serde_json::from_str(markers).map_err(|e| format!("the page sent unreadable markers ({e})"))?;
    let detections: Vec<Detection> = found.iter().filter_map(detection_of).collect();
    let meta = TEXTURE.with(Rc::clone).model_meta(model).await?;
    let bytes = photo_analysis::read_bytes(file).await?;
    let gray = photo_analysis::decode(&bytes)?;
    drop(bytes);
    let spec = ExampleSpec {
        patch_px: meta.patch_px,
        input_px: meta.network.input_px as u32,
        count: ExampleSpec::DEFAULT_COUNT,
        seed: ExampleSpec::DEFAULT_SEED,
    };
    let mut examples = cut_examples(name, &gray, &detections, marker_mm, &spec).map_err(|e| e.to_string())?;
    let pixels = std::mem::take(&mut examples.pixels);
    Ok((serde_json::to_string(&examples).map_err(|e| e.to_string())?, pixels))
}

/// A marker the page kept, as the detector found it; `None` for a
/// dictionary this build does not know.
fn detection_of(m: &FoundMarker) -> Option<Detection> {
    let dictionary = crate::marker::Dictionary::by_name(&m.dictionary)?.name;
    Some(Detection { id: m.id, dictionary, corners: m.corners, quality: m.quality, corrected_bits: m.corrected_bits })
}

/// The structure's correction from the sets of examples the page sent (as
/// JSON, their pixels apart), read by the model at `model`.
async fn calibrate(
    scope: &DedicatedWorkerGlobalScope,
    id: u32,
    model: &str,
    prefer: Prefer,
    sets: &str,
    pixels: Vec<Vec<u8>>,
) -> Result<String, String> {
    let mut sets: Vec<CalibrationSet> =
        serde_json::from_str(sets).map_err(|e| format!("the page sent unreadable examples ({e})"))?;
    if sets.len() != pixels.len() {
        return Err(format!("the page sent {} sets of examples but {} of pixels", sets.len(), pixels.len()));
    }
    for (set, pixels) in sets.iter_mut().zip(pixels) {
        set.examples.pixels = pixels;
        if !set.examples.is_whole() {
            return Err(format!("the examples of {} are damaged: cut them again", set.examples.photo));
        }
    }
    let texture = TEXTURE.with(Rc::clone);
    let readings = texture
        .read_examples(model, prefer, &sets, |done, total| {
            post(scope, id, Answer::CalibrateProgress, &format!("{done}/{total}"), None)
        })
        .await?;
    let correction = Correction::fit(&readings).map_err(|e| e.to_string())?;
    serde_json::to_string(&correction).map_err(|e| e.to_string())
}

/// Posts an answer with `bytes` beside its text, their buffer transferred;
/// `failed` says it could not be sent.
fn post_bytes(scope: &DedicatedWorkerGlobalScope, id: u32, kind: Answer, text: &str, bytes: Vec<u8>, failed: Answer) {
    let msg = answer(id, kind, text);
    let array = js_sys::Uint8Array::from(bytes.as_slice());
    drop(bytes);
    let _ = Reflect::set(&msg, &"bytes".into(), &array);
    if let Err(e) = scope.post_message_with_transfer(&msg, &Array::of1(&array.buffer())) {
        web_sys::console::error_2(&"lise worker: reply not sent".into(), &e);
        post(scope, id, failed, "the result could not be sent back to the page", None);
    }
}

/// The plain object every answer is: `{ id, kind, text }`.
fn answer(id: u32, kind: Answer, text: &str) -> Object {
    let msg = Object::new();
    let _ = Reflect::set(&msg, &"id".into(), &JsValue::from(id));
    let _ = Reflect::set(&msg, &"kind".into(), &JsValue::from_str(kind.name()));
    let _ = Reflect::set(&msg, &"text".into(), &JsValue::from_str(text));
    msg
}

fn post(scope: &DedicatedWorkerGlobalScope, id: u32, kind: Answer, text: &str, bitmap: Option<&web_sys::ImageBitmap>) {
    let msg = answer(id, kind, text);
    let sent = match bitmap {
        Some(b) => {
            let _ = Reflect::set(&msg, &"bitmap".into(), b.as_ref());
            scope.post_message_with_transfer(&msg, &Array::of1(b.as_ref())).or_else(|e| {
                // The result matters more than the preview: send it without.
                web_sys::console::error_2(&"lise worker: preview not sent".into(), &e);
                let _ = Reflect::delete_property(&msg, &"bitmap".into());
                scope.post_message(&msg)
            })
        }
        None => scope.post_message(&msg),
    };
    if let Err(e) = sent {
        web_sys::console::error_2(&"lise worker: reply not sent".into(), &e);
        // Without some reply the page would wait for ever.
        let failed = Object::new();
        let _ = Reflect::set(&failed, &"id".into(), &JsValue::from(id));
        let _ = Reflect::set(&failed, &"kind".into(), &JsValue::from_str(Answer::Failed.name()));
        let _ = Reflect::set(
            &failed,
            &"text".into(),
            &JsValue::from_str("the analysis could not send its result back to the page"),
        );
        let _ = scope.post_message(&failed);
    }
}
