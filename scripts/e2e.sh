#!/usr/bin/env bash
# End-to-end tests of the web app in headless Chromium: builds the app as it
# is served (trunk build --release), makes synthetic photos with exact ground
# truth (lise synth), serves the build on 127.0.0.1 (a free port) and drives
# the browser through it (tests/e2e/run.mjs). Closes with "N passed, N failed"
# and exits non-zero on any failure.
#
#   LISE_SKIP_SETUP=1   skip scripts/setup.sh (when the caller ran it already)
#   E2E_SCREENSHOTS=DIR also save phone and desktop screenshots there
#   E2E_ONLY=REGEX      run just the tests whose names match
set -uo pipefail
cd "$(dirname "$0")/.."

fail() {
  echo "[e2e] $*" >&2
  echo "0 passed, 1 failed"
  exit 1
}

if [ "${LISE_SKIP_SETUP:-0}" != 1 ]; then
  scripts/setup.sh || fail "setup failed"
fi
export PATH="$PWD/node_modules/.bin:$HOME/.cargo/bin:$PATH"
TARGET=${CARGO_TARGET_DIR:-target}
OUT="$TARGET/e2e"
mkdir -p "$OUT"

echo "[e2e] building the web app (release)"
trunk build --release --dist "$OUT/dist" >"$OUT/trunk.log" 2>&1 || { tail -n 40 "$OUT/trunk.log" >&2; fail "trunk build failed (log: $OUT/trunk.log)"; }

echo "[e2e] building lise and making synthetic photos"
# The dev build, which `cargo test` has made already: it only renders photos.
cargo build --bin lise >"$OUT/cargo.log" 2>&1 || { tail -n 40 "$OUT/cargo.log" >&2; fail "cargo build failed"; }
LISE="$TARGET/debug/lise"
FIX="$OUT/fixtures"
rm -rf "$FIX"
# Photos of the demo model's structures (scripts/make-demo-model.sh) at new locations.
synth() {
  "$LISE" synth "$FIX/$1" --scenes 1 --images-per-scene 1 --structures 3 --structure-seed 2027 "${@:2}" >/dev/null ||
    fail "lise synth $1 failed"
}
synth marker --size 1600x1200 --px-per-mm 2:5 --tilt-deg 0:15 --seed 11
synth blank --size 1200x900 --px-per-mm 2:5 --markers 0 --seed 12
synth big --size 5472x3648 --px-per-mm 3:8 --tilt-deg 0:15 --seed 13
# A structure the demo model was not made for (docs/site-calibration.md): three photos with a
# 40 mm marker to calibrate on, one without to measure, and ten more with it to evaluate on.
site() {
  "$LISE" synth "$FIX/$1" --structures 1 --structure-seed 9137 --texture asphalt --images-per-scene 1 \
    --size 1200x900 --px-per-mm 3:6 --marker-mm 40 "${@:2}" >/dev/null || fail "lise synth $1 failed"
}
site site --scenes 3 --seed 31
site site-blank --scenes 1 --markers 0 --seed 32
# Other marker photos of it, for `lise evaluate` of the model tuned on the three.
site site-check --scenes 10 --seed 33

echo "[e2e] running the browser tests"
args=(--dist "$OUT/dist" --fixtures "$FIX" --lise "$LISE" --report "$OUT/report.json")
[ -n "${E2E_SCREENSHOTS:-}" ] && args+=(--screenshots "$E2E_SCREENSHOTS")
[ -n "${E2E_ONLY:-}" ] && args+=(--only "$E2E_ONLY")
node tests/e2e/run.mjs "${args[@]}" &
pid=$!
# The test server runs inside that node process: stopping it stops the server.
trap 'kill "$pid" 2>/dev/null' EXIT INT TERM
wait "$pid"
status=$?
trap - EXIT INT TERM
exit "$status"
