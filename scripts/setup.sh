#!/usr/bin/env bash
# Installs what building and testing LISE needs, skipping whatever is already
# present at the right version. Safe to run again; CI runs it on every build.
set -euo pipefail
cd "$(dirname "$0")/.."

TRUNK_VERSION=0.21.14
# Must equal the wasm-bindgen crate version pinned in Cargo.toml / Cargo.lock.
WASM_BINDGEN_VERSION=$(grep -A1 '^name = "wasm-bindgen"$' Cargo.lock | sed -n 's/^version = "\(.*\)"/\1/p')
BINARYEN_NPM_VERSION=132.0.0

log() { printf '[setup] %s\n' "$*"; }
have_version() { command -v "$1" >/dev/null 2>&1 && "$1" --version 2>/dev/null | grep -q "$2"; }

export PATH="$HOME/.cargo/bin:$PATH"

if ! rustup target list --installed | grep -q '^wasm32-unknown-unknown$'; then
  log "adding Rust target wasm32-unknown-unknown"
  rustup target add wasm32-unknown-unknown
fi

# Debian packages, as root or through sudo.
as_root() { if [ "$(id -u)" = 0 ]; then "$@"; else sudo "$@"; fi; }
apt_install() {
  log "installing $* (Debian packages)"
  export DEBIAN_FRONTEND=noninteractive
  as_root apt-get update -qq
  as_root apt-get install -y -qq "$@" >/dev/null
}

# The browser tests use these exact paths (webdriver.json, tests/e2e).
if [ ! -x /usr/bin/chromium ] || [ ! -x /usr/bin/chromedriver ]; then
  apt_install chromium chromium-driver
fi

# The report test reads the PDF that Chromium prints (pdfinfo, pdftoppm).
if ! command -v pdftoppm >/dev/null || ! command -v pdfinfo >/dev/null; then
  apt_install poppler-utils
fi

# Node.js runs the end-to-end tests and wasm-opt; playwright-core wants 18+.
if ! command -v node >/dev/null || ! command -v npm >/dev/null; then
  apt_install nodejs npm
fi
node_major=$(node -p 'process.versions.node.split(".")[0]')
if [ "$node_major" -lt 18 ]; then
  echo "[setup] Node.js $(node --version) is too old: the end-to-end tests need 18 or newer" >&2
  exit 1
fi

# The two build tools are compiled without link-time optimisation and at
# opt-level 1 (their own release profiles ask for fat LTO in one codegen unit):
# that halves their build on a fresh machine, and neither is where a build or
# a test spends its time.
quick_install() {
  CARGO_PROFILE_RELEASE_LTO=false CARGO_PROFILE_RELEASE_CODEGEN_UNITS=16 CARGO_PROFILE_RELEASE_OPT_LEVEL=1 \
    CARGO_PROFILE_RELEASE_DEBUG=0 cargo install "$@"
}

if ! have_version wasm-bindgen "$WASM_BINDGEN_VERSION"; then
  log "building wasm-bindgen-cli $WASM_BINDGEN_VERSION"
  # --locked fails here: the CLI's lock file pins a crate the registry lacks.
  quick_install --force wasm-bindgen-cli --version "$WASM_BINDGEN_VERSION"
fi

if ! have_version trunk "$TRUNK_VERSION"; then
  log "building trunk $TRUNK_VERSION"
  quick_install --locked --force trunk --version "$TRUNK_VERSION"
fi

# Node tools for the end-to-end tests and wasm-opt (Debian's binaryen is too old
# for current rustc output), pinned by package-lock.json.
if [ ! -x node_modules/.bin/wasm-opt ] || ! node_modules/.bin/wasm-opt --version | grep -q "${BINARYEN_NPM_VERSION%%.*}" \
   || [ ! -d node_modules/playwright-core ]; then
  log "installing node packages"
  npm ci --no-audit --no-fund --loglevel=error
fi
log "ready"
