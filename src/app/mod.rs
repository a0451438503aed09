//! The browser app, in two wasm32 builds of this crate, and in rooms:
//! - the page (feature `ui`, see `start`): its components (`page`), the
//!   state in one reducer ([`state`]), the inspections kept on the device
//!   ([`inspections`]), the browser objects behind the state's photos
//!   (`photo_objects`), the settings kept in localStorage (`storage`,
//!   `model_store`), and `worker_client`, which hands every heavy job to
//!   the worker;
//! - the analysis worker (feature `net`, see `worker::serve`): decodes each
//!   photo, finds its markers, checks model files and runs the texture
//!   estimate (`worker::texture`).
//!
//! [`protocol`] (the messages between the two), `photo_analysis` (the work
//! on one photo, and the helpers both use) and `model_cache` are shared by
//! both. The state, its reducer, the protocol and the inspection record are
//! plain Rust and build on every target, so their tests run natively; the
//! rest is the browser's. The page has no network in it, so it is small and
//! starts fast; the worker's module is fetched and compiled off the main
//! thread.

// Plain Rust, built and tested on every target.
pub mod inspections;
pub mod protocol;
pub mod state;

#[cfg(target_arch = "wasm32")]
pub mod model_cache;
#[cfg(target_arch = "wasm32")]
pub mod photo_analysis;

#[cfg(all(target_arch = "wasm32", feature = "net"))]
pub mod worker;

#[cfg(all(target_arch = "wasm32", feature = "ui"))]
pub mod download;
#[cfg(all(target_arch = "wasm32", feature = "ui"))]
pub mod model_store;
#[cfg(all(target_arch = "wasm32", feature = "ui"))]
pub mod page;
#[cfg(all(target_arch = "wasm32", feature = "ui"))]
pub mod photo_objects;
#[cfg(all(target_arch = "wasm32", feature = "ui"))]
pub mod storage;
#[cfg(all(target_arch = "wasm32", feature = "ui"))]
pub mod worker_client;

/// The page's entry point, called by `main` of the `lise-web` binary. The
/// first render runs in a task of its own, after the one that instantiated
/// the module: two shorter tasks keep the page responsive where one long one
/// would not.
#[cfg(all(target_arch = "wasm32", feature = "ui"))]
pub fn start() {
    console_error_panic_hook::set_once();
    gloo_timers::callback::Timeout::new(0, render).forget();
}

/// Renders the app in place of the static first view.
#[cfg(all(target_arch = "wasm32", feature = "ui"))]
fn render() {
    let root = web_sys::window().and_then(|w| w.document()).and_then(|d| d.get_element_by_id("app"));
    match root {
        Some(el) => {
            // The static first view in index.html goes: the app takes its place.
            el.set_inner_html("");
            yew::Renderer::<page::root::App>::with_root(el).render()
        }
        None => yew::Renderer::<page::root::App>::new().render(),
    };
}
