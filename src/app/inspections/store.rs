//! What a store of inspections offers: a small async API
//! ([`InspectionStore`]) that the browser's IndexedDB ([`super::idb`])
//! implements, and an in-memory stand-in ([`MemoryStore`]) for tests and
//! for browsers that refuse IndexedDB (some private windows), where the
//! work still goes on for the visit.
//!
//! Records are kept as their JSON ([`Inspection::to_json`]), photos as the
//! `Blob` the user chose, apart from the record: saving the record after
//! each edit does not copy the photo again, and listing reads no photo.

use super::record::{Inspection, Summary};
use std::cell::RefCell;
use std::collections::BTreeMap;
use web_sys::Blob;

/// The four things the app asks of a store. Errors are messages for the
/// user; a failed call changes nothing the app holds in memory.
#[allow(async_fn_in_trait)]
pub trait InspectionStore {
    /// Keeps `record`, replacing the one with its id; with `photo`, keeps
    /// that as its photo too (without, the photo kept before stays).
    async fn save(&self, record: &Inspection, photo: Option<&Blob>) -> Result<(), String>;
    /// Every inspection kept, the newest first.
    async fn list(&self) -> Result<Vec<Summary>, String>;
    /// The inspection `id` with its photo; `None` if there is none.
    async fn load(&self, id: &str) -> Result<Option<(Inspection, Blob)>, String>;
    /// Forgets inspection `id`, its photo and its examples (no error if there was none).
    async fn delete(&self, id: &str) -> Result<(), String>;
    /// Keeps the examples cut from inspection `id`'s photo for the model
    /// `model`: their JSON and pixels, replacing any kept before.
    async fn save_examples(&self, id: &str, model: &str, json: &str, pixels: &[u8]) -> Result<(), String>;
    /// The examples kept for inspection `id`: the model they were cut for,
    /// their JSON and pixels.
    async fn load_examples(&self, id: &str) -> Result<Option<KeptExamples>, String>;
    /// Keeps what a model's last layer reads of inspection `id`'s examples
    /// (`model`: the model and the features' tag, `pixels`: the rows).
    async fn save_features(&self, id: &str, kept: &KeptExamples) -> Result<(), String>;
    /// The features kept for inspection `id`.
    async fn load_features(&self, id: &str) -> Result<Option<KeptExamples>, String>;
}

/// Examples (or their features) as a store keeps them.
#[derive(Debug, Clone, PartialEq)]
pub struct KeptExamples {
    pub model: String,
    pub json: String,
    pub pixels: Vec<u8>,
}

/// Newest first, by the time each was made (opening an old one does not
/// move it).
pub fn newest_first(mut items: Vec<Summary>) -> Vec<Summary> {
    items.sort_by(|a, b| b.created_ms.total_cmp(&a.created_ms).then_with(|| b.id.cmp(&a.id)));
    items
}

/// Records and photos in memory: gone with the page.
#[derive(Default)]
pub struct MemoryStore {
    records: RefCell<BTreeMap<String, (String, Option<Blob>)>>,
    examples: RefCell<BTreeMap<String, KeptExamples>>,
    features: RefCell<BTreeMap<String, KeptExamples>>,
    /// Set to make every call fail with this message (tests of the errors).
    pub fail_with: RefCell<Option<String>>,
}

impl MemoryStore {
    fn check(&self) -> Result<(), String> {
        self.fail_with.borrow().clone().map_or(Ok(()), Err)
    }
}

impl InspectionStore for MemoryStore {
    async fn save(&self, record: &Inspection, photo: Option<&Blob>) -> Result<(), String> {
        self.check()?;
        let mut records = self.records.borrow_mut();
        let kept_photo = records.get(&record.id).and_then(|(_, p)| p.clone());
        records.insert(record.id.clone(), (record.to_json(), photo.cloned().or(kept_photo)));
        Ok(())
    }

    async fn list(&self) -> Result<Vec<Summary>, String> {
        self.check()?;
        let records = self.records.borrow();
        let items = records.values().filter_map(|(json, _)| Inspection::from_json(json).ok()).map(|r| r.summary());
        Ok(newest_first(items.collect()))
    }

    async fn load(&self, id: &str) -> Result<Option<(Inspection, Blob)>, String> {
        self.check()?;
        let records = self.records.borrow();
        let Some((json, Some(photo))) = records.get(id) else { return Ok(None) };
        Ok(Some((Inspection::from_json(json)?, photo.clone())))
    }

    async fn delete(&self, id: &str) -> Result<(), String> {
        self.check()?;
        self.records.borrow_mut().remove(id);
        self.examples.borrow_mut().remove(id);
        self.features.borrow_mut().remove(id);
        Ok(())
    }

    async fn save_examples(&self, id: &str, model: &str, json: &str, pixels: &[u8]) -> Result<(), String> {
        self.check()?;
        let kept = KeptExamples { model: model.into(), json: json.into(), pixels: pixels.to_vec() };
        self.examples.borrow_mut().insert(id.into(), kept);
        Ok(())
    }

    async fn load_examples(&self, id: &str) -> Result<Option<KeptExamples>, String> {
        self.check()?;
        Ok(self.examples.borrow().get(id).cloned())
    }

    async fn save_features(&self, id: &str, kept: &KeptExamples) -> Result<(), String> {
        self.check()?;
        self.features.borrow_mut().insert(id.into(), kept.clone());
        Ok(())
    }

    async fn load_features(&self, id: &str) -> Result<Option<KeptExamples>, String> {
        self.check()?;
        Ok(self.features.borrow().get(id).cloned())
    }
}
