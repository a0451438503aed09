#!/usr/bin/env bash
# LISE's marker detector against OpenCV's ArUco detector, on the same synthetic
# images, in one run. Makes the Python environment (bench/.venv, the OpenCV
# version pinned in scripts/gen_dictionaries.py) if missing, builds the release
# `lise`, then runs bench/aruco_bench.py, which writes the section
# "## Marker detection vs OpenCV" of BENCHMARKS.md and raw results to bench/out/.
#
#   scripts/bench-markers.sh            # the full run (a few minutes)
#   scripts/bench-markers.sh --quick    # a smoke test with a few images per set
# Any other arguments go to bench/aruco_bench.py (see its --help).
set -euo pipefail
cd "$(dirname "$0")/.."

OPENCV=$(sed -n 's/^OPENCV_PACKAGE = "\(.*\)"$/\1/p' scripts/gen_dictionaries.py)
NUMPY=$(sed -n 's/^NUMPY_PACKAGE = "\(.*\)"$/\1/p' scripts/gen_dictionaries.py)
PY=bench/.venv/bin/python

if [ ! -x "$PY" ]; then
  echo "[bench] creating bench/.venv" >&2
  python3 -m venv bench/.venv
fi
if ! "$PY" -c "import cv2, numpy, sys; sys.exit(cv2.__version__ != '${OPENCV#*==}'.rsplit('.', 1)[0])" 2>/dev/null; then
  echo "[bench] installing $OPENCV $NUMPY" >&2
  "$PY" -m pip install --quiet "$OPENCV" "$NUMPY"
fi

LISE="${CARGO_TARGET_DIR:-$PWD/target}/release/lise"
echo "[bench] building $LISE" >&2
cargo build --release --quiet --bin lise

exec "$PY" bench/aruco_bench.py --lise "$LISE" --command "scripts/bench-markers.sh${*:+ $*}" "$@"
