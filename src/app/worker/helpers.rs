//! The analysis worker's helpers: dedicated workers that this worker starts
//! (the same `worker.js` and module), each with its own copy of the model
//! on the CPU, reading batches of an estimate on the other cores while this
//! worker reads its own ([`crate::inference::spread`]). Wasm here has no
//! threads (an atomics build needs nightly's std and a cross-origin isolated
//! page, which a plain static host and the offline copy do not give), but
//! workers run on cores of their own, and a batch of inputs is a transfer,
//! not a copy.
//!
//! The helper side is [`serve_helper`]: `{ kind: "helper-start", name,
//! bytes }` loads the model file's bytes (sent once by this worker, which
//! read them) and reads warm-up batches, so that the first estimate does
//! not run on the browser's unoptimised first compile of the network;
//! it answers `"helper-ready"` (text: its memory, MB) or `"helper-failed"`.
//! `{ kind: "helper-photo", photo, width, height, pixels }` gives it the
//! photo being estimated (its grayscale levels, once per photo), and `{ id,
//! kind: "predict", photo, views }` (`views`: a batch's
//! [`View`](crate::estimate::View)s as JSON) has it cut and read a batch of
//! that photo: `"predicted"` (text: the scales as JSON) or
//! `"predict-failed"`. Only a few numbers a patch go back and forth: the
//! helper cuts its own patches, which is about a third of the work.

use crate::app::photo_analysis::describe;
use crate::app::protocol::{Answer, Ask};
use crate::estimate::{BatchPlan, PredictError, View, cut_views};
use crate::inference::spread::{Helper, Reading};
use crate::inference::{Engine, now_ms, yield_now};
use crate::model_file;
use burn::tensor::Device;
use js_sys::{Function, Object, Promise, Reflect, Uint8Array};
use std::cell::{Cell, RefCell};
use std::collections::HashMap;
use std::rc::Rc;
use wasm_bindgen::JsCast;
use wasm_bindgen::prelude::*;
use wasm_bindgen_futures::JsFuture;
use web_sys::{DedicatedWorkerGlobalScope, MessageEvent, Worker, WorkerOptions, WorkerType};

/// Warm-up: a helper reads batches of two inputs, at least [`WARM_UP_MIN`]
/// of them and until [`WARM_UP_MS`] have passed (at most
/// [`WARM_UP_MAX`]), before it says it is ready: the browser first runs
/// wasm through a quick compile and optimises a function only once it has
/// run a while, and the analysis worker's own copy has run its warm-up
/// and estimates before.
const WARM_UP_MIN: usize = 3;
const WARM_UP_MAX: usize = 40;
const WARM_UP_MS: f64 = 300.0;

/// Helpers started for one model file.
pub struct HelperPool {
    model_url: String,
    helpers: Vec<HelperWorker>,
}

impl HelperPool {
    /// `count` helpers for the model at `model_url`, each sent `bytes`. A
    /// helper that cannot be started is left out (with a console line): the
    /// estimate does not need it.
    pub fn start(model_url: &str, bytes: &[u8], count: usize) -> HelperPool {
        let name = model_url.rsplit('/').next().unwrap_or(model_url);
        // One copy out of wasm memory for all of them (each message copies it again).
        let bytes = Uint8Array::from(bytes);
        let helpers = (0..count)
            .filter_map(|_| {
                HelperWorker::start(name, &bytes)
                    .map_err(|why| web_sys::console::warn_1(&format!("lise: no helper worker ({why})").into()))
                    .ok()
            })
            .collect();
        HelperPool { model_url: model_url.to_owned(), helpers }
    }

    /// Whether this pool is `count` helpers for `model_url` (failed ones count:
    /// starting them again would fail again).
    pub fn is_for(&self, model_url: &str, count: usize) -> bool {
        self.model_url == model_url && self.helpers.len() == count
    }

    pub fn helpers(&self) -> Vec<&dyn Helper> {
        self.helpers.iter().map(|h| h as &dyn Helper).collect()
    }

    /// Gives every helper the photo `id` (whose levels are `gray`), unless
    /// it has it already: each keeps one photo, the last one sent.
    pub fn show_photo(&self, id: u32, gray: &image::GrayImage) {
        let pending: Vec<&HelperWorker> = self.helpers.iter().filter(|h| h.photo.get() != Some(id)).collect();
        if pending.is_empty() {
            return;
        }
        let pixels = Uint8Array::from(gray.as_raw().as_slice());
        for helper in pending {
            helper.send_photo(id, gray.width(), gray.height(), &pixels);
        }
    }
}

/// What a helper's messages settle: its start, and each batch out with it.
#[derive(Default)]
struct Shared {
    ready: Cell<bool>,
    failed: Cell<bool>,
    /// Each batch's promise's resolve and reject, by the request's id.
    pending: RefCell<HashMap<u32, (Function, Function)>>,
}

impl Shared {
    /// The helper is gone: every batch out with it fails (and is read by
    /// the analysis worker instead).
    fn fail(&self, why: &str) {
        self.failed.set(true);
        for (_, (_, reject)) in self.pending.borrow_mut().drain() {
            let _ = reject.call1(&JsValue::NULL, &why.into());
        }
    }
}

/// One helper worker, stopped when dropped.
struct HelperWorker {
    worker: Worker,
    shared: Rc<Shared>,
    next_id: Cell<u32>,
    /// The photo it was sent last.
    photo: Cell<Option<u32>>,
    _on_message: Closure<dyn FnMut(MessageEvent)>,
    _on_error: Closure<dyn FnMut(web_sys::Event)>,
}

impl HelperWorker {
    fn start(model_name: &str, bytes: &Uint8Array) -> Result<HelperWorker, String> {
        let script = Reflect::get(&js_sys::global(), &"location".into())
            .ok()
            .and_then(|l| Reflect::get(&l, &"href".into()).ok())
            .and_then(|h| h.as_string())
            .ok_or("this worker does not know its own script")?;
        let options = WorkerOptions::new();
        options.set_type(WorkerType::Module);
        options.set_name("lise-helper");
        let worker = Worker::new_with_options(&script, &options).map_err(|e| describe(&e))?;
        let shared = Rc::new(Shared::default());
        let on_message = {
            let shared = shared.clone();
            Closure::<dyn FnMut(MessageEvent)>::new(move |event: MessageEvent| settle(&shared, &event.data()))
        };
        let on_error = {
            let shared = shared.clone();
            Closure::<dyn FnMut(web_sys::Event)>::new(move |_| shared.fail("the helper worker stopped"))
        };
        worker.set_onmessage(Some(on_message.as_ref().unchecked_ref()));
        worker.set_onerror(Some(on_error.as_ref().unchecked_ref()));
        let msg = Object::new();
        let _ = Reflect::set(&msg, &"kind".into(), &Ask::HelperStart.name().into());
        let _ = Reflect::set(&msg, &"name".into(), &model_name.into());
        let _ = Reflect::set(&msg, &"bytes".into(), bytes);
        worker.post_message(&msg).map_err(|e| describe(&e))?;
        Ok(HelperWorker {
            worker,
            shared,
            next_id: Cell::new(1),
            photo: Cell::new(None),
            _on_message: on_message,
            _on_error: on_error,
        })
    }

    /// Sends photo `id`'s levels (copied: every helper needs its own).
    fn send_photo(&self, id: u32, width: u32, height: u32, pixels: &Uint8Array) {
        let msg = Object::new();
        let _ = Reflect::set(&msg, &"kind".into(), &Ask::HelperPhoto.name().into());
        let _ = Reflect::set(&msg, &"photo".into(), &id.into());
        let _ = Reflect::set(&msg, &"width".into(), &width.into());
        let _ = Reflect::set(&msg, &"height".into(), &height.into());
        let _ = Reflect::set(&msg, &"pixels".into(), pixels);
        match self.worker.post_message(&msg) {
            Ok(()) => self.photo.set(Some(id)),
            Err(e) => self.shared.fail(&describe(&e)),
        }
    }
}

/// Settles what a helper's answer `data` is about.
fn settle(shared: &Shared, data: &JsValue) {
    let get = |k: &str| Reflect::get(data, &k.into()).ok();
    let text = get("text").and_then(|t| t.as_string()).unwrap_or_default();
    let id = get("id").and_then(|v| v.as_f64()).unwrap_or(0.0) as u32;
    match get("kind").and_then(|k| k.as_string()).as_deref().and_then(Answer::from_name) {
        Some(Answer::HelperReady) => {
            shared.ready.set(true);
            web_sys::console::info_1(&format!("lise: helper worker ready ({text} MB of memory)").into());
        }
        Some(Answer::HelperFailed) => {
            web_sys::console::warn_1(&format!("lise: a helper worker could not start ({text})").into());
            shared.fail(&text);
        }
        Some(Answer::Predicted) => {
            if let Some((resolve, _)) = shared.pending.borrow_mut().remove(&id) {
                let _ = resolve.call1(&JsValue::NULL, &text.into());
            }
        }
        Some(Answer::PredictFailed) => {
            if let Some((_, reject)) = shared.pending.borrow_mut().remove(&id) {
                let _ = reject.call1(&JsValue::NULL, &text.into());
            }
        }
        _ => {}
    }
}

impl Drop for HelperWorker {
    fn drop(&mut self) {
        self.worker.terminate();
        self.shared.fail("the helper worker was stopped");
    }
}

impl Helper for HelperWorker {
    fn is_ready(&self) -> bool {
        self.shared.ready.get() && !self.shared.failed.get()
    }

    fn read(&self, plan: &BatchPlan) -> Reading {
        let id = self.next_id.replace(self.next_id.get() + 1);
        let shared = self.shared.clone();
        let promise = Promise::new(&mut |resolve, reject| {
            shared.pending.borrow_mut().insert(id, (resolve, reject));
        });
        let count = plan.views.len();
        let sent = serde_json::to_string(&plan.views).map_err(|e| e.to_string()).and_then(|views| {
            let msg = Object::new();
            let _ = Reflect::set(&msg, &"id".into(), &id.into());
            let _ = Reflect::set(&msg, &"kind".into(), &Ask::Predict.name().into());
            let _ = Reflect::set(&msg, &"photo".into(), &self.photo.get().unwrap_or(0).into());
            let _ = Reflect::set(&msg, &"views".into(), &views.into());
            self.worker.post_message(&msg).map_err(|e| describe(&e))
        });
        if let Err(why) = sent {
            self.shared.fail(&why);
        }
        Box::pin(async move {
            let text = JsFuture::from(promise).await.map_err(|e| PredictError(describe(&e)))?;
            let scales: Vec<f32> = serde_json::from_str(&text.as_string().unwrap_or_default())
                .map_err(|e| PredictError(format!("a helper answered nonsense ({e})")))?;
            if scales.len() != count {
                return Err(PredictError(format!("a helper read {} of {count} patches", scales.len())));
            }
            Ok(scales)
        })
    }
}

thread_local! {
    /// A helper's own copy of the model.
    static ENGINE: RefCell<Option<Engine>> = const { RefCell::new(None) };
    /// The photo a helper cuts its batches from, with its id.
    static PHOTO: RefCell<Option<(u32, image::GrayImage)>> = const { RefCell::new(None) };
}

/// Answers the helper messages of [`Ask::HelperStart`] and [`Ask::Predict`]
/// (this worker is then a helper of another).
pub fn serve_helper(scope: &DedicatedWorkerGlobalScope, ask: Ask, data: &JsValue) {
    let get = |k: &str| Reflect::get(data, &k.into()).ok();
    let id = get("id").and_then(|v| v.as_f64()).unwrap_or(0.0) as u32;
    let scope = scope.clone();
    match ask {
        Ask::HelperStart => {
            let name = get("name").and_then(|v| v.as_string()).unwrap_or_default();
            let bytes = get("bytes").map(|b| Uint8Array::new(&b).to_vec()).unwrap_or_default();
            wasm_bindgen_futures::spawn_local(async move {
                match start_engine(&bytes, &name).await {
                    Ok(()) => super::post(&scope, id, Answer::HelperReady, &memory_mb(), None),
                    Err(why) => super::post(&scope, id, Answer::HelperFailed, &why, None),
                }
            });
        }
        Ask::HelperPhoto => {
            let number = |k: &str| get(k).and_then(|v| v.as_f64()).unwrap_or(0.0) as u32;
            let pixels = get("pixels").map(|b| Uint8Array::new(&b).to_vec()).unwrap_or_default();
            let photo = image::GrayImage::from_raw(number("width"), number("height"), pixels);
            PHOTO.with(|p| *p.borrow_mut() = photo.map(|gray| (number("photo"), gray)));
        }
        Ask::Predict => {
            let photo = get("photo").and_then(|v| v.as_f64()).unwrap_or(0.0) as u32;
            let views = get("views").and_then(|v| v.as_string()).unwrap_or_default();
            let read = serde_json::from_str::<Vec<View>>(&views)
                .map_err(|e| format!("unreadable views ({e})"))
                .and_then(|views| read_views(photo, &views));
            match read.and_then(|s| serde_json::to_string(&s).map_err(|e| e.to_string())) {
                Ok(json) => super::post(&scope, id, Answer::Predicted, &json, None),
                Err(why) => super::post(&scope, id, Answer::PredictFailed, &why, None),
            }
        }
        _ => {}
    }
}

/// This worker's wasm memory, MB (it only grows: its peak so far), as
/// `www/worker.js` keeps it.
fn memory_mb() -> String {
    let memory = Reflect::get(&js_sys::global(), &"liseMemory".into()).unwrap_or_default();
    let buffer = Reflect::get(&memory, &"buffer".into()).unwrap_or_default();
    let bytes = Reflect::get(&buffer, &"byteLength".into()).ok().and_then(|b| b.as_f64());
    bytes.map_or_else(|| "?".into(), |b| format!("{:.0}", b / 1e6))
}

async fn start_engine(bytes: &[u8], name: &str) -> Result<(), String> {
    let model = model_file::from_bytes(bytes, name, &Device::flex()).map_err(|e| e.to_string())?;
    let mut engine = Engine::cpu(model);
    let side = engine.input_px() as usize;
    let warm_up = vec![vec![0.0f32; side * side]; 2];
    let t0 = now_ms();
    for k in 0..WARM_UP_MAX {
        if k >= WARM_UP_MIN && now_ms() - t0 >= WARM_UP_MS {
            break;
        }
        read_now(&mut engine, &warm_up)?;
        yield_now().await;
    }
    ENGINE.with(|e| *e.borrow_mut() = Some(engine));
    Ok(())
}

/// `views` of the kept photo `photo`, cut and read by the helper's model.
fn read_views(photo: u32, views: &[View]) -> Result<Vec<f32>, String> {
    ENGINE.with(|e| {
        let mut engine = e.borrow_mut();
        let engine = engine.as_mut().ok_or("the helper has no model")?;
        let inputs = PHOTO.with(|p| match p.borrow().as_ref() {
            Some((id, gray)) if *id == photo => Ok(cut_views(gray, views, engine.input_px())),
            _ => Err(format!("the helper does not hold photo {photo}")),
        })?;
        read_now(engine, &inputs)
    })
}

/// The scales of `inputs`, on the CPU (whose read is ready at once).
fn read_now(engine: &mut Engine, inputs: &[Vec<f32>]) -> Result<Vec<f32>, String> {
    let mut read = std::pin::pin!(engine.predict(inputs));
    let mut cx = std::task::Context::from_waker(std::task::Waker::noop());
    match read.as_mut().poll(&mut cx) {
        std::task::Poll::Ready(scales) => scales.map_err(|e| e.0),
        std::task::Poll::Pending => Err("the CPU read waited".into()),
    }
}
