//! Inspections in the browser's IndexedDB, which keeps them across reloads,
//! crashes and offline visits, and holds photos as `Blob`s without copying
//! them into text.
//!
//! Database `lise`, version 1, two object stores keyed by the inspection's
//! id (out-of-line keys): `inspections` holds each record's JSON
//! ([`Inspection::to_json`]), `photos` its photo `Blob`. Each save or delete
//! is one transaction over both, so a record never lands without its photo;
//! a write counts as done only when its transaction completes, which is
//! where a full quota shows (the transaction aborts with
//! `QuotaExceededError`).
//!
//! It is called through `js_sys::Reflect` rather than typed bindings: the
//! typed ones would add web-sys features, and with them a long rebuild of
//! the GPU crates the same binary holds.

use super::analysis::describe;
use super::inspection::{Inspection, Summary};
use super::inspection_store::{InspectionStore, newest_first};
use js_sys::{Array, Function, Promise, Reflect};
use wasm_bindgen::JsCast;
use wasm_bindgen::prelude::*;
use wasm_bindgen_futures::JsFuture;
use web_sys::Blob;

const DATABASE: &str = "lise";
const DB_VERSION: u32 = 1;
const RECORDS: &str = "inspections";
const PHOTOS: &str = "photos";

/// An open connection to the database.
pub struct IdbStore {
    db: JsValue,
}

impl IdbStore {
    /// Opens (or creates) the database; an error says why it cannot be used.
    pub async fn open() -> Result<IdbStore, String> {
        let factory = Reflect::get(&js_sys::global(), &"indexedDB".into())
            .ok()
            .filter(|f| !f.is_undefined() && !f.is_null())
            .ok_or("this browser offers no IndexedDB")?;
        let request = call(&factory, "open", &[DATABASE.into(), DB_VERSION.into()])?;
        let upgrade = Closure::<dyn FnMut(JsValue)>::new({
            let request = request.clone();
            move |_| {
                if let Ok(db) = Reflect::get(&request, &"result".into()) {
                    create_stores(&db);
                }
            }
        });
        let _ = Reflect::set(&request, &"onupgradeneeded".into(), upgrade.as_ref());
        settle(&request, "success", &["error", "blocked"]).await.map_err(|e| format!("the device's storage could not be opened ({e})"))?;
        drop(upgrade);
        let db = Reflect::get(&request, &"result".into()).map_err(|e| describe(&e))?;
        Ok(IdbStore { db })
    }

    /// A transaction over both stores.
    fn transaction(&self, mode: &str) -> Result<JsValue, String> {
        let stores = Array::of2(&RECORDS.into(), &PHOTOS.into());
        call(&self.db, "transaction", &[stores.into(), mode.into()])
    }
}

/// The two stores, made on the first visit (and on any later upgrade that
/// finds them missing).
fn create_stores(db: &JsValue) {
    let names = Reflect::get(db, &"objectStoreNames".into()).unwrap_or(JsValue::UNDEFINED);
    for name in [RECORDS, PHOTOS] {
        let exists = call(&names, "contains", &[name.into()]).ok().and_then(|v| v.as_bool()).unwrap_or(false);
        if !exists {
            let _ = call(db, "createObjectStore", &[name.into()]);
        }
    }
}

impl InspectionStore for IdbStore {
    async fn save(&self, record: &Inspection, photo: Option<&Blob>) -> Result<(), String> {
        let tx = self.transaction("readwrite")?;
        let id: JsValue = record.id.as_str().into();
        call(&object_store(&tx, RECORDS)?, "put", &[record.to_json().into(), id.clone()])?;
        if let Some(photo) = photo {
            call(&object_store(&tx, PHOTOS)?, "put", &[photo.into(), id])?;
        }
        settle(&tx, "complete", &["error", "abort"]).await
    }

    async fn list(&self) -> Result<Vec<Summary>, String> {
        let tx = self.transaction("readonly")?;
        let request = call(&object_store(&tx, RECORDS)?, "getAll", &[])?;
        let all = result_of(&request).await?;
        let records = all.dyn_into::<Array>().map(|a| a.iter().collect::<Vec<_>>()).unwrap_or_default();
        let items = records
            .iter()
            .filter_map(|v| v.as_string())
            .filter_map(|json| Inspection::from_json(&json).ok())
            .map(|r| r.summary());
        Ok(newest_first(items.collect()))
    }

    async fn load(&self, id: &str) -> Result<Option<(Inspection, Blob)>, String> {
        let tx = self.transaction("readonly")?;
        let record = call(&object_store(&tx, RECORDS)?, "get", &[id.into()])?;
        let photo = call(&object_store(&tx, PHOTOS)?, "get", &[id.into()])?;
        let (record, photo) = (result_of(&record).await?, result_of(&photo).await?);
        let Some(json) = record.as_string() else { return Ok(None) };
        let photo = photo.dyn_into::<Blob>().map_err(|_| "its photo is missing from the device".to_string())?;
        Ok(Some((Inspection::from_json(&json)?, photo)))
    }

    async fn delete(&self, id: &str) -> Result<(), String> {
        let tx = self.transaction("readwrite")?;
        call(&object_store(&tx, RECORDS)?, "delete", &[id.into()])?;
        call(&object_store(&tx, PHOTOS)?, "delete", &[id.into()])?;
        settle(&tx, "complete", &["error", "abort"]).await
    }
}

fn object_store(tx: &JsValue, name: &str) -> Result<JsValue, String> {
    call(tx, "objectStore", &[name.into()])
}

/// The result of an IndexedDB request, once it succeeds.
async fn result_of(request: &JsValue) -> Result<JsValue, String> {
    // One of two requests in a transaction may be done before it is awaited.
    let done = Reflect::get(request, &"readyState".into()).ok().and_then(|v| v.as_string()).as_deref() == Some("done");
    if done {
        let error = Reflect::get(request, &"error".into()).unwrap_or(JsValue::NULL);
        if !error.is_null() && !error.is_undefined() {
            return Err(error_of(request));
        }
    } else {
        settle(request, "success", &["error"]).await?;
    }
    Reflect::get(request, &"result".into()).map_err(|e| describe(&e))
}

/// Waits for the `ok` event of an IndexedDB request or transaction, or one
/// of the `fails` events; then the error it carries, as a message.
async fn settle(target: &JsValue, ok: &str, fails: &[&str]) -> Result<(), String> {
    let (mut resolve, mut reject) = (None::<Function>, None::<Function>);
    let promise = Promise::new(&mut |res, rej| (resolve, reject) = (Some(res), Some(rej)));
    let (Some(resolve), Some(reject)) = (resolve, reject) else { return Err("no promise".into()) };
    let on_ok = Closure::<dyn FnMut(JsValue)>::new(move |_| {
        let _ = resolve.call0(&JsValue::NULL);
    });
    let on_fail = Closure::<dyn FnMut(JsValue)>::new(move |_| {
        let _ = reject.call0(&JsValue::NULL);
    });
    let handlers: Vec<String> = std::iter::once(ok).chain(fails.iter().copied()).map(|e| format!("on{e}")).collect();
    let _ = Reflect::set(target, &handlers[0].as_str().into(), on_ok.as_ref());
    for name in &handlers[1..] {
        let _ = Reflect::set(target, &name.as_str().into(), on_fail.as_ref());
    }
    let outcome = JsFuture::from(promise).await;
    for name in &handlers {
        let _ = Reflect::set(target, &name.as_str().into(), &JsValue::NULL);
    }
    outcome.map(|_| ()).map_err(|_| error_of(target))
}

/// The `DOMException` an IndexedDB request or transaction failed with, as
/// "QuotaExceededError: …".
fn error_of(target: &JsValue) -> String {
    let error = Reflect::get(target, &"error".into()).unwrap_or(JsValue::NULL);
    if error.is_null() || error.is_undefined() {
        return "the browser refused it".into();
    }
    exception_text(&error)
}

/// A `DOMException` (or other error) as "QuotaExceededError: …".
fn exception_text(error: &JsValue) -> String {
    let field = |k: &str| Reflect::get(error, &k.into()).ok().and_then(|v| v.as_string()).unwrap_or_default();
    match (field("name"), field("message")) {
        (name, message) if name.is_empty() && message.is_empty() => describe(error),
        (name, message) if message.is_empty() => name,
        (name, message) if name.is_empty() => message,
        (name, message) => format!("{name}: {message}"),
    }
}

/// `target.method(args…)`, an exception turned into its message.
fn call(target: &JsValue, method: &str, args: &[JsValue]) -> Result<JsValue, String> {
    let f: Function = Reflect::get(target, &method.into())
        .ok()
        .and_then(|f| f.dyn_into().ok())
        .ok_or_else(|| format!("IndexedDB has no {method}"))?;
    let args: Array = args.iter().collect();
    f.apply(target, &args).map_err(|e| exception_text(&e))
}
