//! A backup of every inspection on the device, as one file to keep or to
//! carry to another device or browser, and the rule by which a backup is
//! merged into what a device holds. Plain Rust, on every target; the page
//! assembles and reads the file (`transfer`).
//!
//! # The file
//!
//! A POSIX (ustar) tar archive, `lise-backup-<date>.tar`, that any archive
//! tool opens:
//!
//! - `lise-backup.json` first: `{ format: "lise-backup", version: 1,
//!   made_ms, inspections: [{ id, name, structure, updated_ms, record,
//!   photo, photo_bytes }] }`, where `record` and `photo` are the paths of
//!   that inspection's two files in the archive;
//! - `inspections/<id>.json`: the inspection's record (schema in
//!   [`super::record`]), as the device keeps it;
//! - `photos/<id>.<ext>`: its photo, the file the inspector chose, unchanged.
//!
//! Tar needs no checksum of the contents, so the page writes a backup as a
//! `Blob` of the photos' own `Blob`s between small headers, without reading
//! a photo into memory, and reads one by slicing the file.
//!
//! # Merging
//!
//! Inspections are matched by id. One only in the backup is added. One the
//! same on both sides (less its save time) is left alone, so importing a
//! backup twice duplicates nothing. One that differs keeps its id for the
//! version changed last; the other version is kept too, as a copy named
//! "… (version of <its date>)", so that neither side's changes are lost.

use super::record::Inspection;
use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, BTreeSet};

pub const FORMAT: &str = "lise-backup";
pub const VERSION: u32 = 1;
pub const MANIFEST_PATH: &str = "lise-backup.json";
/// A tar archive's block; headers and contents are padded to it.
pub const BLOCK: u64 = 512;
/// Two zero blocks end an archive.
pub const END_OF_ARCHIVE: [u8; 1024] = [0; 1024];
/// The largest manifest or record read, bytes: a record of thousands of
/// shapes is a few MB; more is not an inspection.
pub const MAX_TEXT_BYTES: u64 = 64 << 20;

/// What the backup holds, first in the archive.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    pub format: String,
    pub version: u32,
    pub made_ms: f64,
    pub inspections: Vec<Entry>,
}

/// One inspection in the backup.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Entry {
    pub id: String,
    pub name: String,
    #[serde(default)]
    pub structure: String,
    pub updated_ms: f64,
    /// Paths in the archive.
    pub record: String,
    pub photo: String,
    pub photo_bytes: u64,
}

impl Entry {
    /// The entry for `record`, whose photo file holds `photo_bytes`.
    pub fn of(record: &Inspection, photo_bytes: u64) -> Entry {
        let id = path_safe(&record.id);
        Entry {
            id: record.id.clone(),
            name: record.name.clone(),
            structure: record.site.structure.clone(),
            updated_ms: record.updated_ms,
            record: format!("inspections/{id}.json"),
            photo: format!("photos/{id}{}", extension(&record.photo.name)),
            photo_bytes,
        }
    }
}

impl Manifest {
    pub fn new(made_ms: f64, inspections: Vec<Entry>) -> Manifest {
        Manifest { format: FORMAT.into(), version: VERSION, made_ms, inspections }
    }

    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).unwrap_or_default()
    }

    fn from_json(text: &str) -> Result<Manifest, String> {
        let m: Manifest = serde_json::from_str(text).map_err(|e| format!("its {MANIFEST_PATH} is unreadable ({e})"))?;
        if m.format != FORMAT {
            return Err(format!("its {MANIFEST_PATH} is not a LISE backup's (format “{}”)", m.format));
        }
        if m.version > VERSION {
            return Err(format!(
                "it was made by a newer LISE (backup version {}, this one reads up to {VERSION})",
                m.version
            ));
        }
        Ok(m)
    }
}

/// An id as a file name: letters, digits, `-` and `_` as they are, any
/// other character as `~` and its code in hex.
fn path_safe(id: &str) -> String {
    id.chars()
        .map(
            |c| {
                if c.is_ascii_alphanumeric() || c == '-' || c == '_' {
                    c.to_string()
                } else {
                    format!("~{:x}", c as u32)
                }
            },
        )
        .collect()
}

/// ".jpg" from "IMG_0042.JPG"; "" where the name has no plain extension.
fn extension(name: &str) -> String {
    match name.rsplit_once('.') {
        Some((_, ext)) if (1..=5).contains(&ext.len()) && ext.chars().all(|c| c.is_ascii_alphanumeric()) => {
            format!(".{}", ext.to_ascii_lowercase())
        }
        _ => String::new(),
    }
}

/// One file in an archive: where its contents start and how long they are.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TarEntry {
    pub path: String,
    pub size: u64,
    /// Offset of the contents from the start of the archive.
    pub data_at: u64,
}

impl TarEntry {
    /// Where the next header starts.
    pub fn next_header_at(&self) -> u64 {
        self.data_at + self.size + padding(self.size) as u64
    }
}

/// The zero bytes that pad `size` bytes of contents to a whole block.
pub fn padding(size: u64) -> usize {
    ((BLOCK - size % BLOCK) % BLOCK) as usize
}

/// The header of a regular file `path` of `size` bytes, modified at
/// `mtime_s` (seconds since 1970).
pub fn header(path: &str, size: u64, mtime_s: u64) -> Result<[u8; 512], String> {
    let mut h = tar::Header::new_ustar();
    h.set_path(path).map_err(|e| format!("“{path}” cannot be named in a tar archive ({e})"))?;
    h.set_size(size);
    h.set_mode(0o644);
    h.set_mtime(mtime_s);
    h.set_entry_type(tar::EntryType::Regular);
    h.set_cksum();
    Ok(*h.as_bytes())
}

/// Reads the header block at offset `at` of an archive of `archive_size`
/// bytes: `None` at the end of the archive (a zero block). Refuses a header
/// whose checksum is wrong, a kind other than a regular file, or contents
/// that run past the end of the file.
pub fn parse_header(block: &[u8], at: u64, archive_size: u64) -> Result<Option<TarEntry>, String> {
    if block.len() != BLOCK as usize {
        return Err(format!("it ends inside a header, at byte {at}"));
    }
    if block.iter().all(|&b| b == 0) {
        return Ok(None);
    }
    let h = tar::Header::from_byte_slice(block);
    let mut recomputed = h.clone();
    recomputed.set_cksum();
    if h.cksum().ok().is_none_or(|stated| recomputed.cksum().ok() != Some(stated)) {
        return Err(format!("the header at byte {at} is damaged or not a tar header (its checksum is wrong)"));
    }
    let path = String::from_utf8_lossy(&h.path_bytes()).into_owned();
    if !h.entry_type().is_file() {
        return Err(format!("“{path}” (at byte {at}) is not a file"));
    }
    let size = h.size().map_err(|_| format!("the size of “{path}” is unreadable"))?;
    let data_at = at + BLOCK;
    if data_at.saturating_add(size) > archive_size {
        return Err(format!(
            "“{path}” is cut short: it needs {size} bytes from byte {data_at}, the file has {archive_size}"
        ));
    }
    Ok(Some(TarEntry { path, size, data_at }))
}

/// An inspection of a checked backup, with where its photo lies.
#[derive(Debug, Clone, PartialEq)]
pub struct Restorable {
    pub record: Inspection,
    pub photo: TarEntry,
}

/// The files a backup must hold as text: its manifest and records.
pub fn text_paths(entries: &[TarEntry]) -> Result<Vec<&TarEntry>, String> {
    let texts: Vec<&TarEntry> =
        entries.iter().filter(|e| e.path == MANIFEST_PATH || e.path.starts_with("inspections/")).collect();
    if let Some(big) = texts.iter().find(|e| e.size > MAX_TEXT_BYTES) {
        return Err(format!("“{}” is {} MB, too large for a record", big.path, big.size >> 20));
    }
    Ok(texts)
}

/// Checks a whole backup before anything is imported: its manifest, every
/// record it names (readable, of the id the manifest gives, each id once)
/// and every photo (present, of the size its record states). `texts` holds
/// the contents of [`text_paths`].
pub fn check(entries: &[TarEntry], texts: &BTreeMap<String, String>) -> Result<Vec<Restorable>, String> {
    let Some(manifest) = texts.get(MANIFEST_PATH) else {
        return Err(format!("it holds no {MANIFEST_PATH}: it is not a LISE backup"));
    };
    let manifest = Manifest::from_json(manifest)?;
    let by_path: BTreeMap<&str, &TarEntry> = entries.iter().map(|e| (e.path.as_str(), e)).collect();
    let mut ids = BTreeSet::new();
    let mut out = Vec::with_capacity(manifest.inspections.len());
    for entry in &manifest.inspections {
        let text = texts
            .get(&entry.record)
            .ok_or_else(|| format!("the record “{}” of “{}” is missing", entry.record, entry.name))?;
        let record = Inspection::from_json(text).map_err(|e| format!("“{}” is {e}", entry.record))?;
        if record.id != entry.id {
            return Err(format!("“{}” holds inspection {}, the manifest says {}", entry.record, record.id, entry.id));
        }
        if !ids.insert(record.id.clone()) {
            return Err(format!("inspection {} is in it twice", record.id));
        }
        let photo = by_path
            .get(entry.photo.as_str())
            .ok_or_else(|| format!("the photo “{}” of “{}” is missing", entry.photo, entry.name))?;
        if photo.size != entry.photo_bytes || (record.photo.bytes != 0 && photo.size != record.photo.bytes) {
            return Err(format!(
                "the photo “{}” of “{}” has {} bytes, its record says {}",
                entry.photo, entry.name, photo.size, record.photo.bytes
            ));
        }
        if photo.size == 0 {
            return Err(format!("the photo “{}” of “{}” is empty", entry.photo, entry.name));
        }
        out.push(Restorable { record, photo: (*photo).clone() });
    }
    Ok(out)
}

/// How an inspection of a backup meets the device's.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Meeting {
    /// Not on the device: added.
    New,
    /// The same on both sides: left alone.
    Same,
    /// The backup's was changed last: it replaces the device's, which is
    /// kept as a copy.
    BackupNewer,
    /// The device's was changed last: it stays, the backup's is kept as a copy.
    DeviceNewer,
}

pub fn meet(backup: &Inspection, device: Option<&Inspection>) -> Meeting {
    match device {
        None => Meeting::New,
        Some(d) if d.content() == backup.content() => Meeting::Same,
        Some(d) if backup.updated_ms > d.updated_ms => Meeting::BackupNewer,
        Some(_) => Meeting::DeviceNewer,
    }
}

/// The version that lost a [`meet`], kept as an inspection of its own: its
/// id derived from the original and its save time (so that importing again
/// finds it, and duplicates nothing), its name saying which version it is.
/// `saved_at` is its save time as the user's clock reads it.
pub fn as_copy(older: &Inspection, saved_at: &str) -> Inspection {
    let mut copy = older.clone();
    copy.id = format!("{}~{:x}", older.id, older.updated_ms.max(0.0) as u64);
    copy.name = format!("{} (version of {saved_at})", older.name);
    copy
}

/// What an import did, for the user.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Outcome {
    pub added: usize,
    pub same: usize,
    /// Inspections on both sides that differed: both versions kept.
    pub both_kept: usize,
}

impl Outcome {
    pub fn count(&mut self, meeting: Meeting) {
        match meeting {
            Meeting::New => self.added += 1,
            Meeting::Same => self.same += 1,
            Meeting::BackupNewer | Meeting::DeviceNewer => self.both_kept += 1,
        }
    }

    /// "2 added, 1 already here, 1 changed on both sides: both versions kept".
    pub fn describe(&self) -> String {
        let mut parts = vec![format!("{} added", self.added)];
        if self.same > 0 {
            parts.push(format!("{} already here", self.same));
        }
        if self.both_kept > 0 {
            parts.push(format!("{} changed on both sides: both versions kept", self.both_kept));
        }
        parts.join(", ")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn record(id: &str, updated_ms: f64) -> Inspection {
        let text = include_str!("../../../tests/fixtures/inspection.json");
        let mut r = Inspection::from_json(text).unwrap();
        r.id = id.into();
        r.updated_ms = updated_ms;
        r
    }

    /// An archive of `files` as the page writes one, and its entries as the
    /// page reads them back.
    fn archive(files: &[(&str, &[u8])]) -> Vec<u8> {
        let mut out = Vec::new();
        for (path, bytes) in files {
            out.extend(header(path, bytes.len() as u64, 1_700_000_000).unwrap());
            out.extend(*bytes);
            out.extend(vec![0; padding(bytes.len() as u64)]);
        }
        out.extend(END_OF_ARCHIVE);
        out
    }

    fn entries(archive: &[u8]) -> Result<Vec<TarEntry>, String> {
        let mut at = 0u64;
        let mut out = Vec::new();
        loop {
            let end = (at + BLOCK).min(archive.len() as u64);
            match parse_header(&archive[at as usize..end as usize], at, archive.len() as u64)? {
                Some(e) => {
                    at = e.next_header_at();
                    out.push(e);
                }
                None => return Ok(out),
            }
        }
    }

    fn backup_of(records: &[Inspection], photo: &[u8]) -> (Vec<u8>, Manifest) {
        let manifest = Manifest::new(1.0, records.iter().map(|r| Entry::of(r, photo.len() as u64)).collect());
        let json = manifest.to_json();
        let texts: Vec<(String, String)> =
            records.iter().map(|r| (Entry::of(r, 0).record, r.to_json_pretty())).collect();
        let photos: Vec<String> = records.iter().map(|r| Entry::of(r, 0).photo).collect();
        let mut files: Vec<(&str, &[u8])> = vec![(MANIFEST_PATH, json.as_bytes())];
        for ((path, text), photo_path) in texts.iter().zip(&photos) {
            files.push((path, text.as_bytes()));
            files.push((photo_path, photo));
        }
        (archive(&files), manifest)
    }

    fn read_back(archive: &[u8]) -> Result<Vec<Restorable>, String> {
        let entries = entries(archive)?;
        let texts = text_paths(&entries)?
            .into_iter()
            .map(|e| {
                let bytes = &archive[e.data_at as usize..(e.data_at + e.size) as usize];
                (e.path.clone(), String::from_utf8_lossy(bytes).into_owned())
            })
            .collect();
        check(&entries, &texts)
    }

    #[test]
    fn a_backup_reads_back_as_it_was_written_and_is_a_tar_that_tar_reads() {
        let mut a = record("18c-1", 10.0);
        a.photo.bytes = 17;
        let mut b = record("18d/2", 20.0);
        b.photo.bytes = 17;
        b.photo.name = "IMG 7.JPEG".into();
        let photo = b"not really a jpeg";
        let (bytes, manifest) = backup_of(&[a.clone(), b.clone()], photo);
        assert_eq!(manifest.inspections[1].photo, "photos/18d~2f2.jpeg", "ids are made safe as file names");
        let back = read_back(&bytes).unwrap();
        assert_eq!(back.iter().map(|r| &r.record).collect::<Vec<_>>(), [&a, &b]);
        let p = &back[1].photo;
        assert_eq!(&bytes[p.data_at as usize..(p.data_at + p.size) as usize], photo);

        // The tar crate's own reader sees the same files.
        let mut reader = tar::Archive::new(bytes.as_slice());
        let names: Vec<String> =
            reader.entries().unwrap().map(|e| e.unwrap().path().unwrap().display().to_string()).collect();
        assert_eq!(
            names,
            [
                "lise-backup.json",
                "inspections/18c-1.json",
                "photos/18c-1.jpg",
                "inspections/18d~2f2.json",
                "photos/18d~2f2.jpeg"
            ]
        );
    }

    #[test]
    fn a_damaged_or_foreign_file_is_refused_with_its_reason() {
        let mut a = record("a", 1.0);
        a.photo.bytes = 4;
        let (good, _) = backup_of(std::slice::from_ref(&a), b"four");

        let mut flipped = good.clone();
        flipped[600] ^= 0x20; // inside the manifest's text
        assert!(read_back(&flipped).unwrap_err().contains("unreadable"), "{:?}", read_back(&flipped));
        let mut bad_header = good.clone();
        bad_header[10] ^= 1;
        assert!(read_back(&bad_header).unwrap_err().contains("checksum"));
        let cut = &good[..good.len() - 1024 - 512];
        assert!(read_back(cut).unwrap_err().contains("cut short"), "{:?}", read_back(cut));
        assert!(read_back(b"PK\x03\x04 a zip, not a tar").unwrap_err().contains("ends inside a header"));

        let no_manifest = archive(&[("notes.txt", b"hello")]);
        assert!(read_back(&no_manifest).unwrap_err().contains("not a LISE backup"));
        let other = archive(&[(MANIFEST_PATH, br#"{"format":"x","version":1,"made_ms":0,"inspections":[]}"#)]);
        assert!(read_back(&other).unwrap_err().contains("format “x”"));
        let newer =
            archive(&[(MANIFEST_PATH, br#"{"format":"lise-backup","version":9,"made_ms":0,"inspections":[]}"#)]);
        assert!(read_back(&newer).unwrap_err().contains("newer LISE"));

        let (wrong_size, _) = backup_of(std::slice::from_ref(&a), b"five!");
        assert!(read_back(&wrong_size).unwrap_err().contains("has 5 bytes, its record says 4"));
        let twice = {
            let m = Manifest::new(0.0, vec![Entry::of(&a, 4), Entry::of(&a, 4)]);
            let (json, text) = (m.to_json(), a.to_json());
            archive(&[
                (MANIFEST_PATH, json.as_bytes()),
                ("inspections/a.json", text.as_bytes()),
                ("photos/a.jpg", b"four"),
            ])
        };
        assert!(read_back(&twice).unwrap_err().contains("twice"));
        let not_a_record = {
            let m = Manifest::new(0.0, vec![Entry::of(&a, 4)]);
            archive(&[
                (MANIFEST_PATH, m.to_json().as_bytes()),
                ("inspections/a.json", b"{}"),
                ("photos/a.jpg", b"four"),
            ])
        };
        assert!(read_back(&not_a_record).unwrap_err().contains("inspections/a.json” is not an inspection"));
    }

    #[test]
    fn merging_adds_new_leaves_equal_and_keeps_both_versions_of_a_changed_one() {
        let here = record("a", 10.0);
        assert_eq!(meet(&here, None), Meeting::New);
        let mut resaved = here.clone();
        resaved.updated_ms = 99.0;
        resaved.analysis.decode_ms += 5.0;
        assert_eq!(meet(&resaved, Some(&here)), Meeting::Same, "a save time and analysis timings are no change");
        let mut edited = here.clone();
        edited.name = "edited elsewhere".into();
        edited.updated_ms = 20.0;
        assert_eq!(meet(&edited, Some(&here)), Meeting::BackupNewer);
        assert_eq!(meet(&here, Some(&edited)), Meeting::DeviceNewer);

        let copy = as_copy(&here, "2026-12-19 10:00");
        assert_eq!(copy.id, "a~a");
        assert!(copy.name.ends_with("(version of 2026-12-19 10:00)"));
        assert_eq!(
            meet(&as_copy(&here, "2026-12-19 10:00"), Some(&copy)),
            Meeting::Same,
            "importing again adds no copy"
        );

        let mut o = Outcome::default();
        for m in [Meeting::New, Meeting::New, Meeting::Same, Meeting::DeviceNewer] {
            o.count(m);
        }
        assert_eq!(o.describe(), "2 added, 1 already here, 1 changed on both sides: both versions kept");
    }
}
