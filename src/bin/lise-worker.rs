//! `lise-worker`: the web app's analysis worker, built by Trunk for wasm32
//! with feature `net` and started by the page through `www/worker.js`.

#[cfg(all(target_arch = "wasm32", feature = "net"))]
fn main() {
    use wasm_bindgen::JsCast;
    console_error_panic_hook::set_once();
    match js_sys::global().dyn_into::<web_sys::DedicatedWorkerGlobalScope>() {
        Ok(scope) => lise::app::worker::serve(scope),
        Err(_) => web_sys::console::error_1(&"lise-worker runs in a dedicated worker only".into()),
    }
}

#[cfg(not(all(target_arch = "wasm32", feature = "net")))]
fn main() {
    eprintln!("lise-worker is the web app's analysis worker: it is built by `trunk build`.");
}
