#!/usr/bin/env python3
"""Extract OpenCV's predefined ArUco / AprilTag dictionaries into LISE's tables.

Usage (from anywhere; the paths are resolved against the repository root):

    python3 scripts/gen_dictionaries.py

The first run creates a virtual environment at ``bench/.venv`` (ignored by git)
and installs the pinned OpenCV build into it, then re-runs itself there. It writes:

* ``src/marker/dictionaries/<BASE>.txt``: one line per marker id, the marker's
  inner cells (border excluded) as lowercase hexadecimal. The n*n cells are read
  row-major from the top-left cell, which is the most significant bit; a 1 is a
  white cell. The orientation is the canonical one (rotation 0), as OpenCV draws
  the marker. Lines starting with ``#`` are comments naming the source.
* ``src/marker/dictionaries/index.txt``: one line per OpenCV dictionary name,
  ``name base_file count marker_size max_correction_bits``. The ``_50``,
  ``_100`` and ``_250`` dictionaries are prefixes of the ``_1000`` table of the
  same marker size (checked here), so they share its file.
* ``tests/fixtures/opencv_markers/<BASE>_<id>.png``: a few markers drawn by
  ``cv2.aruco.generateImageMarker`` at 10 px per cell with a one-cell black
  border and a one-cell white margin, the ground truth for the Rust table test.

The bits are taken from OpenCV twice: from ``Dictionary.getBitsFromByteList``
(rotation 0) and from the cells of a marker image drawn at 1 px per cell. The
script stops if the two ever disagree.
"""

import os
import subprocess
import sys
from pathlib import Path

OPENCV_PACKAGE = "opencv-contrib-python-headless==5.1.0.95"
NUMPY_PACKAGE = "numpy==2.4.6"

ROOT = Path(__file__).resolve().parent.parent
VENV = ROOT / "bench" / ".venv"
DICT_DIR = ROOT / "src" / "marker" / "dictionaries"
FIXTURE_DIR = ROOT / "tests" / "fixtures" / "opencv_markers"
COMMAND = "python3 scripts/gen_dictionaries.py"

# Base tables: every other predefined dictionary is a prefix of one of these.
BASES = [
    "ARUCO_ORIGINAL",
    "4X4_1000",
    "5X5_1000",
    "6X6_1000",
    "7X7_1000",
    "APRILTAG_16h5",
    "APRILTAG_25h9",
    "APRILTAG_36h10",
    "APRILTAG_36h11",
    "ARUCO_MIP_36h12",
]

# Every predefined dictionary, with the base table it is a prefix of.
NAMES = [(f"{n}X{n}_{count}", f"{n}X{n}_1000") for n in (4, 5, 6, 7) for count in (50, 100, 250, 1000)]
NAMES += [(base, base) for base in BASES if not base[0].isdigit()]

# Marker ids drawn as PNG fixtures for each base table: first, a middle one, last.
FIXTURES_PER_BASE = 3
PX_PER_CELL = 10


def venv_python() -> Path:
    return VENV / "bin" / "python"


def ensure_venv() -> None:
    """Create bench/.venv with the pinned packages and re-run this script in it."""
    if Path(sys.prefix).resolve() == VENV.resolve():
        return
    if not venv_python().exists():
        print(f"creating {VENV}", file=sys.stderr)
        subprocess.run([sys.executable, "-m", "venv", str(VENV)], check=True)
    probe = subprocess.run(
        [str(venv_python()), "-c", "import cv2, numpy; print(cv2.__version__)"],
        capture_output=True,
        text=True,
    )
    wanted = OPENCV_PACKAGE.split("==")[1].rsplit(".", 1)[0]
    if probe.returncode != 0 or probe.stdout.strip() != wanted:
        subprocess.run(
            [str(venv_python()), "-m", "pip", "install", "--quiet", OPENCV_PACKAGE, NUMPY_PACKAGE],
            check=True,
        )
    os.execv(str(venv_python()), [str(venv_python()), str(Path(__file__).resolve()), *sys.argv[1:]])


def opencv_dictionary(cv2, name: str):
    return cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, "DICT_" + name))


def cells_from_bytes(cv2, dictionary, marker_id: int):
    bits = cv2.aruco.Dictionary.getBitsFromByteList(
        dictionary.bytesList[marker_id : marker_id + 1], dictionary.markerSize, 0
    )
    return [[int(v) for v in row] for row in bits]


def cells_from_image(cv2, dictionary, marker_id: int):
    """Draw the marker at 1 px per cell and read its inner cells (1 = white)."""
    n = dictionary.markerSize
    img = cv2.aruco.generateImageMarker(dictionary, marker_id, n + 2, borderBits=1)
    assert img.shape == (n + 2, n + 2)
    assert (img[0, :] == 0).all() and (img[-1, :] == 0).all()
    assert (img[:, 0] == 0).all() and (img[:, -1] == 0).all()
    inner = img[1:-1, 1:-1]
    assert set(inner.flatten().tolist()) <= {0, 255}
    return [[1 if v == 255 else 0 for v in row] for row in inner]


def code_of(cells) -> int:
    value = 0
    for row in cells:
        for bit in row:
            value = (value << 1) | bit
    return value


def source_lines(cv2, what: str) -> list:
    return [
        f"# Source: OpenCV {cv2.__version__} ({OPENCV_PACKAGE}), {what}",
        f"# Written by scripts/gen_dictionaries.py; regenerate with: {COMMAND}",
    ]


def write_base(cv2, base: str, shared_by: list) -> list:
    dictionary = opencv_dictionary(cv2, base)
    n = dictionary.markerSize
    count = len(dictionary.bytesList)
    digits = (n * n + 3) // 4
    codes = []
    for marker_id in range(count):
        from_bytes = cells_from_bytes(cv2, dictionary, marker_id)
        from_image = cells_from_image(cv2, dictionary, marker_id)
        assert from_bytes == from_image, f"{base} id {marker_id}: byte list and drawn marker disagree"
        codes.append(code_of(from_image))
    lines = source_lines(cv2, f"cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_{base})")
    lines += [
        f"# {count} markers of {n}x{n} inner cells; also used by: {', '.join(shared_by)}",
        "# One line per id: the cells row-major from the top-left (most significant bit), 1 = white,",
        "# in the canonical orientation (rotation 0) as cv2.aruco.generateImageMarker draws it.",
    ]
    lines += [format(code, f"0{digits}x") for code in codes]
    (DICT_DIR / f"{base}.txt").write_text("\n".join(lines) + "\n")
    return codes


def write_fixtures(cv2, base: str) -> None:
    dictionary = opencv_dictionary(cv2, base)
    n = dictionary.markerSize
    count = len(dictionary.bytesList)
    ids = sorted({0, count // 2, count - 1})[:FIXTURES_PER_BASE]
    for marker_id in ids:
        img = cv2.aruco.generateImageMarker(dictionary, marker_id, (n + 2) * PX_PER_CELL, borderBits=1)
        img = cv2.copyMakeBorder(
            img, PX_PER_CELL, PX_PER_CELL, PX_PER_CELL, PX_PER_CELL, cv2.BORDER_CONSTANT, value=255
        )
        path = FIXTURE_DIR / f"{base}_{marker_id}.png"
        assert cv2.imwrite(str(path), img, [cv2.IMWRITE_PNG_COMPRESSION, 9, cv2.IMWRITE_PNG_BILEVEL, 1])


def main() -> None:
    ensure_venv()
    import cv2
    import numpy as np

    DICT_DIR.mkdir(parents=True, exist_ok=True)
    FIXTURE_DIR.mkdir(parents=True, exist_ok=True)

    index = []
    for name, base in NAMES:
        dictionary = opencv_dictionary(cv2, name)
        full = opencv_dictionary(cv2, base)
        count = len(dictionary.bytesList)
        assert dictionary.markerSize == full.markerSize
        assert count <= len(full.bytesList)
        assert np.array_equal(dictionary.bytesList, full.bytesList[:count]), f"{name} is not a prefix of {base}"
        index.append((name, f"{base}.txt", count, dictionary.markerSize, dictionary.maxCorrectionBits))

    for base in BASES:
        shared_by = [name for name, b in NAMES if b == base]
        write_base(cv2, base, shared_by)
        write_fixtures(cv2, base)

    lines = source_lines(cv2, "cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_<name>)")
    lines += [
        "# Every OpenCV predefined dictionary (name without DICT_), the table file holding its codes",
        "# (it uses the first <count> lines), and OpenCV's markerSize and maxCorrectionBits.",
        "# name base_file count marker_size max_correction_bits",
    ]
    lines += [" ".join(str(field) for field in row) for row in index]
    (DICT_DIR / "index.txt").write_text("\n".join(lines) + "\n")
    print(f"wrote {len(BASES)} tables and {len(index)} index lines to {DICT_DIR.relative_to(ROOT)}")


if __name__ == "__main__":
    main()
