//! The model the page estimates with: the bundled demo model, or the one
//! the engineer imported, remembered across visits in localStorage
//! ([`super::storage`]).
//!
//! The page never reads a model file itself: the worker checks an imported
//! file in full (metadata and weights, as it would be loaded) and keeps it
//! in Cache Storage ([`super::model_cache`]) before anything changes here,
//! so a wrong file never replaces a working model.

pub use super::protocol::ModelInfo as ModelChoice;

/// Where the bundled model is served, relative to the app's base URL.
pub const BUNDLED_MODEL: &str = "models/demo.lise";
/// The bundled model's file name, as the page names it.
pub const BUNDLED_NAME: &str = "demo.lise";

/// An absolute URL for `path` under the app's base.
pub fn app_url(path: &str) -> String {
    let base =
        web_sys::window().and_then(|w| w.document()).and_then(|d| d.base_uri().ok().flatten()).unwrap_or_default();
    web_sys::Url::new_with_base(path, &base).map(|u| u.href()).unwrap_or_else(|_| path.into())
}

/// The URL and name of the imported model chosen on an earlier visit.
pub fn remembered() -> Option<(String, String)> {
    super::storage::remembered_model()
}

/// Remembers `model` as the one in use (nothing for the bundled one).
pub fn remember(model: &ModelChoice) {
    super::storage::remember_model(model.imported.then_some((model.url.as_str(), model.name.as_str())));
}

/// Goes back to the bundled model on later visits.
pub fn forget() {
    super::storage::remember_model(None);
}
