//! What the page keeps in the browser's localStorage, and under which keys:
//! the marker side last entered, the inspection open, the imported model in
//! use, each structure's calibration and tuned model for each model, and
//! the tuning under way. Storage can be missing or refused (private
//! windows, full quota): then the defaults apply and nothing fails.

use super::state::valid_marker_mm;

const MARKER_MM_KEY: &str = "lise.marker_mm";
const OPEN_INSPECTION_KEY: &str = "lise.inspection.open";
const MODEL_KEY: &str = "lise.model";
const CORRECTION_KEY: &str = "lise.correction";
const TUNING_KEY: &str = "lise.tuning";
const TUNING_UNDER_WAY_KEY: &str = "lise.tuning.under-way";

/// The printed marker side the thesis's survey used, mm.
pub const DEFAULT_MARKER_MM: f64 = 94.0;

fn storage() -> Option<web_sys::Storage> {
    web_sys::window()?.local_storage().ok().flatten()
}

/// The marker side the user last entered, mm.
pub fn load_marker_mm() -> f64 {
    storage()
        .and_then(|s| s.get_item(MARKER_MM_KEY).ok().flatten())
        .and_then(|v| v.trim().parse::<f64>().ok())
        .filter(|v| valid_marker_mm(*v))
        .unwrap_or(DEFAULT_MARKER_MM)
}

pub fn save_marker_mm(mm: f64) {
    if let Some(s) = storage() {
        let _ = s.set_item(MARKER_MM_KEY, &mm.to_string());
    }
}

/// The inspection that was open when the page was last used.
pub fn last_open() -> Option<String> {
    storage()?.get_item(OPEN_INSPECTION_KEY).ok().flatten().filter(|id| !id.is_empty())
}

/// Remembers the inspection open now (`None`: none).
pub fn remember_open(id: Option<&str>) {
    if let Some(s) = storage() {
        let _ = match id {
            Some(id) => s.set_item(OPEN_INSPECTION_KEY, id),
            None => s.remove_item(OPEN_INSPECTION_KEY),
        };
    }
}

/// The URL and name of the imported model chosen on an earlier visit.
pub fn remembered_model() -> Option<(String, String)> {
    let choice = storage()?.get_item(MODEL_KEY).ok()??;
    let (url, name) = choice.split_once('\n')?;
    Some((url.into(), name.into()))
}

/// Remembers an imported model as the one in use (`None`: the bundled one,
/// on later visits too).
pub fn remember_model(imported: Option<(&str, &str)>) {
    if let Some(s) = storage() {
        let _ = match imported {
            Some((url, name)) => s.set_item(MODEL_KEY, &format!("{url}\n{name}")),
            None => s.remove_item(MODEL_KEY),
        };
    }
}

/// A structure's last calibration for one model, as kept.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct KeptCalibration {
    /// The structure as the inspector named it.
    pub structure: String,
    pub correction: crate::site::Correction,
    /// Photos of the structure that gave no examples, each with why.
    #[serde(default)]
    pub left_out: Vec<String>,
}

/// A structure's last tuning of one model, as kept.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct KeptTuning {
    /// The structure as the inspector named it.
    pub structure: String,
    pub summary: crate::tune::TuneSummary,
    /// The tuned model, kept on the device, when the tuning earned its use.
    pub model: Option<crate::app::protocol::ModelInfo>,
    /// Photos of the structure that gave no examples, each with why.
    #[serde(default)]
    pub left_out: Vec<String>,
}

/// The key of what `structure` keeps under `prefix` for the model at `model_url`.
fn structure_model_key(prefix: &str, structure: &str, model_url: &str) -> String {
    let structure = crate::app::inspections::site::structure_key(structure);
    format!("{prefix}\n{structure}\n{model_url}")
}

fn load_json<T: serde::de::DeserializeOwned>(key: &str) -> Option<T> {
    serde_json::from_str(&storage()?.get_item(key).ok()??).ok()
}

/// Keeps `value` under `key` (`None`: forgets it); false where storage refused it.
fn keep_json<T: serde::Serialize>(key: &str, value: Option<&T>) -> bool {
    let Some(s) = storage() else { return false };
    match value.map(serde_json::to_string) {
        Some(Ok(json)) => s.set_item(key, &json).is_ok(),
        Some(Err(_)) => false,
        None => s.remove_item(key).is_ok(),
    }
}

/// `structure`'s last calibration for the model at `model_url`.
pub fn calibration(structure: &str, model_url: &str) -> Option<KeptCalibration> {
    load_json(&structure_model_key(CORRECTION_KEY, structure, model_url))
}

/// Keeps `calibration` for its structure and the model at `model_url`
/// (`None`: forgets it); false where storage refused it.
pub fn keep_calibration(structure: &str, model_url: &str, calibration: Option<&KeptCalibration>) -> bool {
    keep_json(&structure_model_key(CORRECTION_KEY, structure, model_url), calibration)
}

/// `structure`'s last tuning of the model at `model_url`.
pub fn tuning(structure: &str, model_url: &str) -> Option<KeptTuning> {
    load_json(&structure_model_key(TUNING_KEY, structure, model_url))
}

/// Keeps `tuning` for its structure and the model at `model_url` (`None`:
/// forgets it); false where storage refused it.
pub fn keep_tuning(structure: &str, model_url: &str, tuning: Option<&KeptTuning>) -> bool {
    keep_json(&structure_model_key(TUNING_KEY, structure, model_url), tuning)
}

/// The structure and model URL of the tuning that was under way when the
/// page was last left, if one was: it is resumed.
pub fn tuning_under_way() -> Option<(String, String)> {
    load_json(TUNING_UNDER_WAY_KEY)
}

/// Remembers the tuning under way (`None`: none is).
pub fn mark_tuning_under_way(tuning: Option<(&str, &str)>) {
    keep_json(TUNING_UNDER_WAY_KEY, tuning.as_ref());
}
