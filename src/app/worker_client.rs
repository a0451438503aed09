//! The page's side of the analysis: hands each photo, estimate and model
//! file to the dedicated worker (the `lise-worker` module), so that decoding
//! a 20 MP photo, searching it for markers and running the network never
//! freeze the page, and the page's own module stays small.

use super::photo_analysis::describe;
use super::protocol::{Analysis, Answer, Ask, EngineReady, ModelInfo, Stage, TextureEstimate};
use js_sys::Reflect;
use std::cell::RefCell;
use std::rc::Rc;
use wasm_bindgen::JsCast;
use wasm_bindgen::prelude::*;
use web_sys::{Event, File, ImageBitmap, MessageEvent, Worker, WorkerOptions, WorkerType};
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
    /// A model described (and, for an import, checked and kept).
    Model(ModelInfo),
    /// A model that could not be read or was refused, and why.
    ModelFailed {
        name: String,
        url: String,
        imported: bool,
        message: String,
    },
}

/// Runs one photo at a time; a new photo cancels the one in progress.
#[derive(Clone)]
pub struct Analyser {
    inner: Rc<RefCell<Inner>>,
}

struct Inner {
    on_reply: Callback<Reply>,
    worker: Option<Running>,
    /// The photo job the worker holds.
    busy: Option<u32>,
    /// The model requests the worker holds.
    models: Vec<ModelRequest>,
    /// Ids for model requests, apart from the app's job ids.
    next_model_id: u32,
    /// The texture estimate the worker runs now.
    estimating: Option<u32>,
    /// The last photo given, to reload it into a fresh worker.
    last_file: Option<(u32, File)>,
    /// Set once the worker died during an estimate: later ones use the CPU.
    gpu_failed: bool,
    /// The calibration requests the worker holds, answered through promises.
    asked: Vec<Asked>,
}

/// A request whose answer settles a promise: resolved with the answer
/// (`{ text, bytes? }`), rejected with why, told of progress on the way.
struct Asked {
    id: u32,
    resolve: js_sys::Function,
    reject: js_sys::Function,
    on_progress: Option<Callback<(usize, usize)>>,
}

/// An answer to [`Analyser::ask`]: its text and, for examples, their pixels.
pub struct Answered {
    pub text: String,
    pub bytes: Option<Vec<u8>>,
}

struct ModelRequest {
    id: u32,
    name: String,
    url: String,
    imported: bool,
    /// The message as posted, to post again to a worker that replaces the
    /// one that was asked.
    msg: js_sys::Object,
}

impl ModelRequest {
    fn failed(self, message: String) -> Reply {
        Reply::ModelFailed { name: self.name, url: self.url, imported: self.imported, message }
    }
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
                busy: None,
                models: Vec::new(),
                next_model_id: 1 << 30,
                estimating: None,
                last_file: None,
                gpu_failed: false,
                asked: Vec::new(),
            })),
        };
        // The worker starts with the first request (the model's description,
        // asked for just after the first render), not during that render.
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
        let sent =
            self.send(&message(&[("id", id.into()), ("kind", Ask::Analyse.name().into()), ("file", file.into())]));
        match sent {
            Ok(()) => self.inner.borrow_mut().busy = Some(id),
            Err(why) => self.reply(Reply::Failed(id, why)),
        }
    }

    /// Describes the model file at the absolute URL `url`, named `name`.
    pub fn describe_model(&self, url: &str, name: &str, imported: bool) {
        self.ask_model(name, url, imported, &[("kind", Ask::ModelInfo.name().into()), ("imported", imported.into())]);
    }

    /// Has the worker check `bytes` as a model file named `name` and, if it
    /// is one, keep it on the device as the imported model.
    pub fn import_model(&self, name: &str, bytes: &[u8]) {
        let url = super::model_store::app_url(&super::model_cache::imported_path(bytes));
        let array = js_sys::Uint8Array::from(bytes);
        self.ask_model(name, &url, true, &[("kind", Ask::ModelImport.name().into()), ("bytes", array.buffer().into())]);
    }

    fn ask_model(&self, name: &str, url: &str, imported: bool, fields: &[(&str, JsValue)]) {
        let id = {
            let mut inner = self.inner.borrow_mut();
            inner.next_model_id += 1;
            inner.next_model_id
        };
        let mut all = vec![("id", JsValue::from(id)), ("name", name.into()), ("model", url.into())];
        all.extend(fields.iter().cloned());
        let request = ModelRequest { id, name: name.into(), url: url.into(), imported, msg: message(&all) };
        self.send_model_request(request);
    }

    fn send_model_request(&self, request: ModelRequest) {
        match self.send(&request.msg) {
            Ok(()) => self.inner.borrow_mut().models.push(request),
            Err(why) => self.reply(request.failed(why)),
        }
    }

    /// Asks the worker `kind` with `fields` and waits for its answer;
    /// `on_progress` hears `done/total` on the way. An error is the
    /// worker's message for the user.
    pub async fn ask(
        &self,
        kind: Ask,
        fields: &[(&str, JsValue)],
        on_progress: Option<Callback<(usize, usize)>>,
    ) -> Result<Answered, String> {
        let id = {
            let mut inner = self.inner.borrow_mut();
            inner.next_model_id += 1;
            inner.next_model_id
        };
        let mut settle = None;
        let promise = js_sys::Promise::new(&mut |resolve, reject| settle = Some((resolve, reject)));
        let (resolve, reject) = settle.ok_or("the browser made no promise")?;
        self.inner.borrow_mut().asked.push(Asked { id, resolve, reject, on_progress });
        let mut all = vec![("id", JsValue::from(id)), ("kind", kind.name().into())];
        all.extend(fields.iter().cloned());
        if let Err(why) = self.send(&message(&all)) {
            self.take_asked(id);
            return Err(why);
        }
        let answer =
            wasm_bindgen_futures::JsFuture::from(promise).await.map_err(|e| e.as_string().unwrap_or_default())?;
        let text = Reflect::get(&answer, &"text".into()).ok().and_then(|t| t.as_string()).unwrap_or_default();
        let bytes = Reflect::get(&answer, &"bytes".into())
            .ok()
            .filter(|b| b.is_instance_of::<js_sys::Uint8Array>())
            .map(|b| js_sys::Uint8Array::new(&b).to_vec());
        Ok(Answered { text, bytes })
    }

    fn take_asked(&self, id: u32) -> Option<Asked> {
        let mut inner = self.inner.borrow_mut();
        let at = inner.asked.iter().position(|a| a.id == id)?;
        Some(inner.asked.remove(at))
    }

    /// Posts `msg` to the worker, started first if there is none.
    fn send(&self, msg: &js_sys::Object) -> Result<(), String> {
        self.ensure_worker()?;
        let inner = self.inner.borrow();
        let run = inner.worker.as_ref().ok_or("the analysis worker is not running")?;
        run.worker.post_message(msg).map_err(|e| format!("the analysis worker could not be reached ({})", describe(&e)))
    }

    fn reply(&self, reply: Reply) {
        let on_reply = self.inner.borrow().on_reply.clone();
        on_reply.emit(reply);
    }

    /// Estimates the scale of photo `photo` (the id it was analysed under)
    /// from its texture with the model at the absolute URL `model`; replies
    /// carry `id`.
    pub fn estimate(&self, id: u32, photo: u32, model: String) {
        let prefer = self.prefer();
        let msg = message(&[
            ("id", id.into()),
            ("kind", Ask::Estimate.name().into()),
            ("photo", photo.into()),
            ("model", model.as_str().into()),
            ("prefer", prefer.into()),
            ("workers", workers_setting().into()),
        ]);
        match self.send(&msg) {
            Ok(()) => self.inner.borrow_mut().estimating = Some(id),
            Err(why) => self.reply(Reply::EstimateFailed(id, why)),
        }
    }

    /// Has the worker start the model at the absolute URL `model` for photo
    /// `photo`'s estimates (or find it started), so that the button does
    /// not wait for it.
    pub async fn warm(&self, photo: u32, model: &str) -> Result<EngineReady, String> {
        let fields = [
            ("photo", photo.into()),
            ("model", model.into()),
            ("prefer", self.prefer().into()),
            ("workers", workers_setting().into()),
        ];
        let answered = self.ask(Ask::Warm, &fields, None).await?;
        serde_json::from_str(&answered.text).map_err(|e| format!("the warm-up answered nonsense ({e})"))
    }

    /// The backend the page's address asks for, unless the GPU failed here.
    fn prefer(&self) -> String {
        if self.inner.borrow().gpu_failed { "cpu".to_string() } else { backend_setting() }
    }

    /// Stops estimate `id` after its current batch.
    pub fn cancel_estimate(&self, id: u32) {
        let inner = self.inner.borrow();
        if let Some(run) = &inner.worker {
            let _ = run.worker.post_message(&message(&[("id", id.into()), ("kind", Ask::Cancel.name().into())]));
        }
    }

    fn stop_worker(&self) {
        let mut inner = self.inner.borrow_mut();
        if let Some(run) = inner.worker.take() {
            run.worker.terminate();
        }
        inner.busy = None;
        for a in std::mem::take(&mut inner.asked) {
            let _ = a.reject.call1(&JsValue::NULL, &"stopped: another photo was chosen".into());
        }
        // A model's description asked of the stopped worker would never
        // come, and the model card would wait for it for good (a photo
        // chosen while the last visit's inspection still loads): the next
        // worker is asked instead.
        let models = std::mem::take(&mut inner.models);
        let estimating = inner.estimating.take();
        drop(inner);
        for request in models {
            self.send_model_request(request);
        }
        if let Some(id) = estimating {
            self.reply(Reply::EstimateFailed(id, "stopped: another photo was chosen".into()));
        }
    }

    /// Starts the worker if there is none; why not where it cannot be.
    fn ensure_worker(&self) -> Result<(), String> {
        if self.inner.borrow().worker.is_some() {
            return Ok(());
        }
        let run = self.spawn().map_err(|why| format!("the analysis worker could not be started ({why})"))?;
        self.inner.borrow_mut().worker = Some(run);
        Ok(())
    }

    fn spawn(&self) -> Result<Running, String> {
        let url = super::model_store::app_url("worker.js");
        let options = WorkerOptions::new();
        options.set_type(WorkerType::Module);
        options.set_name("lise-analysis");
        let worker = Worker::new_with_options(&url, &options).map_err(|e| describe(&e))?;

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
        Ok(Running { worker, ready: false, _on_message: on_message, _on_error: on_error })
    }

    fn on_message(&self, data: JsValue) {
        let get = |k: &str| Reflect::get(&data, &k.into()).ok();
        let kind = get("kind").and_then(|v| v.as_string()).and_then(|k| Answer::from_name(&k));
        let id = get("id").and_then(|v| v.as_f64()).unwrap_or(0.0) as u32;
        let text = get("text").and_then(|v| v.as_string()).unwrap_or_default();
        let Some(kind) = kind else { return };
        let reply = match kind {
            Answer::Examples | Answer::Calibrated | Answer::Features | Answer::Tuned | Answer::Warmed => {
                if let Some(asked) = self.take_asked(id) {
                    let _ = asked.resolve.call1(&JsValue::NULL, &data);
                }
                return;
            }
            Answer::ExamplesFailed
            | Answer::CalibrateFailed
            | Answer::FeaturesFailed
            | Answer::TuneFailed
            | Answer::WarmFailed => {
                if let Some(asked) = self.take_asked(id) {
                    let _ = asked.reject.call1(&JsValue::NULL, &JsValue::from_str(&text));
                }
                return;
            }
            // A model checked for a promise (a tuned model kept), not for the page's state.
            Answer::Model | Answer::ModelFailed if self.inner.borrow().asked.iter().any(|a| a.id == id) => {
                if let Some(asked) = self.take_asked(id) {
                    let _ = match kind {
                        Answer::Model => asked.resolve.call1(&JsValue::NULL, &data),
                        _ => asked.reject.call1(&JsValue::NULL, &JsValue::from_str(&text)),
                    };
                }
                return;
            }
            Answer::CalibrateProgress | Answer::TuneProgress => {
                let on_progress =
                    self.inner.borrow().asked.iter().find(|a| a.id == id).and_then(|a| a.on_progress.clone());
                let mut parts = text.split('/').map(|n| n.parse::<usize>().unwrap_or(0));
                if let Some(on_progress) = on_progress {
                    on_progress.emit((parts.next().unwrap_or(0), parts.next().unwrap_or(0)));
                }
                return;
            }
            // Between the analysis worker and its helpers only.
            Answer::HelperReady | Answer::HelperFailed | Answer::Predicted | Answer::PredictFailed => return,
            Answer::Ready => {
                if let Some(run) = self.inner.borrow_mut().worker.as_mut() {
                    run.ready = true;
                }
                return;
            }
            Answer::Progress => match Stage::from_name(&text) {
                Some(stage) => Reply::Progress(id, stage),
                None => return,
            },
            Answer::Done => {
                self.finish(id);
                let bitmap = get("bitmap").and_then(|v| v.dyn_into::<ImageBitmap>().ok());
                match serde_json::from_str::<Analysis>(&text) {
                    Ok(a) => Reply::Done(id, a, bitmap),
                    Err(e) => Reply::Failed(id, format!("the analysis answered nonsense ({e})")),
                }
            }
            Answer::Failed => {
                self.finish(id);
                Reply::Failed(id, text)
            }
            Answer::EstimateProgress => {
                let mut parts = text.split('/').map(|n| n.parse::<usize>().unwrap_or(0));
                let (done, total) = (parts.next().unwrap_or(0), parts.next().unwrap_or(0));
                Reply::EstimateProgress(id, done, total)
            }
            Answer::EstimateDone => {
                self.inner.borrow_mut().estimating = None;
                match serde_json::from_str::<TextureEstimate>(&text) {
                    Ok(e) => Reply::EstimateDone(id, e),
                    Err(e) => Reply::EstimateFailed(id, format!("the estimate answered nonsense ({e})")),
                }
            }
            Answer::EstimateFailed => {
                self.inner.borrow_mut().estimating = None;
                Reply::EstimateFailed(id, text)
            }
            Answer::Model | Answer::ModelFailed => {
                let Some(request) = self.take_model_request(id) else { return };
                if kind == Answer::ModelFailed {
                    request.failed(text)
                } else {
                    match serde_json::from_str::<ModelInfo>(&text) {
                        Ok(info) => Reply::Model(info),
                        Err(e) => request.failed(format!("the worker answered nonsense ({e})")),
                    }
                }
            }
        };
        self.reply(reply);
    }

    fn finish(&self, id: u32) {
        let mut inner = self.inner.borrow_mut();
        if inner.busy == Some(id) {
            inner.busy = None;
        }
    }

    fn take_model_request(&self, id: u32) -> Option<ModelRequest> {
        let mut inner = self.inner.borrow_mut();
        let at = inner.models.iter().position(|m| m.id == id)?;
        Some(inner.models.remove(at))
    }

    /// The worker died (or never started): every request it held fails with
    /// the reason, and the next request starts a fresh one.
    fn on_worker_error(&self, message: String) {
        let (ready, busy, estimating, models) = {
            let mut inner = self.inner.borrow_mut();
            let ready = inner.worker.as_ref().is_some_and(|r| r.ready);
            if let Some(run) = inner.worker.take() {
                run.worker.terminate();
            }
            (ready, inner.busy.take(), inner.estimating.take(), std::mem::take(&mut inner.models))
        };
        let asked = std::mem::take(&mut self.inner.borrow_mut().asked);
        web_sys::console::error_1(&format!("lise: analysis worker failed: {message}").into());
        let why = if ready {
            format!("the analysis stopped unexpectedly ({message})")
        } else {
            format!("the analysis worker could not start ({message})")
        };
        for request in models {
            self.reply(request.failed(why.clone()));
        }
        for a in asked {
            let _ = a.reject.call1(&JsValue::NULL, &JsValue::from_str(&why));
        }
        if let Some(id) = busy {
            self.reply(Reply::Failed(id, why.clone()));
        }
        if let Some(id) = estimating {
            // Most likely the GPU took the worker down. The photo on the page
            // is intact; reload it into a fresh worker and use the CPU from
            // now on.
            self.inner.borrow_mut().gpu_failed = true;
            self.reply(Reply::EstimateFailed(
                id,
                format!("the estimate stopped unexpectedly ({message}); run it again: it will use the CPU"),
            ));
            let last = self.inner.borrow().last_file.clone();
            if let Some((photo, file)) = last {
                self.reload(photo, file);
            }
        }
    }

    /// Gives a fresh worker the photo again under its id, so that an
    /// estimate can run on it; its replies change nothing on the page.
    fn reload(&self, id: u32, file: File) {
        let _ = self.send(&message(&[("id", id.into()), ("file", file.into())]));
    }
}

/// A message for the worker: a plain object with these fields.
fn message(fields: &[(&str, JsValue)]) -> js_sys::Object {
    let msg = js_sys::Object::new();
    for (name, value) in fields {
        let _ = Reflect::set(&msg, &(*name).into(), value);
    }
    msg
}

/// The backend asked for in the page's address: `?backend=webgpu`, `cpu`
/// or `auto`, the default (the faster of the two in a warm-up).
pub fn backend_setting() -> String {
    url_setting("backend").unwrap_or_else(|| "auto".into())
}

/// The workers an estimate may use, as the page's address asks:
/// `?workers=N` (1: the analysis worker alone), or `auto`, the default
/// (sized from the device: `inference::spread::helpers_for`).
fn workers_setting() -> String {
    url_setting("workers").unwrap_or_else(|| "auto".into())
}

/// The value of the page address's query parameter `name`, if it has one:
/// settings for testing and benchmarking (`backend`, `workers`) that the
/// app has no control for.
fn url_setting(name: &str) -> Option<String> {
    let search = web_sys::window()
        .and_then(|w| Reflect::get(&w, &"location".into()).ok())
        .and_then(|l| Reflect::get(&l, &"search".into()).ok())
        .and_then(|s| s.as_string())
        .unwrap_or_default();
    web_sys::UrlSearchParams::new_with_str(&search).ok().and_then(|p| p.get(name))
}
