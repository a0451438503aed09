#!/usr/bin/env bash
# Makes the bundled demo model, static/models/demo.lise, and its evaluation
# report (docs/demo-model/), from a synthetic survey of three structures (one
# concrete, one asphalt, one masonry, each with one mix that its 20 scenes
# share, as an engineer's survey of a structure has), a 5× range of scales
# (2–10 px/mm), the camera effects of `lise synth`.
#
# Three stages: a run from random weights on patches labelled with their
# photo's scale (the method's labels; this is how the model was first
# trained), then a fine-tuning run from its best epoch on the same patches
# labelled with the surface's scale where each lies (see `lise patches
# --help`), then a last one from that run's best epoch at a lower learning
# rate, whose best epoch ships, calibrated on the validation patches.
#
# Resumable: rerun it after an interruption and training continues from its
# last checkpoint (the survey and patches are kept in $WORK).
#
#   WORK=/path/to/scratch scripts/make-demo-model.sh
set -euo pipefail
cd "$(dirname "$0")/.."
REPO="$PWD"
WORK="${WORK:-$PWD/.cache/data/demo2}"
EPOCHS="${EPOCHS:-45}"
FINE_EPOCHS="${FINE_EPOCHS:-15}"
LOW_LR_EPOCHS="${LOW_LR_EPOCHS:-24}"
TRAINED_ON="three synthetic structures: concrete, asphalt and masonry, one mix each (lise synth --structures 3, seed 2027), 2-10 px/mm"
mkdir -p "$WORK"
cargo build --release --bin lise
LISE="${CARGO_TARGET_DIR:-$PWD/target}/release/lise"
cd "$WORK"

if [ ! -f survey/survey.json ]; then
  "$LISE" synth survey --seed 2027 --scenes 60 --images-per-scene 6 --size 2000x1500 \
    --px-per-mm 2:10 --marker-mm 50 --texture mixed --structures 3
fi
if [ ! -f labels.csv ]; then
  "$LISE" label survey --marker-mm 50 -d ARUCO_ORIGINAL --out labels.csv
fi
PATCHES=(--labels labels.csv --out-px 128 --train-per-bin 400 --validation-per-bin 100 --test-per-photo 50)
if [ ! -f patches/manifest.json ]; then
  "$LISE" patches "${PATCHES[@]}" --out patches --photo-labels
fi
if [ ! -f patches-local/manifest.json ]; then
  "$LISE" patches "${PATCHES[@]}" --out patches-local
fi

# Stage 1: from random weights, photo labels.
TRAIN=(--patches patches --out run --epochs "$EPOCHS")
if [ -f run/run.json ]; then
  "$LISE" train --resume "${TRAIN[@]}"
else
  "$LISE" train "${TRAIN[@]}" --width 0.35 --lr 1e-3 --lr-decay 2e-4 --half --trained-on "$TRAINED_ON"
fi

# Stage 2: fine-tuned from stage 1's best epoch, local labels.
FINE=(--patches patches-local --out run-local --epochs "$FINE_EPOCHS")
if [ -f run-local/run.json ]; then
  "$LISE" train --resume "${FINE[@]}"
else
  "$LISE" train "${FINE[@]}" --init run/best.lise --lr 5e-4 --lr-decay 2e-4 --half \
    --trained-on "$TRAINED_ON; patches labelled at their local scale"
fi

# Stage 3: from stage 2's best epoch at a fifth of its learning rate.
LOW=(--patches patches-local --out run-local2 --epochs "$LOW_LR_EPOCHS")
if [ -f run-local2/run.json ]; then
  "$LISE" train --resume "${LOW[@]}"
else
  "$LISE" train "${LOW[@]}" --init run-local/best.lise --lr 1e-4 --lr-decay 2e-4 --half \
    --trained-on "$TRAINED_ON; patches labelled at their local scale"
fi

"$LISE" calibrate --model run-local2/best.lise --patches patches-local
"$LISE" evaluate --model run-local2/best.lise --patches patches-local --out "$REPO/docs/demo-model" --record
mkdir -p "$REPO/static/models"
cp run-local2/best.lise "$REPO/static/models/demo.lise"
cp run/metrics.csv "$REPO/docs/demo-model/metrics-stage1.csv"
cp run-local/metrics.csv "$REPO/docs/demo-model/metrics-stage2.csv"
cp run-local2/metrics.csv "$REPO/docs/demo-model/metrics.csv"
ls -l "$REPO/static/models/demo.lise"
