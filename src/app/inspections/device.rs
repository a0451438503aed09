//! The store the app uses: IndexedDB where the browser allows it, else
//! memory, with the reason to tell the user once.

use super::idb;
use super::record::{Inspection, Summary};
use super::store::{InspectionStore, KeptExamples, MemoryStore};
use std::cell::RefCell;
use std::collections::HashSet;
use web_sys::Blob;

/// The app's store: IndexedDB where the browser allows it, else memory
/// (with the reason, to tell the user once). Ids deleted in this visit are
/// never saved again, so a save still under way cannot bring one back.
pub struct Store {
    backend: Backend,
    deleted: RefCell<HashSet<String>>,
    /// Why inspections are kept in memory only, if they are.
    pub memory_only: Option<String>,
}

enum Backend {
    Idb(idb::IdbStore),
    Memory(MemoryStore),
}

impl Store {
    /// Opens the device's store, or falls back to memory.
    pub async fn open() -> Store {
        match idb::IdbStore::open().await {
            Ok(idb) => Store::with(Backend::Idb(idb), None),
            Err(why) => Store::with(Backend::Memory(MemoryStore::default()), Some(why)),
        }
    }

    /// A store in memory only (tests).
    pub fn memory(store: MemoryStore) -> Store {
        Store::with(Backend::Memory(store), None)
    }

    fn with(backend: Backend, memory_only: Option<String>) -> Store {
        Store { backend, deleted: RefCell::default(), memory_only }
    }
}

impl InspectionStore for Store {
    async fn save(&self, record: &Inspection, photo: Option<&Blob>) -> Result<(), String> {
        if self.deleted.borrow().contains(&record.id) {
            return Ok(());
        }
        match &self.backend {
            Backend::Idb(s) => s.save(record, photo).await,
            Backend::Memory(s) => s.save(record, photo).await,
        }
    }

    async fn list(&self) -> Result<Vec<Summary>, String> {
        match &self.backend {
            Backend::Idb(s) => s.list().await,
            Backend::Memory(s) => s.list().await,
        }
    }

    async fn load(&self, id: &str) -> Result<Option<(Inspection, Blob)>, String> {
        match &self.backend {
            Backend::Idb(s) => s.load(id).await,
            Backend::Memory(s) => s.load(id).await,
        }
    }

    async fn delete(&self, id: &str) -> Result<(), String> {
        self.deleted.borrow_mut().insert(id.to_string());
        match &self.backend {
            Backend::Idb(s) => s.delete(id).await,
            Backend::Memory(s) => s.delete(id).await,
        }
    }

    async fn save_examples(&self, id: &str, model: &str, json: &str, pixels: &[u8]) -> Result<(), String> {
        if self.deleted.borrow().contains(id) {
            return Ok(());
        }
        match &self.backend {
            Backend::Idb(s) => s.save_examples(id, model, json, pixels).await,
            Backend::Memory(s) => s.save_examples(id, model, json, pixels).await,
        }
    }

    async fn load_examples(&self, id: &str) -> Result<Option<KeptExamples>, String> {
        match &self.backend {
            Backend::Idb(s) => s.load_examples(id).await,
            Backend::Memory(s) => s.load_examples(id).await,
        }
    }

    async fn save_features(&self, id: &str, kept: &KeptExamples) -> Result<(), String> {
        if self.deleted.borrow().contains(id) {
            return Ok(());
        }
        match &self.backend {
            Backend::Idb(s) => s.save_features(id, kept).await,
            Backend::Memory(s) => s.save_features(id, kept).await,
        }
    }

    async fn load_features(&self, id: &str) -> Result<Option<KeptExamples>, String> {
        match &self.backend {
            Backend::Idb(s) => s.load_features(id).await,
            Backend::Memory(s) => s.load_features(id).await,
        }
    }
}
