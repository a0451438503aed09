//! The page's side of a backup ([`super::backup`]): every inspection and
//! its photo written as one tar file, to download or to hand over through
//! the Web Share API where the browser shares files; a backup
//! read back, checked whole before anything is written, and merged into
//! the device's inspections; and the browser asked to keep them for good
//! (`navigator.storage.persist()`), with what it holds and grants shown.

use super::Store;
use super::backup::{
    self, BLOCK, END_OF_ARCHIVE, Entry, MANIFEST_PATH, Manifest, Meeting, Outcome, TarEntry, as_copy, meet,
    parse_header, text_paths,
};
use super::record::Inspection;
use super::store::InspectionStore;
use crate::app::photo_analysis::{describe, local_date_time, now_ms};
use std::collections::BTreeMap;
use wasm_bindgen::{JsCast, JsValue};
use wasm_bindgen_futures::JsFuture;
use web_sys::Blob;

/// The backup of every inspection in `store`: the file and how many it holds.
pub async fn backup_file(store: &Store) -> Result<(web_sys::File, usize), String> {
    let mut kept = Vec::new();
    for item in store.list().await? {
        if let Some((record, photo)) = store.load(&item.id).await? {
            kept.push((record, photo));
        }
    }
    let made_ms = now_ms();
    let manifest = Manifest::new(made_ms, kept.iter().map(|(r, p)| Entry::of(r, p.size() as u64)).collect());
    let mtime_s = (made_ms / 1000.0) as u64;
    let parts = js_sys::Array::new();
    push_text(&parts, MANIFEST_PATH, &manifest.to_json(), mtime_s)?;
    for ((record, photo), entry) in kept.iter().zip(&manifest.inspections) {
        push_text(&parts, &entry.record, &record.to_json_pretty(), (record.updated_ms / 1000.0) as u64)?;
        push_file(&parts, &entry.photo, photo, (record.created_ms / 1000.0) as u64)?;
    }
    parts.push(&js_sys::Uint8Array::from(&END_OF_ARCHIVE[..]));
    let options = web_sys::FilePropertyBag::new();
    options.set_type("application/x-tar");
    let name = format!("lise-backup-{}.tar", local_date_time(made_ms).replace([' ', ':'], "-"));
    let file = web_sys::File::new_with_blob_sequence_and_options(&parts, &name, &options).map_err(|e| describe(&e))?;
    Ok((file, kept.len()))
}

fn push_text(parts: &js_sys::Array, path: &str, text: &str, mtime_s: u64) -> Result<(), String> {
    let bytes = text.as_bytes();
    parts.push(&js_sys::Uint8Array::from(&backup::header(path, bytes.len() as u64, mtime_s)?[..]));
    parts.push(&js_sys::Uint8Array::from(bytes));
    push_padding(parts, bytes.len() as u64);
    Ok(())
}

/// A photo goes in as its own `Blob`: the browser copies it into the file
/// when the file is read, never through this module's memory.
fn push_file(parts: &js_sys::Array, path: &str, blob: &Blob, mtime_s: u64) -> Result<(), String> {
    let size = blob.size() as u64;
    parts.push(&js_sys::Uint8Array::from(&backup::header(path, size, mtime_s)?[..]));
    parts.push(blob);
    push_padding(parts, size);
    Ok(())
}

fn push_padding(parts: &js_sys::Array, size: u64) {
    let pad = backup::padding(size);
    if pad > 0 {
        parts.push(&js_sys::Uint8Array::new_with_length(pad as u32));
    }
}

/// Whether this browser can hand a file like `file` to the system's share
/// sheet (Web Share API level 2; phones mostly, few desktops).
pub fn can_share(file: &web_sys::File) -> bool {
    let Some(navigator) = web_sys::window().map(|w| w.navigator()) else { return false };
    method(&navigator, "canShare")
        .is_some_and(|f| f.call1(&navigator, &share_data(file)).ok().and_then(|v| v.as_bool()) == Some(true))
}

/// Shares `file`; `Ok(false)` when the user closed the share sheet.
pub async fn share(file: &web_sys::File) -> Result<bool, String> {
    let navigator = web_sys::window().ok_or("no window")?.navigator();
    let share = method(&navigator, "share").ok_or("this browser cannot share files")?;
    let promise = share.call1(&navigator, &share_data(file)).map_err(|e| describe(&e))?;
    match JsFuture::from(js_sys::Promise::from(promise)).await {
        Ok(_) => Ok(true),
        Err(e) if error_name(&e) == "AbortError" => Ok(false),
        Err(e) => Err(describe(&e)),
    }
}

/// `{ files: [file], title }`: the Web Share API's bindings are among
/// web-sys's unstable ones, so it is called by name.
fn share_data(file: &web_sys::File) -> js_sys::Object {
    let data = js_sys::Object::new();
    let _ = js_sys::Reflect::set(&data, &"files".into(), &js_sys::Array::of1(file));
    let _ = js_sys::Reflect::set(&data, &"title".into(), &file.name().into());
    data
}

fn method(navigator: &web_sys::Navigator, name: &str) -> Option<js_sys::Function> {
    js_sys::Reflect::get(navigator, &name.into()).ok().and_then(|f| f.dyn_into::<js_sys::Function>().ok())
}

fn error_name(e: &JsValue) -> String {
    js_sys::Reflect::get(e, &"name".into()).ok().and_then(|n| n.as_string()).unwrap_or_default()
}

/// Reads the backup `file`, checks all of it, then merges it into `store`
/// (rule in [`super::backup`]). A file that fails a check changes nothing;
/// the error names the file and the reason. Returns what was done and the
/// ids whose device version was replaced (an open one must be reopened).
pub async fn restore(store: &Store, file: &web_sys::File) -> Result<(Outcome, Vec<String>), String> {
    let name = file.name();
    let checked =
        read_checked(file).await.map_err(|why| format!("“{name}” is not a LISE backup that can be read: {why}"))?;
    let mut outcome = Outcome::default();
    let mut replaced = Vec::new();
    for item in checked {
        let photo = slice(file, &item.photo, &item.record.photo.mime)?;
        let here = store.load(&item.record.id).await?;
        let meeting = meet(&item.record, here.as_ref().map(|(r, _)| r));
        let write = |e: String| format!("“{}” could not be written ({e}); those before it were", item.record.name);
        match (meeting, &here) {
            (Meeting::New, _) => store.save(&item.record, Some(&photo)).await.map_err(write)?,
            (Meeting::Same, _) => {}
            (Meeting::BackupNewer, Some((device, device_photo))) => {
                keep_copy(store, device, device_photo).await.map_err(write)?;
                store.save(&item.record, Some(&photo)).await.map_err(write)?;
                replaced.push(item.record.id.clone());
            }
            (Meeting::DeviceNewer, _) => keep_copy(store, &item.record, &photo).await.map_err(write)?,
            (Meeting::BackupNewer, None) => unreachable!("a backup's inspection is newer only than one on the device"),
        }
        outcome.count(meeting);
    }
    Ok((outcome, replaced))
}

/// Keeps `older` as a copy of its own, unless that copy is there already.
async fn keep_copy(store: &Store, older: &Inspection, photo: &Blob) -> Result<(), String> {
    let copy = as_copy(older, &local_date_time(older.updated_ms));
    match store.load(&copy.id).await? {
        Some((there, _)) if meet(&copy, Some(&there)) == Meeting::Same => Ok(()),
        _ => store.save(&copy, Some(photo)).await,
    }
}

/// The archive's entries, its texts read, and the whole checked.
async fn read_checked(file: &web_sys::File) -> Result<Vec<backup::Restorable>, String> {
    let size = file.size() as u64;
    let mut entries = Vec::new();
    let mut at = 0u64;
    loop {
        let block = read_range(file, at, (at + BLOCK).min(size)).await?;
        match parse_header(&block, at, size)? {
            Some(entry) => {
                at = entry.next_header_at();
                entries.push(entry);
            }
            None => break,
        }
    }
    let mut texts = BTreeMap::new();
    for entry in text_paths(&entries)? {
        let bytes = read_range(file, entry.data_at, entry.data_at + entry.size).await?;
        let text = String::from_utf8(bytes).map_err(|_| format!("“{}” is not text", entry.path))?;
        texts.insert(entry.path.clone(), text);
    }
    backup::check(&entries, &texts)
}

async fn read_range(file: &web_sys::File, from: u64, to: u64) -> Result<Vec<u8>, String> {
    let part = file.slice_with_f64_and_f64(from as f64, to as f64).map_err(|e| describe(&e))?;
    crate::app::photo_analysis::read_bytes(&part).await
}

/// The photo's bytes in the backup, as a `Blob` of its type (no copy).
fn slice(file: &web_sys::File, entry: &TarEntry, mime: &str) -> Result<Blob, String> {
    let (from, to) = (entry.data_at as f64, (entry.data_at + entry.size) as f64);
    file.slice_with_f64_and_f64_and_content_type(from, to, mime).map_err(|e| describe(&e))
}

/// What the browser holds for this site and whether it keeps it for good.
#[derive(Debug, Clone, PartialEq)]
pub struct StorageState {
    pub usage_bytes: Option<f64>,
    pub quota_bytes: Option<f64>,
    /// `Some(true)`: the browser will not clear it to make room.
    pub persisted: Option<bool>,
}

impl StorageState {
    /// "12.4 MB of 1.2 GB used; kept for good" or "…; may be cleared by the
    /// browser when space runs short".
    pub fn describe(&self) -> String {
        let used = match (self.usage_bytes, self.quota_bytes) {
            (Some(u), Some(q)) => format!("{} of {} used", size(u), size(q)),
            (Some(u), None) => format!("{} used", size(u)),
            _ => "usage unknown".into(),
        };
        let kept = match self.persisted {
            Some(true) => "kept for good: the browser will not clear it to make room",
            Some(false) => "not yet kept for good: the browser may clear it when space runs short",
            None => "this browser does not say whether it keeps it",
        };
        format!("{used}; {kept}")
    }
}

fn size(bytes: f64) -> String {
    let (value, unit) = match bytes {
        b if b >= 1e9 => (b / 1e9, "GB"),
        b if b >= 1e6 => (b / 1e6, "MB"),
        b => (b / 1e3, "kB"),
    };
    format!("{} {unit}", crate::measure::format_sig(value, 3))
}

fn storage_manager() -> Option<web_sys::StorageManager> {
    let navigator = web_sys::window()?.navigator();
    // Absent outside secure contexts and in old browsers.
    js_sys::Reflect::get(&navigator, &"storage".into()).ok().filter(|s| !s.is_undefined())?;
    Some(navigator.storage())
}

/// Reads the usage, quota and persistence.
pub async fn storage_state() -> StorageState {
    let Some(manager) = storage_manager() else {
        return StorageState { usage_bytes: None, quota_bytes: None, persisted: None };
    };
    let estimate = match manager.estimate() {
        Ok(p) => JsFuture::from(p).await.ok().map(web_sys::StorageEstimate::unchecked_from_js),
        Err(_) => None,
    };
    let persisted = match manager.persisted() {
        Ok(p) => JsFuture::from(p).await.ok().and_then(|v| v.as_bool()),
        Err(_) => None,
    };
    StorageState {
        usage_bytes: estimate.as_ref().and_then(|e| e.get_usage()),
        quota_bytes: estimate.as_ref().and_then(|e| e.get_quota()),
        persisted,
    }
}

/// Asks the browser to keep this site's storage for good; what it granted.
pub async fn ask_persistent() -> Result<bool, String> {
    let manager = storage_manager().ok_or("this browser offers no storage manager")?;
    let promise = manager.persist().map_err(|e| describe(&e))?;
    JsFuture::from(promise).await.map_err(|e| describe(&e)).map(|v| v.as_bool() == Some(true))
}
