//! Where inspections are kept: a small async API ([`InspectionStore`]) with
//! the browser's IndexedDB behind it ([`super::inspection_idb`]) and an
//! in-memory stand-in ([`MemoryStore`]) for tests and for browsers that
//! refuse IndexedDB (some private windows), where the work still goes on
//! for the visit.
//!
//! Records are kept as their JSON ([`Inspection::to_json`]), photos as the
//! `Blob` the user chose, apart from the record: saving the record after
//! each edit does not copy the photo again, and listing reads no photo.
//!
//! Which inspection was open is remembered in localStorage, so the app
//! reopens it on the next visit.

use super::inspection::{Inspection, Summary};
use std::cell::RefCell;
use std::collections::{BTreeMap, HashSet};
use web_sys::Blob;

const OPEN_KEY: &str = "lise.inspection.open";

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
    /// Forgets inspection `id` and its photo (no error if there was none).
    async fn delete(&self, id: &str) -> Result<(), String>;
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
        Ok(())
    }
}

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
    Idb(super::inspection_idb::IdbStore),
    Memory(MemoryStore),
}

impl Store {
    /// Opens the device's store, or falls back to memory.
    pub async fn open() -> Store {
        match super::inspection_idb::IdbStore::open().await {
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
}

fn local_storage() -> Option<web_sys::Storage> {
    web_sys::window()?.local_storage().ok().flatten()
}

/// The inspection that was open when the page was last used.
pub fn last_open() -> Option<String> {
    local_storage()?.get_item(OPEN_KEY).ok().flatten().filter(|id| !id.is_empty())
}

/// Remembers the inspection open now (`None`: none).
pub fn remember_open(id: Option<&str>) {
    if let Some(s) = local_storage() {
        let _ = match id {
            Some(id) => s.set_item(OPEN_KEY, id),
            None => s.remove_item(OPEN_KEY),
        };
    }
}
