//! Inspections in the browser's IndexedDB (placeholder until the store lands).

use super::inspection::{Inspection, Summary};
use super::inspection_store::InspectionStore;
use web_sys::Blob;

pub struct IdbStore;

impl IdbStore {
    pub async fn open() -> Result<IdbStore, String> {
        Err("IndexedDB is not wired yet".into())
    }
}

impl InspectionStore for IdbStore {
    async fn save(&self, _: &Inspection, _: Option<&Blob>) -> Result<(), String> {
        Err("unavailable".into())
    }
    async fn list(&self) -> Result<Vec<Summary>, String> {
        Err("unavailable".into())
    }
    async fn load(&self, _: &str) -> Result<Option<(Inspection, Blob)>, String> {
        Err("unavailable".into())
    }
    async fn delete(&self, _: &str) -> Result<(), String> {
        Err("unavailable".into())
    }
}
