//! The page's side of the analysis: hands each photo to a dedicated worker so
//! that decoding a 20 MP photo and searching it for markers never freezes the
//! page, and falls back to doing the work on the page, in steps that yield to
//! the browser between them, where no worker can be started.

use super::analysis::{self, describe, now_ms};
use super::protocol::{Analysis, FoundMarker, Stage, TextureEstimate};
use super::texture::{Photo, Texture};
use crate::inference::Prefer;
use js_sys::Reflect;
use std::cell::RefCell;
use std::rc::Rc;
use wasm_bindgen::JsCast;
use wasm_bindgen::prelude::*;
use web_sys::{
    Document, Event, File, ImageBitmap, MessageEvent, Worker, WorkerOptions, WorkerType,
};
use yew::Callback;

/// What the analysis reports back to the app, tagged with the job's id.
#[derive(Debug, Clone)]
pub enum Reply {
    Progress(u32, Stage),
    Done(u32, Analysis, Option<ImageBitmap>),
    Failed(u32, String),
    /// Texture estimate `id`: patches with a scale, of all.
    EstimateProgress(u32, usize, usize),
    EstimateDone(u32, TextureEstimate),
    EstimateFailed(u32, String),
}

/// Runs one photo at a time; a new photo cancels the one in progress.
#[derive(Clone)]
pub struct Analyser {
    inner: Rc<RefCell<Inner>>,
}

struct Inner {
    on_reply: Callback<Reply>,
    worker: Option<Running>,
    /// Set once a worker failed to start: from then on the page does the work.
    no_worker: bool,
    /// The job the worker holds, kept to redo it on the page if the worker
    /// turns out not to start.
    busy: Option<(u32, File)>,
    /// The newest job run on the page: an older one still running stops at
    /// its next step, so two photos are never held at once.
    page_job: u32,
    /// The photo and model kept for estimates when the page does the work.
    page_texture: Rc<Texture>,
    /// The texture estimate the worker runs now.
    estimating: Option<u32>,
    /// The last photo given, to reload it into a fresh worker.
    last_file: Option<(u32, File)>,
    /// Set once the worker died during an estimate: later ones use the CPU.
    gpu_failed: bool,
}

struct Running {
    worker: Worker,
    ready: bool,
    _on_message: Closure<dyn FnMut(MessageEvent)>,
    _on_error: Closure<dyn FnMut(Event)>,
}

impl PartialEq for Analyser {
    fn eq(&self, other: &Self) -> bool {
        Rc::ptr_eq(&self.inner, &other.inner)
    }
}

impl Analyser {
    pub fn new(on_reply: Callback<Reply>) -> Analyser {
        let analyser = Analyser {
            inner: Rc::new(RefCell::new(Inner {
                on_reply,
                worker: None,
                no_worker: false,
                busy: None,
                page_job: 0,
                page_texture: Rc::default(),
                estimating: None,
                last_file: None,
                gpu_failed: false,
            })),
        };
        // Start the worker now, so that its module is compiled before the
        // first photo arrives.
        analyser.ensure_worker();
        analyser
    }

    /// Analyses `file`; replies carry `id`.
    pub fn submit(&self, id: u32, file: File) {
        self.inner.borrow_mut().last_file = Some((id, file.clone()));
        let busy = self.inner.borrow().busy.is_some() || self.inner.borrow().estimating.is_some();
        if busy {
            // The worker cannot be interrupted mid-step: replace it.
            self.stop_worker();
        }
        if self.ensure_worker() {
            let inner = &mut *self.inner.borrow_mut();
            inner.busy = Some((id, file.clone()));
            let msg = message(&[("id", id.into()), ("file", file.clone().into())]);
            if let Some(run) = &inner.worker
                && run.worker.post_message(&msg).is_ok()
            {
                return;
            }
            inner.busy = None;
            inner.no_worker = true;
        }
        self.run_on_page(id, file);
    }

    /// Estimates the scale of photo `photo` (the id it was analysed under)
    /// from its texture with the model at the absolute URL `model`; replies
    /// carry `id`.
    pub fn estimate(&self, id: u32, photo: u32, model: String) {
        let prefer = if self.inner.borrow().gpu_failed { Prefer::Cpu } else { backend_setting() };
        let worker = self.inner.borrow().worker.as_ref().map(|r| r.worker.clone());
        if let Some(worker) = worker {
            let msg = message(&[
                ("id", id.into()),
                ("kind", "estimate".into()),
                ("photo", photo.into()),
                ("model", model.as_str().into()),
                ("prefer", prefer.setting().into()),
            ]);
            if worker.post_message(&msg).is_ok() {
                self.inner.borrow_mut().estimating = Some(id);
                return;
            }
        }
        self.estimate_on_page(id, photo, model, prefer);
    }

    /// Stops estimate `id` after its current batch.
    pub fn cancel_estimate(&self, id: u32) {
        let inner = self.inner.borrow();
        inner.page_texture.cancel(id);
        if let Some(run) = &inner.worker {
            let _ = run.worker.post_message(&message(&[("id", id.into()), ("kind", "cancel".into())]));
        }
    }

    /// The fallback for estimates: the same code on the page, which yields
    /// to the browser between batches.
    fn estimate_on_page(&self, id: u32, photo: u32, model: String, prefer: Prefer) {
        let (on_reply, texture) = {
            let inner = self.inner.borrow();
            (inner.on_reply.clone(), inner.page_texture.clone())
        };
        wasm_bindgen_futures::spawn_local(async move {
            let progress = |p: crate::estimate::Progress| on_reply.emit(Reply::EstimateProgress(id, p.done, p.total));
            match texture.estimate(id, photo, &model, prefer, progress).await {
                Ok(e) => on_reply.emit(Reply::EstimateDone(id, e)),
                Err(m) => on_reply.emit(Reply::EstimateFailed(id, m)),
            }
        });
    }

    fn stop_worker(&self) {
        let mut inner = self.inner.borrow_mut();
        if let Some(run) = inner.worker.take() {
            run.worker.terminate();
        }
        inner.busy = None;
        if let Some(id) = inner.estimating.take() {
            let on_reply = inner.on_reply.clone();
            drop(inner);
            on_reply.emit(Reply::EstimateFailed(id, "stopped: another photo was chosen".into()));
        }
    }

    /// Starts the worker if there is none; false where workers are unavailable.
    fn ensure_worker(&self) -> bool {
        {
            let inner = self.inner.borrow();
            if inner.no_worker {
                return false;
            }
            if inner.worker.is_some() {
                return true;
            }
        }
        match self.spawn() {
            Ok(run) => {
                self.inner.borrow_mut().worker = Some(run);
                true
            }
            Err(why) => {
                web_sys::console::warn_1(
                    &format!("lise: analysing on the page, no worker: {why}").into(),
                );
                self.inner.borrow_mut().no_worker = true;
                false
            }
        }
    }

    fn spawn(&self) -> Result<Running, String> {
        let window = web_sys::window().ok_or("no window")?;
        let document = window.document().ok_or("no document")?;
        let glue = glue_url(&document).ok_or("the app's module URL was not found in the page")?;
        let base = document.base_uri().ok().flatten().unwrap_or_default();
        let url = web_sys::Url::new_with_base("worker.js", &base).map_err(|e| describe(&e))?;
        url.search_params().set("glue", &glue);
        url.search_params().set("wasm", &wasm_url(&document, &glue));
        let options = WorkerOptions::new();
        options.set_type(WorkerType::Module);
        options.set_name("lise-analysis");
        let worker = Worker::new_with_options(&url.href(), &options).map_err(|e| describe(&e))?;

        let weak = Rc::downgrade(&self.inner);
        let on_message = Closure::<dyn FnMut(MessageEvent)>::new(move |event: MessageEvent| {
            if let Some(inner) = weak.upgrade() {
                Analyser { inner }.on_message(event.data());
            }
        });
        let weak = Rc::downgrade(&self.inner);
        // An `ErrorEvent` for an exception in the worker, a plain `Event` when
        // its script could not even be loaded.
        let on_error = Closure::<dyn FnMut(Event)>::new(move |event: Event| {
            event.prevent_default();
            let message = Reflect::get(&event, &"message".into())
                .ok()
                .and_then(|m| m.as_string())
                .filter(|m| !m.is_empty())
                .unwrap_or_else(|| "its script could not be loaded".into());
            if let Some(inner) = weak.upgrade() {
                Analyser { inner }.on_worker_error(message);
            }
        });
        worker.set_onmessage(Some(on_message.as_ref().unchecked_ref()));
        worker.set_onerror(Some(on_error.as_ref().unchecked_ref()));
        Ok(Running {
            worker,
            ready: false,
            _on_message: on_message,
            _on_error: on_error,
        })
    }

    fn on_message(&self, data: JsValue) {
        let get = |k: &str| Reflect::get(&data, &k.into()).ok();
        let kind = get("kind").and_then(|v| v.as_string()).unwrap_or_default();
        let id = get("id").and_then(|v| v.as_f64()).unwrap_or(0.0) as u32;
        let text = get("text").and_then(|v| v.as_string()).unwrap_or_default();
        let on_reply = self.inner.borrow().on_reply.clone();
        match kind.as_str() {
            "ready" => {
                if let Some(run) = self.inner.borrow_mut().worker.as_mut() {
                    run.ready = true;
                }
            }
            "progress" => {
                if let Some(stage) = Stage::from_name(&text) {
                    on_reply.emit(Reply::Progress(id, stage));
                }
            }
            "done" => {
                self.finish(id);
                let bitmap = get("bitmap").and_then(|v| v.dyn_into::<ImageBitmap>().ok());
                match serde_json::from_str::<Analysis>(&text) {
                    Ok(a) => on_reply.emit(Reply::Done(id, a, bitmap)),
                    Err(e) => on_reply.emit(Reply::Failed(
                        id,
                        format!("the analysis answered nonsense ({e})"),
                    )),
                }
            }
            "failed" => {
                self.finish(id);
                on_reply.emit(Reply::Failed(id, text));
            }
            "estimate-progress" => {
                let mut parts = text.split('/').map(|n| n.parse::<usize>().unwrap_or(0));
                let (done, total) = (parts.next().unwrap_or(0), parts.next().unwrap_or(0));
                on_reply.emit(Reply::EstimateProgress(id, done, total));
            }
            "estimate-done" => {
                self.inner.borrow_mut().estimating = None;
                match serde_json::from_str::<TextureEstimate>(&text) {
                    Ok(e) => on_reply.emit(Reply::EstimateDone(id, e)),
                    Err(e) => on_reply.emit(Reply::EstimateFailed(id, format!("the estimate answered nonsense ({e})"))),
                }
            }
            "estimate-failed" => {
                self.inner.borrow_mut().estimating = None;
                on_reply.emit(Reply::EstimateFailed(id, text));
            }
            _ => {}
        }
    }

    fn finish(&self, id: u32) {
        let mut inner = self.inner.borrow_mut();
        if inner.busy.as_ref().is_some_and(|(busy, _)| *busy == id) {
            inner.busy = None;
        }
    }

    fn on_worker_error(&self, message: String) {
        let (ready, busy) = {
            let mut inner = self.inner.borrow_mut();
            let ready = inner.worker.as_ref().is_some_and(|r| r.ready);
            if let Some(run) = inner.worker.take() {
                run.worker.terminate();
            }
            (ready, inner.busy.take())
        };
        web_sys::console::error_1(&format!("lise: analysis worker failed: {message}").into());
        let estimating = self.inner.borrow_mut().estimating.take();
        if let Some(id) = estimating {
            // Most likely the GPU took the worker down. The photo on the page
            // is intact; reload it into a fresh worker and use the CPU from
            // now on.
            let (on_reply, last) = {
                let mut inner = self.inner.borrow_mut();
                inner.gpu_failed = true;
                (inner.on_reply.clone(), inner.last_file.clone())
            };
            on_reply.emit(Reply::EstimateFailed(
                id,
                format!("the estimate stopped unexpectedly ({message}); run it again: it will use the CPU"),
            ));
            if let Some((photo, file)) = last {
                self.reload(photo, file);
            }
            return;
        }
        if ready {
            // It ran and then broke on this photo: report it; the next photo
            // gets a fresh worker.
            if let Some((id, _)) = busy {
                let on_reply = self.inner.borrow().on_reply.clone();
                on_reply.emit(Reply::Failed(
                    id,
                    format!("the analysis stopped unexpectedly ({message})"),
                ));
            }
        } else {
            // It never started: do this and every later photo on the page.
            self.inner.borrow_mut().no_worker = true;
            if let Some((id, file)) = busy {
                self.run_on_page(id, file);
            }
        }
    }

    /// Gives a fresh worker the photo again under its id, so that an
    /// estimate can run on it; its replies change nothing on the page.
    fn reload(&self, id: u32, file: File) {
        if self.ensure_worker() {
            let inner = self.inner.borrow();
            if let Some(run) = &inner.worker {
                let _ = run.worker.post_message(&message(&[("id", id.into()), ("file", file.into())]));
            }
        }
    }

    /// The fallback: the same steps on the page, yielding between them so
    /// that the progress shows and input is handled.
    fn run_on_page(&self, id: u32, file: File) {
        let on_reply = self.inner.borrow().on_reply.clone();
        self.inner.borrow_mut().page_job = id;
        let inner = self.inner.clone();
        let texture = inner.borrow().page_texture.clone();
        let superseded = move || inner.borrow().page_job != id;
        wasm_bindgen_futures::spawn_local(async move {
            on_reply.emit(Reply::Progress(id, Stage::Reading));
            let bytes = match analysis::read_bytes(&file).await {
                Ok(b) => b,
                Err(m) => return on_reply.emit(Reply::Failed(id, m)),
            };
            on_reply.emit(Reply::Progress(id, Stage::Decoding));
            next_frame().await;
            if superseded() {
                return;
            }
            let t0 = now_ms();
            let decoded = analysis::decode(&bytes);
            drop(bytes);
            let gray = match decoded {
                Ok(g) => g,
                Err(m) => return on_reply.emit(Reply::Failed(id, m)),
            };
            let t1 = now_ms();
            on_reply.emit(Reply::Progress(id, Stage::Detecting));
            next_frame().await;
            if superseded() {
                return;
            }
            let detections = analysis::detect_markers(&gray);
            let t2 = now_ms();
            let markers = detections.iter().map(FoundMarker::from).collect();
            let result = analysis::analysis(&gray, markers, t1 - t0, t2 - t1, "page");
            let preview = analysis::make_preview(&file, &gray).await;
            texture.keep_photo(Photo { id, gray, markers: detections });
            if superseded() {
                if let Some(bitmap) = preview {
                    bitmap.close();
                }
                return;
            }
            on_reply.emit(Reply::Done(id, result, preview));
        });
    }
}

/// Lets the browser render and handle input before the next heavy step.
async fn next_frame() {
    gloo_timers::future::TimeoutFuture::new(20).await;
}

/// A message for the worker: a plain object with these fields.
fn message(fields: &[(&str, JsValue)]) -> js_sys::Object {
    let msg = js_sys::Object::new();
    for (name, value) in fields {
        let _ = Reflect::set(&msg, &(*name).into(), value);
    }
    msg
}

/// The backend asked for in the page's address (`?backend=webgpu`, `cpu`
/// or `auto`, the default: the faster of the two in a warm-up).
fn backend_setting() -> Prefer {
    let search = web_sys::window()
        .and_then(|w| Reflect::get(&w, &"location".into()).ok())
        .and_then(|l| Reflect::get(&l, &"search".into()).ok())
        .and_then(|s| s.as_string())
        .unwrap_or_default();
    let value = web_sys::UrlSearchParams::new_with_str(&search).ok().and_then(|p| p.get("backend"));
    Prefer::from_setting(value.as_deref().unwrap_or("auto"))
}

/// The URL of the app's wasm binary: Trunk preloads it too; its name is the
/// module's with `_bg.wasm` for `.js`.
fn wasm_url(document: &Document, glue: &str) -> String {
    let base = document.base_uri().ok().flatten().unwrap_or_default();
    if let Ok(Some(link)) = document.query_selector("link[rel=preload][href$='_bg.wasm']")
        && let Some(href) = link.get_attribute("href")
        && let Ok(u) = web_sys::Url::new_with_base(&href, &base)
    {
        return u.href();
    }
    format!("{}_bg.wasm", glue.strip_suffix(".js").unwrap_or(glue))
}

/// The URL of this app's wasm-bindgen module, which the worker imports to run
/// the same code. Trunk preloads it (`<link rel="modulepreload">`) and imports
/// it from an inline module script; either names it.
fn glue_url(document: &Document) -> Option<String> {
    let base = document.base_uri().ok().flatten().unwrap_or_default();
    let absolute = |href: &str| {
        web_sys::Url::new_with_base(href, &base)
            .ok()
            .map(|u| u.href())
    };
    let is_glue = |href: &str| {
        let name = href.rsplit('/').next().unwrap_or(href);
        name.starts_with("lise-web") && name.ends_with(".js")
    };
    if let Ok(links) = document.query_selector_all("link[rel=modulepreload]") {
        for i in 0..links.length() {
            let href = links
                .item(i)
                .and_then(|n| n.dyn_into::<web_sys::Element>().ok())
                .and_then(|e| e.get_attribute("href"));
            if let Some(href) = href.filter(|h| is_glue(h)) {
                return absolute(&href);
            }
        }
    }
    if let Ok(scripts) = document.query_selector_all("script[type=module]") {
        for i in 0..scripts.length() {
            let text = scripts
                .item(i)
                .and_then(|n| n.text_content())
                .unwrap_or_default();
            for quote in ['\'', '"'] {
                for piece in text.split(quote) {
                    if is_glue(piece) && !piece.contains(char::is_whitespace) {
                        return absolute(piece);
                    }
                }
            }
        }
    }
    None
}
