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
REPO="$PWD"
WORK="${WORK:-$PWD/.cache/data/demo}"
EPOCHS="${EPOCHS:-40}"
mkdir -p "$WORK"
cargo build --release --bin lise
LISE="${CARGO_TARGET_DIR:-$PWD/target}/release/lise"
cd "$WORK"

if [ ! -f survey/survey.json ]; then
  "$LISE" synth survey --seed 2026 --scenes 60 --images-per-scene 6 --size 2000x1500 \
    --px-per-mm 2:10 --marker-mm 50 --texture mixed
fi
if [ ! -f labels.csv ]; then
  "$LISE" label survey --marker-mm 50 -d ARUCO_ORIGINAL --out labels.csv
fi
if [ ! -f patches/manifest.json ]; then
  "$LISE" patches --labels labels.csv --out patches --out-px 128 \
    --train-per-bin 300 --validation-per-bin 60 --test-per-photo 50
fi

TRAIN=(--patches patches --out run --epochs "$EPOCHS")
if [ -f run/run.json ]; then
  "$LISE" train --resume "${TRAIN[@]}"
else
  "$LISE" train "${TRAIN[@]}" --width 0.35 --lr 3e-4 --lr-decay 1e-4 --half \
    --trained-on "synthetic concrete, asphalt and masonry (lise synth, seed 2026), 2-10 px/mm"
fi

"$LISE" evaluate --model run/best.lise --patches patches --out "$REPO/docs/demo-model" --record
mkdir -p "$REPO/static/models"
cp run/best.lise "$REPO/static/models/demo.lise"
cp run/metrics.csv "$REPO/docs/demo-model/metrics.csv"
ls -l "$REPO/static/models/demo.lise"
