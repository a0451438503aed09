//! The texture estimate as the analysis worker runs it: the model fetched
//! and started once (WebGPU if it works, else the CPU), as soon as a photo
//! is shown rather than when the button is pressed; the last photo kept as
//! one grayscale copy with its markers; and one estimate at a time,
//! cancellable between batches.

use super::helpers::HelperPool;
use crate::app::photo_analysis::{describe, now_ms};
use crate::app::protocol::{CalibrationSet, EngineReady, TextureEstimate};
use crate::estimate::{EstimateOptions, Progress};
use crate::inference::spread::{SPREAD_BATCH, estimate_spread, helpers_for};
use crate::inference::{BackendName, Engine, Prefer};
use crate::marker::Detection;
use crate::model_file;
use crate::site::examples::READ_BATCH;
use crate::site::{PhotoExamples, PhotoReadings};
use burn::tensor::Device;
use image::GrayImage;
use js_sys::Reflect;
use std::cell::{Cell, RefCell};
use std::ops::ControlFlow;
use std::rc::Rc;
use wasm_bindgen::JsCast;
use wasm_bindgen_futures::JsFuture;

/// The photo an estimate runs on: the one analysed last.
pub struct Photo {
    pub id: u32,
    pub gray: GrayImage,
    pub markers: Vec<Detection>,
}

/// What the worker keeps between requests.
#[derive(Default)]
pub struct TextureService {
    photo: RefCell<Option<Rc<Photo>>>,
    /// The started model with the URL it came from and the backend asked
    /// for; out of its cell while an estimate runs.
    engine: RefCell<Option<(String, Prefer, Engine)>>,
    /// Whether the engine is out of its cell (starting, or in use): a second
    /// request waits for it rather than starting a model of its own.
    engine_busy: Cell<bool>,
    /// The bytes of the model file described last, with its URL, so that
    /// starting that model does not read the file a second time.
    described: RefCell<Option<(String, Vec<u8>)>>,
    /// The estimate that should stop at its next batch.
    cancelled: Cell<Option<u32>>,
    /// The started model's file, kept rather than dropped, for starting
    /// helpers without reading it again, with its URL.
    started_bytes: RefCell<Option<(String, Vec<u8>)>>,
    /// Other workers with copies of the started model, for the estimates.
    pool: RefCell<Option<Rc<HelperPool>>>,
}

impl TextureService {
    /// Keeps `photo` for later estimates, dropping the one before.
    pub fn keep_photo(&self, photo: Photo) {
        *self.photo.borrow_mut() = Some(Rc::new(photo));
    }

    /// Keeps the bytes of the model file at `url`, read to describe it,
    /// until that model is started (replacing any kept before).
    pub fn keep_described(&self, url: &str, bytes: Vec<u8>) {
        *self.described.borrow_mut() = Some((url.to_owned(), bytes));
    }

    pub fn cancel(&self, id: u32) {
        self.cancelled.set(Some(id));
    }

    /// The scale of the kept photo `photo_id` from the model at `model_url`,
    /// progress after each batch.
    pub async fn estimate(
        &self,
        id: u32,
        photo_id: u32,
        model_url: &str,
        prefer: Prefer,
        workers: &str,
        mut on_progress: impl FnMut(Progress),
    ) -> Result<TextureEstimate, String> {
        let photo = self
            .photo
            .borrow()
            .clone()
            .filter(|p| p.id == photo_id)
            .ok_or("the photo is no longer loaded: choose it again")?;
        let (mut engine, _) = self.take_engine(model_url, prefer).await?;
        let pool = self.pool_for(model_url, &engine, workers);
        if let Some(pool) = &pool {
            pool.show_photo(photo.id, &photo.gray);
        }
        let helpers = pool.as_deref().map(HelperPool::helpers).unwrap_or_default();
        // Ids are unique per estimate: a Cancel pressed while the model was
        // starting still counts, an older one never matches.
        let cancelled = || self.cancelled.get() == Some(id);
        let result = estimate_spread(
            &photo.gray,
            &[],
            &photo.markers,
            &mut engine,
            &helpers,
            &EstimateOptions { batch: SPREAD_BATCH, ..EstimateOptions::default() },
            |progress| {
                on_progress(progress);
                if cancelled() { ControlFlow::Break(()) } else { ControlFlow::Continue(()) }
            },
        )
        .await;
        self.put_engine(model_url, prefer, engine);
        let estimate = result.map_err(|e| e.to_string())?;
        Ok(TextureEstimate::from(&estimate))
    }

    /// The metadata of the model file at `url`: what examples for it are cut like.
    pub async fn model_meta(&self, url: &str) -> Result<model_file::ModelMeta, String> {
        let kept = self.engine.borrow().as_ref().filter(|(u, _, _)| u == url).map(|(_, _, e)| e.meta().clone());
        if let Some(meta) = kept {
            return Ok(meta);
        }
        let name = url.rsplit('/').next().unwrap_or(url);
        let read = |bytes: &[u8]| model_file::read_meta(bytes, name).map_err(|e| e.to_string());
        // The bytes described last are read where they lie, not copied.
        if let Some(meta) = self.described.borrow().as_ref().filter(|(u, _)| u == url).map(|(_, b)| read(b)) {
            return meta;
        }
        read(&model_bytes(url).await?)
    }

    /// What the model at `model_url` reads from each set's examples (those
    /// clear of its ROIs), labelled for its marker side now; progress in
    /// examples after each batch.
    pub async fn read_examples(
        &self,
        model_url: &str,
        prefer: Prefer,
        sets: &[CalibrationSet],
        mut on_progress: impl FnMut(usize, usize),
    ) -> Result<Vec<PhotoReadings>, String> {
        let (mut engine, _) = self.take_engine(model_url, prefer).await?;
        let result = read_sets(&mut engine, sets, &mut on_progress).await;
        self.put_engine(model_url, prefer, engine);
        result
    }

    /// Starts the model at `model_url` for the estimates to come, unless it
    /// is the one kept: the first estimate of a photo then spends no time
    /// on it. Asked when a photo is shown, so it overlaps with the user
    /// looking at the photo rather than with the wait after the button.
    pub async fn warm(
        &self,
        photo: u32,
        model_url: &str,
        prefer: Prefer,
        workers: &str,
    ) -> Result<EngineReady, String> {
        let (engine, started_ms) = self.take_engine(model_url, prefer).await?;
        // The helpers start and get the photo while the user looks at it.
        let shown = self.photo.borrow().clone().filter(|p| p.id == photo);
        if let (Some(pool), Some(shown)) = (self.pool_for(model_url, &engine, workers), shown) {
            pool.show_photo(shown.id, &shown.gray);
        }
        let ready =
            EngineReady { photo, model: model_url.to_owned(), backend: engine.backend().to_string(), started_ms };
        self.put_engine(model_url, prefer, engine);
        Ok(ready)
    }

    /// The helpers for estimates of `engine` (the model at `model_url`),
    /// started if they are not: none where the engine runs on a GPU or the
    /// `workers` setting (see [`helper_count`]) asks for none.
    fn pool_for(&self, model_url: &str, engine: &Engine, workers: &str) -> Option<Rc<HelperPool>> {
        let count = if engine.backend() == BackendName::Cpu { helper_count(workers) } else { 0 };
        let mut pool = self.pool.borrow_mut();
        if count == 0 {
            *pool = None;
            return None;
        }
        if !pool.as_ref().is_some_and(|p| p.is_for(model_url, count)) {
            let started = self.started_bytes.borrow();
            let bytes = started.as_ref().filter(|(url, _)| url == model_url).map(|(_, b)| b)?;
            *pool = Some(Rc::new(HelperPool::start(model_url, bytes, count)));
        }
        pool.clone()
    }

    /// The engine for `model_url`, started now if it is not the one kept
    /// (with the time that took), once any other request has put it back.
    /// The caller must hand it back with [`TextureService::put_engine`].
    async fn take_engine(&self, model_url: &str, prefer: Prefer) -> Result<(Engine, Option<f64>), String> {
        while self.engine_busy.replace(true) {
            crate::inference::yield_now().await;
        }
        let taken = self.kept_or_started(model_url, prefer).await;
        if taken.is_err() {
            self.engine_busy.set(false);
        }
        taken
    }

    fn put_engine(&self, model_url: &str, prefer: Prefer, engine: Engine) {
        *self.engine.borrow_mut() = Some((model_url.to_owned(), prefer, engine));
        self.engine_busy.set(false);
    }

    async fn kept_or_started(&self, model_url: &str, prefer: Prefer) -> Result<(Engine, Option<f64>), String> {
        let kept = self.engine.borrow_mut().take();
        match kept {
            Some((url, asked, engine))
                if url == model_url
                    && (asked == prefer || (prefer == Prefer::Cpu && engine.backend() == BackendName::Cpu)) =>
            {
                Ok((engine, None))
            }
            _ => {
                let t0 = now_ms();
                let described = self.described.borrow_mut().take();
                let bytes = match described {
                    Some((url, bytes)) if url == model_url => bytes,
                    _ => model_bytes(model_url).await?,
                };
                let name = model_url.rsplit('/').next().unwrap_or(model_url);
                let model = model_file::from_bytes(&bytes, name, &Device::flex()).map_err(|e| e.to_string())?;
                *self.started_bytes.borrow_mut() = Some((model_url.to_owned(), bytes));
                let engine = Engine::start(model, prefer).await;
                Ok((engine, Some(now_ms() - t0)))
            }
        }
    }
}

/// Helper workers for an estimate by the `workers` setting: `"auto"` (or
/// anything not a number) sizes the pool from the browser's cores and
/// memory ([`helpers_for`]); a number is the workers wanted in all, this
/// one included, so `"1"` reads every patch here.
pub fn helper_count(workers: &str) -> usize {
    if let Ok(wanted) = workers.trim().parse::<usize>() {
        return wanted.saturating_sub(1).min(crate::inference::spread::MAX_HELPERS);
    }
    let navigator = Reflect::get(&js_sys::global(), &"navigator".into()).unwrap_or_default();
    let number = |key: &str| Reflect::get(&navigator, &key.into()).ok().and_then(|v| v.as_f64());
    helpers_for(number("hardwareConcurrency").unwrap_or(1.0) as usize, number("deviceMemory"))
}

async fn read_sets(
    engine: &mut Engine,
    sets: &[CalibrationSet],
    on_progress: &mut impl FnMut(usize, usize),
) -> Result<Vec<PhotoReadings>, String> {
    let margin = EstimateOptions::default().roi_margin_px;
    let input_px = engine.input_px();
    let clear: Vec<PhotoExamples> = sets.iter().map(|s| s.examples.away_from(&s.rois, margin)).collect();
    let total = clear.iter().map(PhotoExamples::len).sum();
    let mut done = 0;
    let mut readings = Vec::with_capacity(sets.len());
    for (set, examples) in sets.iter().zip(&clear) {
        if examples.input_px != input_px {
            return Err(format!(
                "the examples of {} were cut for a {} px input, but the model reads {input_px} px",
                examples.photo, examples.input_px
            ));
        }
        let mut predicted = Vec::with_capacity(examples.len());
        for batch in examples.input_batches(READ_BATCH) {
            let scales =
                engine.predict(&batch).await.map_err(|e| format!("the model could not read the examples ({})", e.0))?;
            predicted.extend(scales.into_iter().map(f64::from));
            done += batch.len();
            on_progress(done, total);
            crate::inference::yield_now().await;
        }
        readings.push(examples.readings(predicted, set.marker_mm));
    }
    Ok(readings)
}

/// The bytes of the model file at `url`: an imported model lives in Cache
/// Storage, the bundled one on the server (or in the service worker's
/// cache, offline).
pub async fn model_bytes(url: &str) -> Result<Vec<u8>, String> {
    match crate::app::model_cache::cached_bytes(url).await {
        Some(bytes) => Ok(bytes),
        None => fetch_bytes(url).await,
    }
}

/// A same-origin file's bytes, from a page or a worker.
pub async fn fetch_bytes(url: &str) -> Result<Vec<u8>, String> {
    let global = js_sys::global();
    let fetch: js_sys::Function = Reflect::get(&global, &"fetch".into())
        .ok()
        .and_then(|f| f.dyn_into().ok())
        .ok_or("this browser cannot fetch files")?;
    let failed = |e: wasm_bindgen::JsValue| format!("{url} could not be loaded ({})", describe(&e));
    let promise: js_sys::Promise = fetch.call1(&global, &url.into()).map_err(failed)?.unchecked_into();
    let response = JsFuture::from(promise).await.map_err(failed)?;
    let field = |name: &str| Reflect::get(&response, &name.into()).unwrap_or_default();
    if field("ok").as_bool() != Some(true) {
        return Err(format!("{url} could not be loaded (HTTP {})", field("status").as_f64().unwrap_or(0.0)));
    }
    let array_buffer: js_sys::Function = field("arrayBuffer").dyn_into().map_err(failed)?;
    let promise: js_sys::Promise = array_buffer.call0(&response).map_err(failed)?.unchecked_into();
    let buffer = JsFuture::from(promise).await.map_err(failed)?;
    Ok(js_sys::Uint8Array::new(&buffer).to_vec())
}
