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
#              `lise calibrate --photos`, the output correction and the interval
#   tuned-10   fine-tuned on the first 10 marker photos and calibrated on them:
#              `lise train --init demo.lise --labels` (only with FINE_TUNE=1)
#
# Resumable: a model whose estimates are there is skipped.
#
#   WORK=/path/to/site-calibration FINE_TUNE=1 scripts/bench-site-calibration.sh
set -euo pipefail
cd "$(dirname "$0")/.."
REPO="$PWD"
WORK="${WORK:-$PWD/.cache/data/site-calibration}"
PROFILE="${PROFILE:-release}"
FINE_TUNE="${FINE_TUNE:-0}"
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
for texture in concrete asphalt masonry; do
  [ -f "$texture/markers/survey.json" ] ||
    "$LISE" synth "$texture/markers" "${SCENE[@]}" --texture "$texture" --scenes 20 --marker-mm 40 --seed 101 >/dev/null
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
      "$LISE" calibrate --model "$texture/$name.lise" --photos "$texture/photos-$n" "${MARKER[@]}" \
        > "$texture/$name.log" 2>&1 || { cat "$texture/$name.log"; exit 1; }
      echo "$texture $name: calibrated in $((SECONDS - t)) s" | tee -a results.txt
    fi
    score "$name" "$texture/$name.lise" "$texture" | tee -a results.txt
  done
  if [ "$FINE_TUNE" = 1 ]; then
    name=tuned-10
    if [ ! -s "$texture/$name.jsonl" ]; then
      [ -f "$texture/labels-10.csv" ] || "$LISE" label "$texture/photos-10" "${MARKER[@]}" --out "$texture/labels-10.csv"
      t=$SECONDS
      "$LISE" train --init "$DEMO" --labels "$texture/labels-10.csv" --out "$texture/$name" \
        > "$texture/$name.log" 2>&1 || { cat "$texture/$name.log"; exit 1; }
      echo "$texture $name: tuned and calibrated in $((SECONDS - t)) s" | tee -a results.txt
    fi
    score "$name" "$texture/$name/best.lise" "$texture" | tee -a results.txt
  fi
done
echo "== $((SECONDS - started)) s in this run"
