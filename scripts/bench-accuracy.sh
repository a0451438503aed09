#!/usr/bin/env bash
# The real-texture benchmark: marker photos of 15 photographed surfaces
# (scripts/real-textures.sh) rendered under the synthetic camera at
# 0.5–2.5 px/mm with a 94 mm 5X5_100 marker, labelled, cut into 128 px
# patches and trained on with the default recipe; then marker-free photos of
# the other half of every texture photo, never seen in training, estimated
# and scored against their exact truth (bench/photo_accuracy.py), per
# texture and per band of scale, with the interval's coverage. Then as many
# marker-free photos of new scenes of the half it trained on: the gap
# between the two is what the unseen half costs, the rest is the model's.
#
# Resumable: every stage is skipped when its output is there, and training
# resumes from its last checkpoint.
#
#   WORK=/path/to/scratch EPOCHS=32 scripts/bench-accuracy.sh
#
# NO_ZOOM=1 cuts the training patches without the zoom augmentation (an
# ablation: give it a WORK of its own, where the surveys and labels of
# another may be linked to save their time).
#
# With ABLATE=1 it then estimates the test photos again under other
# settings of the estimator (views per patch, patches per photo) and scores
# each (median and trimmed mean), for docs/accuracy.md.
set -euo pipefail
cd "$(dirname "$0")/.."
REPO="$PWD"
WORK="${WORK:-$PWD/.cache/data/bench-real}"
EPOCHS="${EPOCHS:-32}"
cargo build --release --bin lise
LISE="${CARGO_TARGET_DIR:-$PWD/target}/release/lise"
. scripts/real-benchmark.sh
mkdir -p "$WORK"
cd "$WORK"

[ -f train-survey/survey.json ] || "$LISE" synth train-survey "${photos[@]}" "${SCENE[@]}" --texture-part train \
  --scenes 90 --images-per-scene 3 "${MARKER[@]}" --seed 1
[ -f test-survey/survey.json ] || "$LISE" synth test-survey "${photos[@]}" "${SCENE[@]}" --texture-part test \
  --structure-seed 1 --scenes 45 --images-per-scene 3 --markers 0 --seed 2
[ -f seen-survey/survey.json ] || "$LISE" synth seen-survey "${photos[@]}" "${SCENE[@]}" --texture-part train \
  --structure-seed 1 --scenes 45 --images-per-scene 3 --markers 0 --seed 3
[ -f labels.csv ] || "$LISE" label train-survey "${MARKER[@]}" --out labels.csv
ZOOM_FLAGS=()
# Without zoom the method's rule would give larger patches (it leaves room
# for the largest zoom): keep the side the zoomed run's rule gave, so that
# only the augmentation differs.
[ "${NO_ZOOM:-0}" = 1 ] && ZOOM_FLAGS=(--no-zoom --patch-px 299)
[ -f patches/manifest.json ] || "$LISE" patches --labels labels.csv --out patches --out-px 128 \
  --train-per-bin 600 --validation-per-bin 150 --test-per-photo 10 "${ZOOM_FLAGS[@]}"

TRAINED_ON="real-texture benchmark: 15 photographed surfaces (bench/real-textures.tsv), train halves, 0.5-2.5 px/mm"
if [ -f run/run.json ]; then
  [ -f run/done ] || "$LISE" train --resume --patches patches --out run --epochs "$EPOCHS"
else
  "$LISE" train --patches patches --out run --epochs "$EPOCHS" --width 0.35 --trained-on "$TRAINED_ON"
fi
touch run/done
[ -f run/calibrated ] || { "$LISE" calibrate --model run/best.lise --patches patches && touch run/calibrated; }
"$LISE" estimate --json --model run/best.lise test-survey/*/*.jpg > estimates.jsonl
python3 "$REPO/bench/photo_accuracy.py" estimates.jsonl --by-texture --by-scale
echo "== new scenes of the half the model trained on"
"$LISE" estimate --json --model run/best.lise seen-survey/*/*.jpg > estimates-seen.jsonl
python3 "$REPO/bench/photo_accuracy.py" estimates-seen.jsonl --by-texture --by-scale

[ "${ABLATE:-0}" = 1 ] || exit 0
score() { # name, estimate flags...
  local name=$1
  shift
  local started=$SECONDS
  "$LISE" estimate --json --model run/best.lise "$@" test-survey/*/*.jpg > "ablate-$name.jsonl"
  echo "== $name ($*): $((SECONDS - started)) s for 135 photos"
  python3 "$REPO/bench/photo_accuracy.py" "ablate-$name.jsonl" | tail -n 1
  python3 "$REPO/bench/photo_accuracy.py" "ablate-$name.jsonl" --field trimmed_mean | tail -n 1 | sed 's/^all /trimmed/'
}
score single --zooms 1 --mirror false
score mirror --zooms 1 --mirror true
score zoom3 --zooms 3 --zoom-span 1.25 --mirror false
score zoom3-mirror --zooms 3 --zoom-span 1.25 --mirror true
score zoom5 --zooms 5 --zoom-span 1.4 --mirror false
for n in 25 100 200; do score "patches$n" --patches "$n"; done
