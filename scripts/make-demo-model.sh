#!/usr/bin/env bash
# Makes the bundled demo model, static/models/demo.lise, and its evaluation
# report (docs/demo-model/), with the default recipe of `lise train`, from two
# marker surveys labelled by `lise label`:
#
# - the real-texture benchmark's training survey (scripts/real-benchmark.sh:
#   15 photographed surfaces, the train half of each photo, 0.5–2.5 px/mm,
#   the highest scale their photos' resolution allows);
# - a synthetic survey in which every scene has a mix of its own (concrete,
#   asphalt and masonry in turn, `--structures 0`), over 0.5–10 px/mm.
#
# So the model has seen many surfaces over a 20× range of distances, not one
# structure: its first estimate on a user's photo is meant to be in the right
# region, and a model per structure (README, "One model per structure") is
# what makes it accurate. The photos it is scored on (docs/demo-model) are
# the benchmark's marker-free photos of the other half of every texture, and
# synthetic photos of mixes it never saw.
#
# Resumable: rerun it after an interruption; every stage whose output is
# there is skipped, and training continues from its last checkpoint.
#
#   WORK=/path/to/scratch OLD_MODEL=/path/to/previous/demo.lise scripts/make-demo-model.sh
set -euo pipefail
cd "$(dirname "$0")/.."
REPO="$PWD"
WORK="${WORK:-$PWD/.cache/data/demo3}"
EPOCHS="${EPOCHS:-32}"
cargo build --release --bin lise
LISE="${CARGO_TARGET_DIR:-$PWD/target}/release/lise"
. scripts/real-benchmark.sh
mkdir -p "$WORK"
cd "$WORK"

TRAINED_ON="the real-texture benchmark's train halves (15 photographed surfaces, bench/real-textures.tsv, 0.5-2.5 px/mm) and synthetic concrete, asphalt and masonry with a mix per scene (lise synth --structures 0, seeds 2028 and 2029, 0.5-10 px/mm)"
# The same survey as scripts/bench-accuracy.sh's train-survey (same seed).
[ -f train-survey/survey.json ] || "$LISE" synth train-survey "${photos[@]}" "${SCENE[@]}" --texture-part train \
  --scenes 90 --images-per-scene 3 "${MARKER[@]}" --seed 1
# Synthetic surfaces far and near: a marker small enough in the near photos
# to leave room beside it for patches of the same side as in the far ones.
[ -f synth-far/survey.json ] || "$LISE" synth synth-far --texture mixed --structures 0 --seed 2028 \
  --scenes 72 --images-per-scene 3 --size 2000x1500 --px-per-mm 0.5:3 "${MARKER[@]}"
NEAR_MARKER=(--marker-mm 40 --dictionary 5X5_100)
[ -f synth-near/survey.json ] || "$LISE" synth synth-near --texture mixed --structures 0 --seed 2029 \
  --scenes 80 --images-per-scene 3 --size 2000x1500 --px-per-mm 3:10 "${NEAR_MARKER[@]}"
[ -f labels-real.csv ] || "$LISE" label train-survey "${MARKER[@]}" --out labels-real.csv
[ -f labels-far.csv ] || "$LISE" label synth-far "${MARKER[@]}" --out labels-far.csv
[ -f labels-near.csv ] || "$LISE" label synth-near "${NEAR_MARKER[@]}" --out labels-near.csv
[ -f labels.csv ] || { cat labels-real.csv && tail -n +2 labels-far.csv && tail -n +2 labels-near.csv; } > labels.csv
# About the side of the real-texture benchmark's patches (299 px, the largest
# beside its marker by the method's rule), for every photo.
[ -f patches/manifest.json ] || "$LISE" patches --labels labels.csv --out patches --patch-px 300 --out-px 128 \
  --train-per-bin 600 --validation-per-bin 150 --test-per-photo 10

if [ -f run/run.json ]; then
  [ -f run/done ] || "$LISE" train --resume --patches patches --out run --epochs "$EPOCHS"
else
  "$LISE" train --patches patches --out run --epochs "$EPOCHS" --width 0.35 --half --trained-on "$TRAINED_ON"
fi
touch run/done
[ -f run/calibrated ] || { "$LISE" calibrate --model run/best.lise --patches patches && touch run/calibrated; }
"$LISE" evaluate --model run/best.lise --patches patches --out "$REPO/docs/demo-model" --record
mkdir -p "$REPO/static/models"
cp run/best.lise "$REPO/static/models/demo.lise"
cp run/metrics.csv "$REPO/docs/demo-model/metrics.csv"
rm -f "$REPO/docs/demo-model/metrics-stage1.csv" "$REPO/docs/demo-model/metrics-stage2.csv"

# Scored per photo on surfaces it never saw, beside the model it replaces
# (OLD_MODEL, when given): the benchmark's marker-free photos of the other
# half of every texture (scripts/bench-accuracy.sh's test-survey), new
# synthetic mixes over its whole range, and the three structures of the
# previous demo model (its test, tests/native/demo_model.rs).
[ -f real-test/survey.json ] || "$LISE" synth real-test "${photos[@]}" "${SCENE[@]}" --texture-part test \
  --structure-seed 1 --scenes 45 --images-per-scene 3 --markers 0 --seed 2
[ -f synth-test/survey.json ] || "$LISE" synth synth-test --texture mixed --structures 0 --seed 4040 \
  --scenes 60 --images-per-scene 1 --size 2000x1500 --px-per-mm 0.5:10 --markers 0
[ -f structures-2027/survey.json ] || "$LISE" synth structures-2027 --texture mixed --structures 3 \
  --structure-seed 2027 --seed 777 --scenes 20 --images-per-scene 3 --size 2000x1500 --px-per-mm 2:10 --markers 0
score() { # model, label
  for set in real-test synth-test structures-2027; do
    "$LISE" estimate --json --model "$1" "$set"/*/*.jpg > "estimates-$2-$set.jsonl"
    echo "== $2 on $set"
    python3 "$REPO/bench/photo_accuracy.py" "estimates-$2-$set.jsonl" --by-texture --by-scale
  done
}
{
  score run/best.lise new
  [ -z "${OLD_MODEL:-}" ] || score "$OLD_MODEL" old
} > "$REPO/docs/demo-model/photo-accuracy.txt"
ls -l "$REPO/static/models/demo.lise"
