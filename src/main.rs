//! `lise-web`: the web page, built by Trunk for wasm32 with feature `ui`
//! (see `index.html`). Natively it does nothing; the native face is `lise`.

#[cfg(all(target_arch = "wasm32", feature = "ui"))]
fn main() {
    lise::app::start();
}

#[cfg(not(all(target_arch = "wasm32", feature = "ui")))]
fn main() {
    eprintln!(
        "lise-web is the browser app: build it with `trunk build` (or run scripts/serve.sh); the command-line tool is `lise`."
    );
}
