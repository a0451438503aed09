//! `lise-web`: the web face, built by Trunk for wasm32 (see `index.html`).
//! Natively it does nothing; the native face is the `lise` binary.

#[cfg(target_arch = "wasm32")]
fn main() {
    lise::app::start();
}

#[cfg(not(target_arch = "wasm32"))]
fn main() {
    eprintln!(
        "lise-web is the browser app: build it with `trunk build` (or run scripts/serve.sh); the command-line tool is `lise`."
    );
}
