#!/usr/bin/env bash
# The real-texture benchmark as the method is used: one model per structure.
# Each of the 15 textures of scripts/bench-accuracy.sh is a structure; its
# marker photos (train half) are cut into patches of their own and the model
# trained on all textures (that script's run/best.lise) is fine-tuned on them
# (`lise train --init`), calibrated on the texture's validation photos, and
# scored on that texture's held-out marker-free photos (the unseen half).
# MODE=scratch trains each structure's network from random weights instead,
# on the same photos; MODE=quick does not train at all: a copy of the shared
# model is only calibrated on the structure's validation photos (its output
# scale and interval, `lise calibrate`), the quick correction.
#
# PHOTOS picks how many marker photos each structure has: 18 (default) are
# the benchmark's own (labels.csv); any other multiple of 3 makes and labels
# a new survey of the train halves with that many a texture (seed 11), whose
# scenes the shared model has never seen.
# Each structure's model is also scored on the texture's photos of new scenes
# of the half it trained on (seen-survey/), as the method's authors tested.
#
# INIT picks the model every structure starts from (and whose patch size it
# cuts at): the shared model trained by scripts/bench-accuracy.sh by default,
# or any model file, such as the bundled demo model (INIT=static/models/demo.lise,
# which makes run/best.lise unnecessary).
#
# MODE=average takes the models of earlier fine-tune runs with the seeds in
# SEEDS (default "1 2"; the same PHOTOS and INIT) and averages each
# structure's into one (`lise average`, a model soup, its batch norms'
# statistics measured on the first run's patches); it then calibrates and
# scores it as the others. FREEZE=N fine-tunes with the first N blocks left
# as they start (`lise train --freeze`).
#
# TRAIN_PER_BIN sets the training patches cut per scale bin (default 100, half
# as many for validation). ONLY="01 02 …" runs only the textures whose
# folder names start so (default: all 15, in order).
#
# Resumable per texture: a texture whose estimates are there is skipped.
#
#   WORK=/path/to/bench-real scripts/bench-per-structure.sh
#   ABLATE=1 MODE=fine-tune|scratch|quick|average SEEDS="1 2" FREEZE=0 FT_EPOCHS=12 FT_LR=1e-3 TRAIN_PER_BIN=100 SEED=1 INIT=model.lise scripts/bench-per-structure.sh
set -euo pipefail
cd "$(dirname "$0")/.."
REPO="$PWD"
WORK="${WORK:-$PWD/.cache/data/bench-real}"
FT_EPOCHS="${FT_EPOCHS:-12}"
FT_LR="${FT_LR:-1e-3}"
TRAIN_PER_BIN="${TRAIN_PER_BIN:-100}"
FREEZE="${FREEZE:-0}" # first blocks left as they start (lise train --freeze)
SEED="${SEED:-1}" # of training (epoch order, augmentation; and initialisation from scratch)
MODE="${MODE:-fine-tune}"
ONLY="${ONLY:-}"
PHOTOS="${PHOTOS:-18}"
SEEDS="${SEEDS:-1 2}"
INIT="${INIT:+$(realpath "$INIT")}"
# The folder of a run: its mode, photos a structure, seed(s) and start.
run_name() { # mode, seed(s)
  local suffix=""
  [ "$PHOTOS" = 18 ] || suffix+="-$PHOTOS"
  [ "$2" = 1 ] || suffix+="-seed${2// /-}"
  [ -z "$INIT" ] || suffix+="-from-$(basename "$INIT" .lise)"
  [ "$FREEZE" = 0 ] || suffix+="-freeze$FREEZE"
  [ "$TRAIN_PER_BIN" = 100 ] || suffix+="-p$TRAIN_PER_BIN"
  echo "per-structure-$1$suffix"
}
if [ "$MODE" = average ]; then NAME="${NAME:-$(run_name average "$SEEDS")}"; else NAME="${NAME:-$(run_name "$MODE" "$SEED")}"; fi
LISE="${CARGO_TARGET_DIR:-$PWD/target}/release/lise"
cargo build --release --bin lise
. scripts/real-benchmark.sh
cd "$WORK"
INIT="${INIT:-$PWD/run/best.lise}"
[ -f "$INIT" ] || { echo "bench-per-structure.sh: $INIT missing: run scripts/bench-accuracy.sh first, or name a model in INIT" >&2; exit 1; }

LABELS=labels.csv
if [ "$PHOTOS" != 18 ]; then
  (( PHOTOS % 3 == 0 && PHOTOS > 0 )) || { echo "bench-per-structure.sh: PHOTOS must be a multiple of 3, not $PHOTOS" >&2; exit 1; }
  [ -f "train-survey-$PHOTOS/survey.json" ] || "$LISE" synth "train-survey-$PHOTOS" "${photos[@]}" "${SCENE[@]}" \
    --texture-part train --scenes $((PHOTOS * 5)) --images-per-scene 3 "${MARKER[@]}" --seed 11
  LABELS="labels-$PHOTOS.csv"
  [ -f "$LABELS" ] || "$LISE" label "train-survey-$PHOTOS" "${MARKER[@]}" --out "$LABELS"
fi

OUT="$NAME"
mkdir -p "$OUT"
[ -f "$OUT/split.done" ] || {
  python3 "$REPO/bench/split_by_texture.py" labels "$LABELS" "$OUT"
  python3 "$REPO/bench/split_by_texture.py" photos test-survey "$OUT"
  python3 "$REPO/bench/split_by_texture.py" photos seen-survey "$OUT" --name seen-photos.txt
  touch "$OUT/split.done"
}

# The same field of view as the model it starts from.
# (the model file's metadata is JSON text among its bytes)
PATCH_PX=$(python3 -c 'import re, sys; print(float(re.search(rb"\"patch_px\":\s*([0-9.]+)", open(sys.argv[1], "rb").read())[1]))' "$INIT")
chosen() { # texture folder name: in ONLY, or ONLY empty
  [ -z "$ONLY" ] && return 0
  local t
  for t in $ONLY; do [[ "$1" == "$t"* ]] && return 0; done
  return 1
}
started=$SECONDS
for folder in "$OUT"/*/; do
  texture=$(basename "$folder")
  [ -f "$folder/labels.csv" ] && [ -f "$folder/photos.txt" ] || continue
  [ -s "$folder/estimates-seen.jsonl" ] && continue
  chosen "$texture" || continue
  echo "== $texture"
  if [ "$MODE" = average ] && [ ! -e "$folder/patches" ]; then
    first_run="$(run_name fine-tune "${SEEDS%% *}")/$texture"
    [ -f "$first_run/patches/manifest.json" ] || { echo "bench-per-structure.sh: $first_run has no patches: run MODE=fine-tune SEED=${SEEDS%% *} first" >&2; exit 1; }
    ln -s "$PWD/$first_run/patches" "$folder/patches"
  fi
  [ -f "$folder/patches/manifest.json" ] || "$LISE" patches --labels "$folder/labels.csv" --photos-from . \
    --out "$folder/patches" --patch-px "$PATCH_PX" --out-px 128 --train-per-bin "$TRAIN_PER_BIN" \
    --validation-per-bin $((TRAIN_PER_BIN / 2 > 0 ? TRAIN_PER_BIN / 2 : 1)) --test-per-photo 10
  texture_started=$SECONDS
  case "$MODE" in
    quick)
      mkdir -p "$folder/run"
      cp "$INIT" "$folder/run/best.lise"
      ;;
    average)
      mkdir -p "$folder/run"
      models=()
      for seed in $SEEDS; do models+=("$(run_name fine-tune "$seed")/$texture/run/best.lise"); done
      "$LISE" average "${models[@]}" --out "$folder/run/best.lise" --patches "$folder/patches"
      ;;
    fine-tune | scratch)
      if [ "$MODE" = scratch ]; then start=(--width 0.35); else start=(--init "$INIT"); fi
      if [ -f "$folder/run/run.json" ]; then
        [ -f "$folder/run/done" ] || "$LISE" train --resume --patches "$folder/patches" --out "$folder/run" --epochs "$FT_EPOCHS"
      else
        "$LISE" train "${start[@]}" --patches "$folder/patches" --out "$folder/run" --epochs "$FT_EPOCHS" --lr "$FT_LR" --seed "$SEED" --freeze "$FREEZE" \
          --trained-on "real-texture benchmark, structure $texture (train half)"
      fi
      touch "$folder/run/done"
      echo "$texture: trained in $((SECONDS - texture_started)) s"
      ;;
    *) echo "bench-per-structure.sh: MODE must be fine-tune, scratch, quick or average, not $MODE" >&2; exit 1 ;;
  esac
  "$LISE" calibrate --model "$folder/run/best.lise" --patches "$folder/patches"
  for part in "" -seen; do
    mapfile -t photos < "$folder/${part#-}${part:+-}photos.txt"
    "$LISE" estimate --json --model "$folder/run/best.lise" "${photos[@]}" > "$folder/estimates$part.jsonl.partial"
    mv "$folder/estimates$part.jsonl.partial" "$folder/estimates$part.jsonl"
  done
done
echo "== $NAME: $((SECONDS - started)) s in this run"
cat "$OUT"/*/estimates.jsonl > "$NAME.jsonl"
cat "$OUT"/*/estimates-seen.jsonl > "$NAME-seen.jsonl"
python3 "$REPO/bench/photo_accuracy.py" "$NAME.jsonl" --by-texture --by-scale
echo "== new scenes of the half each model trained on"
python3 "$REPO/bench/photo_accuracy.py" "$NAME-seen.jsonl" --by-texture --by-scale

# ABLATE=1: the same models' estimates of the unseen half aggregated by the
# trimmed mean instead of the median, and read with six views a patch (three
# sizes, the thesis's test-time zoom, each mirrored too).
[ "${ABLATE:-0}" = 1 ] || exit 0
echo "== the unseen half, trimmed mean of the patches"
python3 "$REPO/bench/photo_accuracy.py" "$NAME.jsonl" --field trimmed_mean | tail -n 1
for folder in "$OUT"/*/; do
  [ -f "$folder/photos.txt" ] && [ ! -s "$folder/estimates-views6.jsonl" ] || continue
  mapfile -t photos < "$folder/photos.txt"
  "$LISE" estimate --json --model "$folder/run/best.lise" --zooms 3 --zoom-span 1.25 --mirror true "${photos[@]}" \
    > "$folder/estimates-views6.jsonl.partial"
  mv "$folder/estimates-views6.jsonl.partial" "$folder/estimates-views6.jsonl"
done
cat "$OUT"/*/estimates-views6.jsonl > "$NAME-views6.jsonl"
echo "== the unseen half, six views a patch"
python3 "$REPO/bench/photo_accuracy.py" "$NAME-views6.jsonl" --by-texture
