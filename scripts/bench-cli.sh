#!/usr/bin/env bash
# `lise estimate` over a folder of photos: one at a time (read, decode,
# markers, then the network, photo after photo) against pipelined (the next
# photo read, decoded and searched while the network runs on this one), side
# by side in one run on the same photos, with the bundled demo model. The
# two must print the very same estimates. Prints a Markdown table for
# BENCHMARKS.md.
#
#   PHOTOS=100 SIZE=4000x3000 WORK=/path/to/scratch scripts/bench-cli.sh
set -euo pipefail
cd "$(dirname "$0")/.."
REPO="$PWD"
PHOTOS="${PHOTOS:-100}"
SIZE="${SIZE:-4000x3000}"
WORK="${WORK:-$PWD/.cache/data/bench-cli}"
cargo build --release --bin lise
LISE="${CARGO_TARGET_DIR:-$PWD/target}/release/lise"
MODEL="$REPO/static/models/demo.lise"
mkdir -p "$WORK"
cd "$WORK"
survey="photos-$PHOTOS-$SIZE"
[ -f "$survey/survey.json" ] || "$LISE" synth "$survey" --scenes "$PHOTOS" --images-per-scene 1 --size "$SIZE" \
  --px-per-mm 2:10 --marker-mm 50 --seed 5 > /dev/null
mapfile -t photos < <(ls "$survey"/*/*.jpg)
[ "${#photos[@]}" = "$PHOTOS" ] || { echo "bench-cli.sh: expected $PHOTOS photos in $survey" >&2; exit 1; }

run() { # name, flags...
  local name=$1 started
  shift
  started=$(date +%s.%N)
  "$LISE" estimate --json --model "$MODEL" "$@" "${photos[@]}" > "$name.jsonl"
  echo "$(date +%s.%N) - $started" | bc
}
one=$(run one-at-a-time --one-at-a-time)
piped=$(run pipelined)
cmp -s one-at-a-time.jsonl pipelined.jsonl || { echo "bench-cli.sh: the two ways gave different estimates" >&2; exit 1; }
cpu=$(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ *//')
echo
echo "$PHOTOS photos of $SIZE px ($(du -sh "$survey" | cut -f1) of JPEG), demo model, 50 patches a photo; $cpu, $(nproc) threads"
echo
echo "| lise estimate | seconds | photos/s | speed-up |"
echo "|---|---:|---:|---:|"
printf '| one at a time (--one-at-a-time) | %.1f | %.2f | 1.00× |\n' "$one" "$(echo "$PHOTOS / $one" | bc -l)"
printf '| pipelined (default) | %.1f | %.2f | %.2f× |\n' "$piped" "$(echo "$PHOTOS / $piped" | bc -l)" "$(echo "$one / $piped" | bc -l)"
echo
echo "Both printed the same $PHOTOS estimates."
