//! The model the app estimates with: the bundled demo model, or one the
//! engineer imported, kept on the device across visits.
//!
//! An imported file is checked in full (metadata and weights, as it would be
//! loaded) before anything changes, so a wrong file never replaces a
//! working model. It is kept in the browser's Cache Storage under a
//! same-origin URL of its own (its content hash in the name), which both the
//! page and the analysis worker can read, offline too; localStorage remembers
//! which one is in use.

use super::analysis::describe;
use crate::model_file::{self, ModelMeta};
use burn::tensor::Device;
use js_sys::{Promise, Reflect};
use wasm_bindgen::{JsCast, JsValue};
use wasm_bindgen_futures::JsFuture;

/// Where the bundled model is served, relative to the app's base URL.
pub const BUNDLED_MODEL: &str = "models/demo.lise";
/// The Cache Storage cache of imported models (not the service worker's).
const CACHE: &str = "imported-models";
const CHOICE_KEY: &str = "lise.model";

/// The model in use, as the page shows it.
#[derive(Debug, Clone, PartialEq)]
pub struct ModelChoice {
    pub name: String,
    /// Absolute URL the worker loads it from.
    pub url: String,
    pub meta: ModelMeta,
    pub imported: bool,
}

/// An absolute URL for `path` under the app's base.
pub fn app_url(path: &str) -> String {
    let base = web_sys::window()
        .and_then(|w| w.document())
        .and_then(|d| d.base_uri().ok().flatten())
        .unwrap_or_default();
    web_sys::Url::new_with_base(path, &base).map(|u| u.href()).unwrap_or_else(|_| path.into())
}

/// Checks `bytes` as a model file named `name` (metadata and weights) and
/// keeps it as the model in use.
pub async fn import(name: &str, bytes: &[u8]) -> Result<ModelChoice, String> {
    let loaded = model_file::from_bytes(bytes, name, &Device::flex()).map_err(|e| e.to_string())?;
    let url = app_url(&format!("models/imported/{:016x}.lise", fnv1a(bytes)));
    let cache = open_cache().await?;
    // One imported model at a time: the older ones go.
    for key in js_array(call(&cache, "keys", &[]).await?) {
        let _ = call(&cache, "delete", &[key]).await;
    }
    let body = js_sys::Uint8Array::from(bytes);
    let response = Reflect::construct(&global_fn("Response")?, &js_sys::Array::of1(&body)).map_err(|e| describe(&e))?;
    call(&cache, "put", &[url.as_str().into(), response]).await.map_err(|e| format!("the model could not be kept on this device ({e})"))?;
    remember(&format!("{url}\n{name}"));
    Ok(ModelChoice { name: name.into(), url, meta: loaded.meta, imported: true })
}

/// The imported model remembered from an earlier visit, if it is still
/// kept and still readable.
pub async fn remembered() -> Option<ModelChoice> {
    let choice = web_sys::window()?.local_storage().ok()??.get_item(CHOICE_KEY).ok()??;
    let (url, name) = choice.split_once('\n')?;
    let bytes = cached_bytes(url).await?;
    let meta = model_file::read_meta(&bytes, name).ok()?;
    Some(ModelChoice { name: name.into(), url: url.into(), meta, imported: true })
}

/// Goes back to the bundled model.
pub fn forget() {
    if let Some(s) = web_sys::window().and_then(|w| w.local_storage().ok().flatten()) {
        let _ = s.remove_item(CHOICE_KEY);
    }
}

fn remember(choice: &str) {
    if let Some(s) = web_sys::window().and_then(|w| w.local_storage().ok().flatten()) {
        let _ = s.set_item(CHOICE_KEY, choice);
    }
}

/// The bytes kept for `url` in the imported-models cache (page or worker).
pub async fn cached_bytes(url: &str) -> Option<Vec<u8>> {
    let cache = open_cache().await.ok()?;
    let response = call(&cache, "match", &[url.into()]).await.ok().filter(|r| !r.is_undefined())?;
    let buffer = call(&response, "arrayBuffer", &[]).await.ok()?;
    Some(js_sys::Uint8Array::new(&buffer).to_vec())
}

async fn open_cache() -> Result<JsValue, String> {
    let caches = Reflect::get(&js_sys::global(), &"caches".into())
        .ok()
        .filter(|c| !c.is_undefined())
        .ok_or("this browser cannot keep files (no Cache Storage; a private window?)")?;
    call(&caches, "open", &[CACHE.into()]).await
}

/// `target.method(args…)`, awaited when it returns a promise.
async fn call(target: &JsValue, method: &str, args: &[JsValue]) -> Result<JsValue, String> {
    let f: js_sys::Function = Reflect::get(target, &method.into())
        .ok()
        .and_then(|f| f.dyn_into().ok())
        .ok_or_else(|| format!("{method} is missing"))?;
    let args: js_sys::Array = args.iter().collect();
    let value = f.apply(target, &args).map_err(|e| describe(&e))?;
    match value.dyn_into::<Promise>() {
        Ok(p) => JsFuture::from(p).await.map_err(|e| describe(&e)),
        Err(v) => Ok(v),
    }
}

fn global_fn(name: &str) -> Result<js_sys::Function, String> {
    Reflect::get(&js_sys::global(), &name.into())
        .ok()
        .and_then(|f| f.dyn_into().ok())
        .ok_or_else(|| format!("{name} is missing"))
}

fn js_array(v: JsValue) -> Vec<JsValue> {
    v.dyn_into::<js_sys::Array>().map(|a| a.iter().collect()).unwrap_or_default()
}

/// 64-bit FNV-1a: a name that changes with the content.
fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3))
}
