#!/usr/bin/env bash
# The scale network in the browser, in one run on this machine and the same
# headless Chromium: Burn on the CPU in wasm and Burn on WebGPU
# (benches/wasm_bench.rs, run by wasm-bindgen-test), against ONNX Runtime Web's
# wasm backend with SIMD on one and two threads (bench/ort_web_bench.mjs, on
# ONNX files bench/export_onnx.py makes from the same architecture in
# PyTorch: nothing is downloaded), plus native `lise estimate` on a photo.
# Writes the section "## Estimator in the browser" of BENCHMARKS.md (other
# sections are kept); raw results go to bench/out/browser/.
#
#   scripts/bench-browser.sh             # ~10 min on 2 cores after the builds
#   scripts/bench-browser.sh --no-report # print, do not touch BENCHMARKS.md
#
# Shapes: the demo model's (width 0.35, 128 px input from 310 px patches) and
# the thesis's (width 1, 299 px from 850 px). Headless Chromium's WebGPU here
# is SwiftShader, a CPU emulation: its figures are a lower bound for a GPU.
set -euo pipefail
cd "$(dirname "$0")/.."
export PATH="$PWD/node_modules/.bin:$HOME/.cargo/bin:$PATH"

REPORT=1
[ "${1:-}" = --no-report ] && REPORT=0
OUT=bench/out/browser
mkdir -p "$OUT"
PY=bench/.venv-torch/bin/python
[ -x "$PY" ] || { echo "[bench] bench/.venv-torch is missing: run scripts/bench-net.sh once (it makes it)" >&2; exit 1; }
"$PY" -c "import onnx, onnxscript" 2>/dev/null || "$PY" -m pip install --quiet onnx onnxscript
[ -d node_modules/onnxruntime-web ] || npm ci --no-audit --no-fund
load() { cut -d' ' -f1-3 /proc/loadavg; }

echo "[bench] building (wasm test build and lise, both release)" >&2
cargo build --release --quiet --bin lise
CHROMEDRIVER=/usr/bin/chromedriver cargo test --release --quiet --target wasm32-unknown-unknown --bench wasm_bench --no-run
LOAD_BEFORE=$(load)

SHAPES=("0.35 128" "1 299")
for shape in "${SHAPES[@]}"; do
  read -r width px <<< "$shape"
  onnx="bench/out/scale-net-w$width-$px.onnx"
  [ -f "$onnx" ] || "$PY" bench/export_onnx.py --width "$width" --input-px "$px" --out "$onnx" >&2
  echo "[bench] ONNX Runtime Web, width $width, $px px" >&2
  node bench/ort_web_bench.mjs --onnx "$onnx" --threads 1,2 --out "$OUT/ort-w$width-$px.json" > /dev/null
done

echo "[bench] Burn in wasm (CPU, then WebGPU)" >&2
CHROMEDRIVER=/usr/bin/chromedriver WASM_BINDGEN_TEST_TIMEOUT=1200 \
  cargo test --release --target wasm32-unknown-unknown --bench wasm_bench -- --nocapture 2>&1 | tee "$OUT/burn.log" >&2

echo "[bench] native lise estimate" >&2
# The whole command on the committed fixture photo (960x720): start-up, model
# load, decode, marker search and the 50-patch estimate; median of 5.
: > "$OUT/native.txt"
for _ in 1 2 3 4 5; do
  t0=$(date +%s%N)
  "${CARGO_TARGET_DIR:-target}/release/lise" estimate --json --model static/models/demo.lise tests/fixtures/estimate/photo.png > /dev/null
  echo $(( ($(date +%s%N) - t0) / 1000000 )) >> "$OUT/native.txt"
done
LOAD_AFTER=$(load)

export OUT REPORT LOAD_BEFORE LOAD_AFTER
export COMMIT=$(git rev-parse --short HEAD)$([ -z "$(git status --porcelain -- src benches/wasm_bench.rs bench)" ] || echo " (with uncommitted changes)")
export CHROMIUM=$(/usr/bin/chromium --version 2>/dev/null | head -1)
python3 bench/browser_report.py
