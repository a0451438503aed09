//! What the page keeps in the browser's localStorage, and under which keys:
//! the marker side last entered, the inspection open, the imported model in
//! use. Storage can be missing or refused (private windows, full quota):
//! then the defaults apply and nothing fails.

use super::state::valid_marker_mm;

const MARKER_MM_KEY: &str = "lise.marker_mm";
const OPEN_INSPECTION_KEY: &str = "lise.inspection.open";
const MODEL_KEY: &str = "lise.model";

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
