//! An inspection: one photo with what was drawn and found on it, kept on the
//! device so that it survives a reload, a crash and going offline, and
//! exported as JSON.
//!
//! The record ([`Inspection`]) holds everything but the photo's bytes, which
//! the store keeps beside it as a `Blob` (see `store`, on the page). Plain
//! Rust, like the state that makes it: it builds and is tested on every
//! target.
//! The same JSON is what the store keeps and what "Export JSON" downloads, so
//! an export can be read back as it was saved.
//!
//! # JSON schema, version 1
//!
//! One object:
//!
//! | field | type | meaning |
//! |---|---|---|
//! | `format` | `"lise-inspection"` | what this file is |
//! | `version` | `1` | this schema; readers refuse a newer one |
//! | `id` | string | the inspection's id on the device |
//! | `name` | string | the inspector's name for it (default: photo stem and date) |
//! | `created_ms`, `updated_ms` | number | ms since 1970-01-01 UTC; `created_ms` is the inspection's date and time |
//! | `site` | object | where it was made: `structure`, `location` (the element or place on it; both strings, may be empty) and `position` (`null`, or `{latitude, longitude, accuracy_m, at_ms}`: the device's position, WGS 84 degrees and its 95 % radius in m, taken only when the inspector asked for it); absent in records written before it (read as empty) |
//! | `photo` | `{ name, width, height, bytes, type }` | the photo file (name, MIME type, size in bytes) and its size in px, display orientation |
//! | `marker_mm` | number | the printed marker's side the scale used, mm |
//! | `analysis` | object | the marker search: `width`, `height`, `markers` (each `id`, `dictionary`, `corners` as four `{x, y}` TL, TR, BR, BL in photo px, `quality`, `corrected_bits`), `decode_ms`, `detect_ms`, `ran_in` |
//! | `rois` | array | the ROIs in photo px: `{ kind: "line" \| "rect" \| "width", a: {x, y}, b: {x, y} }` or `{ kind: "polyline" \| "polygon", points: [{x, y}…] }` |
//! | `defects` | array | what each ROI is, one per ROI in the same order: `{ kind, name, note }`, `kind` one of `"crack"`, `"spall"`, `"delamination"`, `"efflorescence"`, `"corrosion_stain"`, `"exposed_rebar"`, `"other"` or `null`; absent in records written before it (read as empty descriptions) |
//! | `reference` | `null` or `[{x, y}, {x, y}]` | the reference line's ends, photo px |
//! | `reference_mm_text` | string | its length as typed, mm |
//! | `scale_choice` | `null` or `"marker"` \| `"texture"` \| `"reference"` | the scale the user picked; `null`: the best available |
//! | `texture` | `null` or object | the texture estimate: `px_per_mm` (median), `mean`, `p25`, `p75`, `patches`, `per_patch` (`[x, y, side_px, px_per_mm]`), `backend`, `fallback`, `ms`, `model` (`{name, imported, accuracy}`: the model file that made it; absent in older records) and `correction` (`{factor, structure, model, photos, error_before, error_after}`: the structure's calibration applied to every figure of it; absent when none was) |
//! | `scale` | `null` or object | the scale the sizes came from: `choice`, and `px_per_mm`, `low`, `high`, `source` (`{kind: "marker", dictionary, id}`, `{kind: "texture", patches, backend, model, corrected}` or `{kind: "reference", length_mm}`), and, on a tilted photo, `perspective` (`{kind: "marker", corners, side_mm}` or `{kind: "texture", field}`: how the scale changes across the photo) |
//! | `results` | array | the results table, one row per measured ROI: `index`, `name`, `kind`, `value`, `low`, `high`, `unit` (`"millimetre"` or `"square_millimetre"`), `perimeter_mm`, `perimeter_low_mm`, `perimeter_high_mm`, `grade`, `px_per_mm` (the scale the ROI was measured at; on a tilted photo, where it lies), `shown` (as on screen), `defect` (the kind's key or `""`), `note` |
//!
//! `scale` and `results` are derived from the rest; they are written so that
//! a reader needs no LISE code to use the numbers.

use crate::app::inspections::defect::Defect;
use crate::app::inspections::site::Site;
use crate::app::protocol::{Analysis, TextureEstimate};
use crate::geometry::Point;
use crate::measure::{ResultRow, Roi, Scale};
use serde::{Deserialize, Serialize};
use std::rc::Rc;

/// The `format` field of every inspection JSON.
pub const FORMAT: &str = "lise-inspection";
/// The schema version this code writes, and the newest it reads.
pub const VERSION: u32 = 1;

/// The photo file, described; its bytes are kept apart.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PhotoInfo {
    pub name: String,
    /// Display orientation, px.
    pub width: u32,
    pub height: u32,
    /// The file's size.
    pub bytes: u64,
    /// Its MIME type, as the browser named it ("" if unknown).
    #[serde(rename = "type")]
    pub mime: String,
}

/// Which scale the measurements use.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ScaleChoice {
    Marker,
    Texture,
    Reference,
}

/// The scale the results came from, with which choice gave it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct UsedScale {
    pub choice: ScaleChoice,
    #[serde(flatten)]
    pub scale: Scale,
}

/// One inspection as kept and exported (schema in the module doc).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Inspection {
    pub format: String,
    pub version: u32,
    pub id: String,
    pub name: String,
    pub created_ms: f64,
    pub updated_ms: f64,
    /// Records written before there were sites have none.
    #[serde(default)]
    pub site: Site,
    pub photo: PhotoInfo,
    pub marker_mm: f64,
    pub analysis: Analysis,
    pub rois: Vec<Roi>,
    /// One per ROI; records written before there were descriptions have none.
    #[serde(default)]
    pub defects: Vec<Defect>,
    pub reference: Option<[Point; 2]>,
    pub reference_mm_text: String,
    pub scale_choice: Option<ScaleChoice>,
    pub texture: Option<TextureEstimate>,
    pub scale: Option<UsedScale>,
    pub results: Vec<ResultRow>,
}

impl Inspection {
    pub fn to_json(&self) -> String {
        serde_json::to_string(self).unwrap_or_default()
    }

    /// The export: the same JSON, indented for people.
    pub fn to_json_pretty(&self) -> String {
        serde_json::to_string_pretty(self).unwrap_or_default()
    }

    /// Reads a record back, refusing other files and newer schemas.
    pub fn from_json(text: &str) -> Result<Inspection, String> {
        let record: Inspection = serde_json::from_str(text).map_err(|e| format!("not an inspection ({e})"))?;
        if record.format != FORMAT {
            return Err(format!("not an inspection (format “{}”)", record.format));
        }
        if record.version > VERSION {
            return Err(format!("made by a newer LISE (schema {}, this one reads up to {VERSION})", record.version));
        }
        Ok(record)
    }

    /// What a save would change: the record less its save time and the
    /// times its photo's analysis took (they differ each time it is
    /// analysed again).
    pub fn content(&self) -> Inspection {
        let mut r = self.clone();
        r.updated_ms = 0.0;
        r.analysis.decode_ms = 0.0;
        r.analysis.detect_ms = 0.0;
        r
    }

    /// What the list shows of it.
    pub fn summary(&self) -> Summary {
        Summary {
            id: self.id.clone(),
            name: self.name.clone(),
            structure: self.site.structure.clone(),
            location: self.site.location.clone(),
            created_ms: self.created_ms,
            updated_ms: self.updated_ms,
            roi_count: self.rois.len(),
            scale: self
                .scale
                .as_ref()
                .map(|s| format!("{} px/mm, {}", crate::measure::format_sig(s.scale.px_per_mm, 4), s.scale.source)),
        }
    }
}

/// One line of the list of kept inspections.
#[derive(Debug, Clone, PartialEq)]
pub struct Summary {
    pub id: String,
    pub name: String,
    pub structure: String,
    pub location: String,
    pub created_ms: f64,
    pub updated_ms: f64,
    pub roi_count: usize,
    /// The scale in use, e.g. "2.861 px/mm, marker ARUCO_ORIGINAL #7".
    pub scale: Option<String>,
}

/// The inspection open now: what the record needs that the rest of the
/// state does not hold.
#[derive(Debug, Clone, PartialEq)]
pub struct Current {
    pub id: String,
    pub name: String,
    pub created_ms: f64,
    pub site: Site,
    /// The size and MIME type of the photo's file (the page keeps the file
    /// under the shown photo's analysis id).
    pub photo_bytes: u64,
    pub photo_mime: String,
    /// Whether the store holds the photo already (a reopened inspection).
    pub photo_kept: bool,
}

/// A photo file handed to analysis job `job`, which becomes a new
/// inspection's photo once the photo is shown.
#[derive(Debug, Clone, PartialEq)]
pub struct PendingPhoto {
    pub job: u32,
    pub bytes: u64,
    pub mime: String,
    /// When it was chosen, as the user's clock reads it ("2026-12-13
    /// 20:58"): it goes into the inspection's default name.
    pub local_time: String,
}

/// An inspection being reopened: applied once its photo is analysed again.
#[derive(Debug, Clone, PartialEq)]
pub struct Reopening {
    /// The analysis job of its photo.
    pub job: u32,
    pub record: Rc<Inspection>,
}

/// The default name: the photo's name without extension, and when it was
/// chosen.
pub fn default_name(photo_name: &str, local_time: &str) -> String {
    let stem = photo_name.rsplit_once('.').map_or(photo_name, |(s, _)| s);
    format!("{stem} {local_time}")
}

/// An id unique on this device: the time it was made and the analysis job.
pub fn new_id(at_ms: f64, job: u32) -> String {
    format!("{:x}-{job:x}", at_ms.max(0.0) as u64)
}
