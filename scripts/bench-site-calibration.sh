#!/usr/bin/env bash
# Calibrating at the site, measured (docs/site-calibration.md). For each of
# concrete, asphalt and masonry: one `lise synth` structure the demo model
# has never seen (structure seed 9137, new mixes), 20 marker photos of it
# (40 mm marker, 2–10 px/mm, tilts as `lise synth` draws them) and 50
# marker-free photos of other places on it. Each model is scored by `lise
# estimate --json` on the 50 marker-free photos (bench/photo_accuracy.py):
#
#   demo       the bundled model as it ships
#   quick-N    a copy calibrated on the first N marker photos (N = 3, 5, 10, 20):
#              `lise calibrate --photos --force`, the output correction and the
#              interval, written whether or not it beat the model on the photos
#              left out in turn (its log says which)
#   head-N     a copy whose last layer is tuned on the first N marker photos
#              (`lise calibrate --photos --tune --force`, as the app tunes it;
#              its log says whether the check earned it its use)
#   tuned-N    fine-tuned on the first N marker photos and calibrated on them:
#              `lise train --init demo.lise --labels` (only with FINE_TUNE=1;
#              N = each of TUNE_PHOTOS, default 10; the marker survey grows to
#              the largest N, its first 20 scenes unchanged); TUNE_ARGS adds
#              `lise train` options, and TUNE_TAG (needed with them) names
#              those runs tuned-N-TAG
#
# TEXTURES picks the structures (default: concrete asphalt masonry).
#
# Resumable: a model whose estimates are there is skipped.
#
#   WORK=/path/to/site-calibration FINE_TUNE=1 TUNE_PHOTOS="10 100" scripts/bench-site-calibration.sh
set -euo pipefail
cd "$(dirname "$0")/.."
REPO="$PWD"
WORK="${WORK:-$PWD/.cache/data/site-calibration}"
PROFILE="${PROFILE:-release}"
FINE_TUNE="${FINE_TUNE:-0}"
TUNE_PHOTOS="${TUNE_PHOTOS:-10}"
read -r -a TUNE_ARGS <<< "${TUNE_ARGS:-}"
TUNE_TAG="${TUNE_TAG:-}"
if (( ${#TUNE_ARGS[@]} )) && [ -z "$TUNE_TAG" ]; then
  echo "TUNE_ARGS needs a TUNE_TAG to name its runs" >&2
  exit 2
fi
TEXTURES="${TEXTURES:-concrete asphalt masonry}"
MARKER_SCENES=20
if [ "$FINE_TUNE" = 1 ]; then
  for n in $TUNE_PHOTOS; do (( n > MARKER_SCENES )) && MARKER_SCENES=$n; done
fi
dir=$([ "$PROFILE" = dev ] && echo debug || echo "$PROFILE")
LISE="${CARGO_TARGET_DIR:-$PWD/target}/$dir/lise"
cargo build --profile "$PROFILE" --bin lise
DEMO="$REPO/static/models/demo.lise"
MARKER=(--marker-mm 40 -d ARUCO_ORIGINAL)
SCENE=(--structures 1 --structure-seed 9137 --images-per-scene 1 --size 2000x1500 --px-per-mm 2:10)
mkdir -p "$WORK"
cd "$WORK"

score() { # <name> <model> <texture>
  local out="$3/$1.jsonl"
  [ -s "$out" ] || {
    "$LISE" estimate --json --model "$2" "$3"/test/*/*.jpg > "$out.partial"
    mv "$out.partial" "$out"
  }
  printf '%s %s ' "$3" "$1"
  python3 "$REPO/bench/photo_accuracy.py" "$out" --json
}

started=$SECONDS
for texture in $TEXTURES; do
  # Scenes are drawn from (seed, index): a larger survey starts with the smaller one's scenes.
  if [ ! -f "$texture/markers/survey.json" ] ||
    (( $(find "$texture/markers" -mindepth 1 -maxdepth 1 -type d | wc -l) < MARKER_SCENES )); then
    rm -rf "$texture/markers"
    "$LISE" synth "$texture/markers" "${SCENE[@]}" --texture "$texture" --scenes "$MARKER_SCENES" --marker-mm 40 --seed 101 >/dev/null
  fi
  [ -f "$texture/test/survey.json" ] ||
    "$LISE" synth "$texture/test" "${SCENE[@]}" --texture "$texture" --scenes 50 --markers 0 --seed 202 >/dev/null
  score demo "$DEMO" "$texture" | tee -a results.txt
  mapfile -t scenes < <(find "$texture/markers" -mindepth 1 -maxdepth 1 -type d | sort)
  for n in 3 5 10 20; do
    name="quick-$n"
    if [ ! -s "$texture/$name.jsonl" ]; then
      rm -rf "$texture/photos-$n"
      mkdir -p "$texture/photos-$n"
      for s in "${scenes[@]:0:n}"; do ln -s "$PWD/$s" "$texture/photos-$n/"; done
      cp "$DEMO" "$texture/$name.lise"
      t=$SECONDS
      "$LISE" calibrate --model "$texture/$name.lise" --photos "$texture/photos-$n" "${MARKER[@]}" --force \
        > "$texture/$name.log" 2>&1 || { cat "$texture/$name.log"; exit 1; }
      echo "$texture $name: calibrated in $((SECONDS - t)) s" | tee -a results.txt
    fi
    score "$name" "$texture/$name.lise" "$texture" | tee -a results.txt
  done
  for n in 3 5 10 20; do
    name="head-$n"
    if [ ! -s "$texture/$name.jsonl" ]; then
      cp "$DEMO" "$texture/$name.lise"
      t=$SECONDS
      "$LISE" calibrate --model "$texture/$name.lise" --photos "$texture/photos-$n" "${MARKER[@]}" --tune --force \
        > "$texture/$name.log" 2>&1 || { cat "$texture/$name.log"; exit 1; }
      echo "$texture $name: last layer tuned in $((SECONDS - t)) s" | tee -a results.txt
    fi
    score "$name" "$texture/$name.lise" "$texture" | tee -a results.txt
  done
  [ "$FINE_TUNE" = 1 ] || continue
  for n in $TUNE_PHOTOS; do
    name="tuned-$n${TUNE_TAG:+-$TUNE_TAG}"
    if [ ! -s "$texture/$name.jsonl" ]; then
      if [ ! -d "$texture/photos-$n" ]; then
        mkdir -p "$texture/photos-$n"
        for s in "${scenes[@]:0:n}"; do ln -s "$PWD/$s" "$texture/photos-$n/"; done
      fi
      [ -f "$texture/labels-$n.csv" ] || "$LISE" label "$texture/photos-$n" "${MARKER[@]}" --out "$texture/labels-$n.csv"
      t=$SECONDS
      [ -f "$texture/$name/run.json" ] && start=(--resume) || start=(--init "$DEMO")
      "$LISE" train "${start[@]}" ${TUNE_ARGS[@]+"${TUNE_ARGS[@]}"} --labels "$texture/labels-$n.csv" --out "$texture/$name" \
        > "$texture/$name.log" 2>&1 || { cat "$texture/$name.log"; exit 1; }
      echo "$texture $name: tuned and calibrated in $((SECONDS - t)) s" | tee -a results.txt
    fi
    score "$name" "$texture/$name/best.lise" "$texture" | tee -a results.txt
  done
done
echo "== $((SECONDS - started)) s in this run"
