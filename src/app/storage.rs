//! Small settings kept in the browser's localStorage. Storage can be missing
//! or refused (private windows, full quota): then the defaults apply and
//! nothing fails.

const MARKER_MM_KEY: &str = "lise.marker_mm";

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

/// Printed markers from 1 mm to 2 m make sense.
pub fn valid_marker_mm(mm: f64) -> bool {
    mm.is_finite() && (1.0..=2000.0).contains(&mm)
}
