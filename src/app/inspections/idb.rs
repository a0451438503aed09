//! Inspections in the browser's IndexedDB (through the `idb` crate), which
//! keeps them across reloads, crashes and offline visits, and holds photos
//! as `Blob`s without copying them into text.
//!
//! Database `lise`, version 3, four object stores keyed by the inspection's
//! id (out-of-line keys): `inspections` holds each record's JSON
//! ([`Inspection::to_json`]), `photos` its photo `Blob`, `examples`
//! (from version 2) the examples cut from its photo to calibrate a model to
//! the structure (`{ model, json, pixels }`: the model they were cut for,
//! their JSON and a `Uint8Array`), and `features` (from version 3) what a
//! model's last layer reads of them, kept as each photo's are computed so
//! that a tuning resumes after a reload (`{ model, json, pixels }` again,
//! `pixels` holding the rows). A record is saved with its photo in one
//! transaction, and deleted with everything of it in one, so a record never
//! lands without its photo;
//! a write counts as done only when its transaction commits, which is where
//! a full quota shows (the transaction aborts with `QuotaExceededError`).
//!
//! Only the page builds this (feature `ui`): the worker keeps nothing.

use super::record::{Inspection, Summary};
use super::store::{InspectionStore, KeptExamples, newest_first};
use idb::{Database, DatabaseEvent, Factory, ObjectStore, ObjectStoreParams, Transaction, TransactionMode};
use std::future::IntoFuture;
use wasm_bindgen::{JsCast, JsValue};
use web_sys::Blob;

const DATABASE: &str = "lise";
const DB_VERSION: u32 = 3;
const RECORDS: &str = "inspections";
const PHOTOS: &str = "photos";
const EXAMPLES: &str = "examples";
const FEATURES: &str = "features";
/// Every store, and so everything a deleted inspection leaves.
const STORES: [&str; 4] = [RECORDS, PHOTOS, EXAMPLES, FEATURES];

/// An open connection to the database.
pub struct IdbStore {
    db: Database,
}

impl IdbStore {
    /// Opens (or creates) the database; an error says why it cannot be used.
    pub async fn open() -> Result<IdbStore, String> {
        let factory = Factory::new().map_err(|e| format!("this browser offers no IndexedDB ({e})"))?;
        let mut request = factory.open(DATABASE, Some(DB_VERSION)).map_err(text)?;
        request.on_upgrade_needed(|event| {
            if let Ok(db) = event.database() {
                create_stores(&db);
            }
        });
        let db = request.await.map_err(|e| format!("the device's storage could not be opened ({e})"))?;
        Ok(IdbStore { db })
    }

    /// A transaction over both stores, and the two stores in it.
    fn transaction(&self, mode: TransactionMode) -> Result<(Transaction, ObjectStore, ObjectStore), String> {
        let tx = self.db.transaction(&[RECORDS, PHOTOS], mode).map_err(text)?;
        let records = tx.object_store(RECORDS).map_err(text)?;
        let photos = tx.object_store(PHOTOS).map_err(text)?;
        Ok((tx, records, photos))
    }
}

/// The stores, made on the first visit (and on any later upgrade that
/// finds them missing: an older database gains `examples` and `features`).
fn create_stores(db: &Database) {
    let existing = db.store_names();
    for name in STORES {
        if !existing.iter().any(|n| n == name) {
            let _ = db.create_object_store(name, ObjectStoreParams::new());
        }
    }
}

/// Commits `tx`; an abort (a full quota, most often) as its error.
async fn commit(tx: Transaction, store: &ObjectStore) -> Result<(), String> {
    let outcome = tx.commit().map_err(text)?.await.map_err(text)?;
    if outcome.is_committed() {
        return Ok(());
    }
    Err(match store.transaction().error() {
        Some(e) => format!("{}: {}", e.name(), e.message()),
        None => "the browser gave up writing it".into(),
    })
}

impl InspectionStore for IdbStore {
    async fn save(&self, record: &Inspection, photo: Option<&Blob>) -> Result<(), String> {
        let (tx, records, photos) = self.transaction(TransactionMode::ReadWrite)?;
        let id = JsValue::from_str(&record.id);
        records.put(&record.to_json().into(), Some(&id)).map_err(text)?.await.map_err(text)?;
        if let Some(photo) = photo {
            photos.put(photo, Some(&id)).map_err(text)?.await.map_err(text)?;
        }
        commit(tx, &records).await
    }

    async fn list(&self) -> Result<Vec<Summary>, String> {
        let (_tx, records, _) = self.transaction(TransactionMode::ReadOnly)?;
        let all = records.get_all(None, None).map_err(text)?.await.map_err(text)?;
        let items = all
            .iter()
            .filter_map(JsValue::as_string)
            .filter_map(|json| Inspection::from_json(&json).ok())
            .map(|r| r.summary());
        Ok(newest_first(items.collect()))
    }

    async fn load(&self, id: &str) -> Result<Option<(Inspection, Blob)>, String> {
        let (_tx, records, photos) = self.transaction(TransactionMode::ReadOnly)?;
        // Both requests listened to before either is awaited: the second may
        // finish while the first is.
        let record = records.get(JsValue::from_str(id)).map_err(text)?.into_future();
        let photo = photos.get(JsValue::from_str(id)).map_err(text)?.into_future();
        let (record, photo) = (record.await.map_err(text)?, photo.await.map_err(text)?);
        let Some(json) = record.and_then(|r| r.as_string()) else { return Ok(None) };
        let photo = photo
            .and_then(|p| p.dyn_into::<Blob>().ok())
            .ok_or_else(|| "its photo is missing from the device".to_string())?;
        Ok(Some((Inspection::from_json(&json)?, photo)))
    }

    async fn delete(&self, id: &str) -> Result<(), String> {
        let tx = self.db.transaction(&STORES, TransactionMode::ReadWrite).map_err(text)?;
        let records = tx.object_store(RECORDS).map_err(text)?;
        for name in STORES {
            tx.object_store(name).map_err(text)?.delete(JsValue::from_str(id)).map_err(text)?.await.map_err(text)?;
        }
        commit(tx, &records).await
    }

    async fn save_examples(&self, id: &str, model: &str, json: &str, pixels: &[u8]) -> Result<(), String> {
        self.put_kept(EXAMPLES, id, &KeptExamples { model: model.into(), json: json.into(), pixels: pixels.to_vec() })
            .await
    }

    async fn load_examples(&self, id: &str) -> Result<Option<KeptExamples>, String> {
        self.get_kept(EXAMPLES, id).await
    }

    async fn save_features(&self, id: &str, kept: &KeptExamples) -> Result<(), String> {
        self.put_kept(FEATURES, id, kept).await
    }

    async fn load_features(&self, id: &str) -> Result<Option<KeptExamples>, String> {
        self.get_kept(FEATURES, id).await
    }
}

impl IdbStore {
    /// Keeps `kept` as `{ model, json, pixels }` under `id` in store `name`.
    async fn put_kept(&self, name: &str, id: &str, kept: &KeptExamples) -> Result<(), String> {
        let tx = self.db.transaction(&[name], TransactionMode::ReadWrite).map_err(text)?;
        let store = tx.object_store(name).map_err(text)?;
        let value = js_sys::Object::new();
        let set = |k: &str, v: &JsValue| js_sys::Reflect::set(&value, &k.into(), v).map(drop);
        set("model", &kept.model.as_str().into())
            .and(set("json", &kept.json.as_str().into()))
            .and(set("pixels", &js_sys::Uint8Array::from(kept.pixels.as_slice())))
            .map_err(|_| format!("the {name} could not be prepared for storage"))?;
        store.put(&value, Some(&JsValue::from_str(id))).map_err(text)?.await.map_err(text)?;
        commit(tx, &store).await
    }

    async fn get_kept(&self, name: &str, id: &str) -> Result<Option<KeptExamples>, String> {
        let tx = self.db.transaction(&[name], TransactionMode::ReadOnly).map_err(text)?;
        let store = tx.object_store(name).map_err(text)?;
        let Some(value) = store.get(JsValue::from_str(id)).map_err(text)?.await.map_err(text)? else { return Ok(None) };
        let field = |k: &str| js_sys::Reflect::get(&value, &k.into()).ok();
        let text_of = |k: &str| field(k).and_then(|v| v.as_string());
        let pixels = field("pixels").filter(|p| p.is_instance_of::<js_sys::Uint8Array>());
        match (text_of("model"), text_of("json"), pixels) {
            (Some(model), Some(json), Some(pixels)) => {
                Ok(Some(KeptExamples { model, json, pixels: js_sys::Uint8Array::new(&pixels).to_vec() }))
            }
            _ => Ok(None),
        }
    }
}

fn text(e: idb::Error) -> String {
    e.to_string()
}
