#!/usr/bin/env bash
# Runs every test of LISE: native (unit and integration), wasm in headless
# Chromium (wasm-bindgen-test), and end-to-end against the built web app.
# Installs whatever is missing first (scripts/setup.sh), so it works on a
# fresh machine with only Rust and the package registries.
set -euo pipefail
cd "$(dirname "$0")/.."
export PATH="$PWD/node_modules/.bin:$HOME/.cargo/bin:$PATH"

step() { printf '\n== %s ==\n' "$*"; }

step "formatting (cargo fmt --check)"
cargo fmt --version >/dev/null 2>&1 || rustup component add rustfmt
cargo fmt --all -- --check

step "lints (cargo clippy: native, the page's wasm build and the worker's)"
cargo clippy --version >/dev/null 2>&1 || rustup component add clippy
rustup target list --installed | grep -q '^wasm32-unknown-unknown$' || rustup target add wasm32-unknown-unknown
cargo clippy --all-targets -- -D warnings
cargo clippy --target wasm32-unknown-unknown --no-default-features --features ui --lib --bin lise-web --test wasm_app \
  -- -D warnings
cargo clippy --target wasm32-unknown-unknown --lib --bin lise-worker --test browser --test wasm_fallback --bench wasm_bench \
  -- -D warnings

step "set-up"
scripts/setup.sh

step "native tests (cargo test)"
cargo test

step "the GPU paths on a software GPU (features wgpu and vulkan)"
# No GPU here: the tests run on wgpu's OpenGL adapter, a software one (Mesa,
# which Chromium's packages bring). Vulkan is kept out (no driver file): Mesa's
# lavapipe crashes Burn, and SwiftShader's Vulkan fails the training tests
# (BENCHMARKS.md). This proves the training path and the device script
# (scripts/device-gpu.sh), not their speed.
export VK_ICD_FILENAMES=/nonexistent/no-vulkan-driver.json
export XDG_RUNTIME_DIR=${XDG_RUNTIME_DIR:-/tmp/lise-xdg-$UID}
mkdir -p "$XDG_RUNTIME_DIR" && chmod 700 "$XDG_RUNTIME_DIR"
cargo clippy --features wgpu,vulkan --lib --tests --example net_bench -- -D warnings
cargo test --features wgpu,vulkan --lib train::gpu_tests
PROFILE=dev scripts/device-gpu.sh build
scripts/device-gpu.sh run --smoke
unset VK_ICD_FILENAMES

step "wasm tests in headless Chromium (wasm-bindgen-test)"
export CHROMEDRIVER=/usr/bin/chromedriver WASM_BINDGEN_TEST_TIMEOUT=300
# The page is built without the network (feature `ui`), the rest with it,
# as Trunk builds the app's two modules (index.html); in the release profile
# as the app ships, so that these tests and the end-to-end build share every
# compiled dependency (a fresh machine compiles Burn for wasm once, not twice).
cargo test --release --target wasm32-unknown-unknown --no-default-features --features ui --test wasm_app
cargo test --release --target wasm32-unknown-unknown --test browser --test wasm_fallback

step "end-to-end tests of the built app"
LISE_SKIP_SETUP=1 scripts/e2e.sh
