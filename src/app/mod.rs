//! The browser app (wasm32 only): Yew function components, one per file,
//! with the state in one reducer ([`state`]) and the heavy work on each photo
//! in a dedicated worker ([`analyser`] on the page's side, [`worker`] on the
//! worker's).
//!
//! One wasm module plays both parts: [`start`] renders the app where there is
//! a window, and serves analysis requests inside the worker.

pub mod analyser;
pub mod analysis;
pub mod annotate;
pub mod error_banner;
pub mod inspection;
pub mod inspection_idb;
pub mod inspection_keeper;
pub mod inspection_list;
pub mod inspection_store;
pub mod marker_size;
pub mod model_panel;
pub mod model_store;
pub mod photo_picker;
pub mod photo_view;
pub mod progress;
pub mod protocol;
pub mod roi_table;
pub mod root;
pub mod scale_readout;
pub mod state;
pub mod storage;
pub mod texture;
pub mod texture_readout;
pub mod toolbar;
pub mod worker;

use wasm_bindgen::JsCast;

/// The web entry point, called by `main` of the `lise-web` binary.
pub fn start() {
    console_error_panic_hook::set_once();
    let global = js_sys::global();
    if global.dyn_ref::<web_sys::Window>().is_none()
        && let Some(scope) = global.dyn_ref::<web_sys::DedicatedWorkerGlobalScope>()
    {
        worker::serve(scope.clone());
        return;
    }
    let root = web_sys::window()
        .and_then(|w| w.document())
        .and_then(|d| d.get_element_by_id("app"));
    match root {
        Some(el) => yew::Renderer::<root::App>::with_root(el).render(),
        None => yew::Renderer::<root::App>::new().render(),
    };
}
