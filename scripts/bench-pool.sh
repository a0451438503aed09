#!/usr/bin/env bash
# A 50-patch photo in headless Chromium, side by side in one run: the app's
# own estimate (its analysis worker, on one worker and with its helper
# workers: bench/pool_bench.mjs on the release build) against ONNX Runtime
# Web's network alone on 1 and 2 threads (bench/ort_web_bench.mjs, its
# "50 patches" case), at the demo model's shape (128², width 0.35: the
# bundled model) and the thesis's (299², width 1: untrained weights of that
# shape, examples/bench_model.rs). Writes the section "### All cores for a
# photo" of BENCHMARKS.md; raw results go to bench/out/pool/.
#
#   scripts/bench-pool.sh                  # builds the app (~12 min), then ~10 min
#   DIST=DIR scripts/bench-pool.sh         # an app built already (trunk build --release)
#   scripts/bench-pool.sh --no-report      # print, do not touch BENCHMARKS.md
set -euo pipefail
cd "$(dirname "$0")/.."
export PATH="$PWD/node_modules/.bin:$HOME/.cargo/bin:$PATH"

REPORT=1
[ "${1:-}" = --no-report ] && REPORT=0
OUT=bench/out/pool
mkdir -p "$OUT"
TARGET=${CARGO_TARGET_DIR:-target}
PY=bench/.venv-torch/bin/python
[ -x "$PY" ] || { echo "[bench] bench/.venv-torch is missing: run scripts/bench-net.sh once (it makes it)" >&2; exit 1; }
"$PY" -c "import onnx, onnxscript" 2>/dev/null || "$PY" -m pip install --quiet onnx onnxscript
[ -d node_modules/onnxruntime-web ] || npm ci --no-audit --no-fund
load() { cut -d' ' -f1-3 /proc/loadavg; }

if [ -z "${DIST:-}" ]; then
  DIST="$OUT/app"
  echo "[bench] building the app (trunk build --release)" >&2
  trunk build --release --dist "$DIST" > "$OUT/trunk.log" 2>&1 || { tail -n 30 "$OUT/trunk.log" >&2; exit 1; }
fi
echo "[bench] a model of the thesis's shape, and a 2400 × 1800 photo" >&2
cargo build --release --quiet --bin lise --example bench_model
"$TARGET/release/examples/bench_model" 1 299 850 "$OUT/untrained-w1-299.lise" >&2
rm -rf "$OUT/photo"
"$TARGET/release/lise" synth "$OUT/photo" --scenes 1 --images-per-scene 1 --size 2400x1800 --markers 0 \
  --px-per-mm 2:5 --seed 7 > /dev/null
PHOTO=$(find "$OUT/photo" -name '*.jpg' -o -name '*.png' | sort | head -1)
LOAD_BEFORE=$(load)

for shape in "0.35 128" "1 299"; do
  read -r width px <<< "$shape"
  onnx="bench/out/scale-net-w$width-$px.onnx"
  [ -f "$onnx" ] || "$PY" bench/export_onnx.py --width "$width" --input-px "$px" --out "$onnx" >&2
  echo "[bench] ONNX Runtime Web, width $width, $px px" >&2
  node bench/ort_web_bench.mjs --onnx "$onnx" --threads 1,2 --out "$OUT/ort-w$width-$px.json" > /dev/null
done
echo "[bench] the app's estimate on 1 and 2 workers" >&2
node bench/pool_bench.mjs --dist "$DIST" --photo "$PHOTO" --model static/models/demo.lise \
  --model "$OUT/untrained-w1-299.lise" --workers 1,2 --runs 10 --out "$OUT/lise.json" > /dev/null
LOAD_AFTER=$(load)

export OUT REPORT LOAD_BEFORE LOAD_AFTER
export COMMIT=$(git rev-parse --short HEAD)$([ -z "$(git status --porcelain -- src bench www)" ] || echo " (with uncommitted changes)")
export CHROMIUM=$(/usr/bin/chromium --version 2>/dev/null | head -1)
python3 bench/pool_report.py
