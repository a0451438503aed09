#!/usr/bin/env bash
# Makes the bundled demo model, static/models/demo.lise, and its evaluation
# report (docs/demo-model/), from a synthetic survey: every texture family,
# a 5× range of scales (2–10 px/mm), the camera effects of `lise synth`.
#
# Resumable: rerun it after an interruption and training continues from its
# last checkpoint (the survey and patches are kept in $WORK).
#
#   WORK=/path/to/scratch scripts/make-demo-model.sh
set -euo pipefail
cd "$(dirname "$0")/.."
WORK="${WORK:-$PWD/.cache/demo}"
EPOCHS="${EPOCHS:-30}"
mkdir -p "$WORK"
cargo build --release --bin lise
LISE="$PWD/target/release/lise"
[ -n "${CARGO_TARGET_DIR:-}" ] && LISE="$CARGO_TARGET_DIR/release/lise"

if [ ! -f "$WORK/survey/survey.json" ]; then
  "$LISE" synth "$WORK/survey" --seed 2026 --scenes 60 --images-per-scene 6 --size 2000x1500 \
    --px-per-mm 2:10 --marker-mm 50 --texture mixed
fi
if [ ! -f "$WORK/labels.csv" ]; then
  "$LISE" label "$WORK/survey" --marker-mm 50 -d ARUCO_ORIGINAL --out "$WORK/labels.csv"
fi
if [ ! -f "$WORK/patches/manifest.json" ]; then
  "$LISE" patches --labels "$WORK/labels.csv" --out "$WORK/patches" --out-px 128 \
    --train-per-bin 300 --validation-per-bin 60 --test-per-photo 50
fi

TRAIN=(--patches "$WORK/patches" --out "$WORK/run" --epochs "$EPOCHS")
if [ -f "$WORK/run/run.json" ]; then
  "$LISE" train --resume "${TRAIN[@]}"
else
  "$LISE" train "${TRAIN[@]}" --width 0.35 --lr 0.01 --lr-decay 0.001 --half \
    --trained-on "synthetic concrete, asphalt and masonry (lise synth, seed 2026), 2-10 px/mm"
fi

"$LISE" evaluate --model "$WORK/run/best.lise" --patches "$WORK/patches" --out docs/demo-model --record
mkdir -p static/models
cp "$WORK/run/best.lise" static/models/demo.lise
cp "$WORK/run/metrics.csv" docs/demo-model/metrics.csv
ls -l static/models/demo.lise
