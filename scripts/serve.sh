#!/usr/bin/env bash
# Builds the web app (release) and serves it on http://127.0.0.1:${PORT:-8080}/
# until stopped (Ctrl-C). Installs whatever is missing first (scripts/setup.sh).
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh
# wasm-opt comes from npm's binaryen (node_modules/.bin), Trunk and
# wasm-bindgen from cargo.
export PATH="$PWD/node_modules/.bin:$HOME/.cargo/bin:$PATH"
PORT=${PORT:-8080}
echo "[serve] building and serving LISE on http://127.0.0.1:$PORT/"
exec trunk serve --release --no-autoreload --disable-address-lookup --address 127.0.0.1 --port "$PORT"
