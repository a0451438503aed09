//! Imported and tuned model files kept on the device, in the browser's
//! Cache Storage under a same-origin URL of their own (named by a hash of
//! their content): the one imported model, and one tuned model per
//! structure.
//! The worker stores a file there once it has checked it, and reads it back
//! to estimate, offline too; the page only remembers which one is in use
//! (see `model_store`).

use super::photo_analysis::describe;
use js_sys::{Promise, Reflect};
use wasm_bindgen::{JsCast, JsValue};
use wasm_bindgen_futures::JsFuture;

/// The Cache Storage cache of imported models (not the service worker's).
const CACHE: &str = "imported-models";

/// The path, under the app's base URL, an imported file with these bytes is kept at.
pub fn imported_path(bytes: &[u8]) -> String {
    format!("models/imported/{:016x}.lise", fnv1a(bytes))
}

/// The path a model tuned to `structure` (its key) with these bytes is kept at.
pub fn tuned_path(structure: &str, bytes: &[u8]) -> String {
    format!("models/tuned/{:016x}-{:016x}.lise", fnv1a(structure.as_bytes()), fnv1a(bytes))
}

/// What the URLs of the files a file at `url` replaces start with: the
/// folder of an imported one, the folder and structure of a tuned one.
fn replaces(url: &str) -> &str {
    let folder = url.rfind('/').map_or(0, |i| i + 1);
    let cut = url[folder..].rfind('-').map_or(folder, |i| folder + i + 1);
    &url[..cut]
}

/// Keeps `bytes` under `url`: the file it replaces (the imported model
/// before, the structure's tuned model before) goes.
pub async fn keep(url: &str, bytes: &[u8]) -> Result<(), String> {
    let cache = open_cache().await?;
    let family = replaces(url);
    for key in js_array(call(&cache, "keys", &[]).await?) {
        let key_url = Reflect::get(&key, &"url".into()).ok().and_then(|u| u.as_string()).unwrap_or_default();
        if key_url.starts_with(family) {
            let _ = call(&cache, "delete", &[key]).await;
        }
    }
    let body = js_sys::Uint8Array::from(bytes);
    let response = Reflect::construct(&global_fn("Response")?, &js_sys::Array::of1(&body)).map_err(|e| describe(&e))?;
    call(&cache, "put", &[url.into(), response])
        .await
        .map(drop)
        .map_err(|e| format!("the model could not be kept on this device ({e})"))
}

/// The bytes kept for `url`, if any. Asking never creates the cache.
pub async fn cached_bytes(url: &str) -> Option<Vec<u8>> {
    let caches = caches().ok()?;
    if call(&caches, "has", &[CACHE.into()]).await.ok()?.as_bool() != Some(true) {
        return None;
    }
    let cache = open_cache().await.ok()?;
    let response = call(&cache, "match", &[url.into()]).await.ok().filter(|r| !r.is_undefined())?;
    let buffer = call(&response, "arrayBuffer", &[]).await.ok()?;
    Some(js_sys::Uint8Array::new(&buffer).to_vec())
}

async fn open_cache() -> Result<JsValue, String> {
    call(&caches()?, "open", &[CACHE.into()]).await
}

fn caches() -> Result<JsValue, String> {
    Reflect::get(&js_sys::global(), &"caches".into())
        .ok()
        .filter(|c| !c.is_undefined())
        .ok_or_else(|| "this browser cannot keep files (no Cache Storage; a private window?)".into())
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
