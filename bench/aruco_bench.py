#!/usr/bin/env python3
"""LISE's marker detector against OpenCV's ArUco detector, on the same images, in one run.

Run it through ``scripts/bench-markers.sh`` (which makes the Python environment and
builds ``lise``), or directly with the environment's Python:

    bench/.venv/bin/python bench/aruco_bench.py [--quick] [--lise target/release/lise]

What it does:

1. Renders the synthetic image sets with ``lise synth`` (one survey folder per
   subset under ``bench/out/images/``; each image has a JSON of its ground truth
   next to it).
2. Runs ``lise detect --json`` on every image (``RAYON_NUM_THREADS=1``, and on the
   speed sets also with the default thread count).
3. Runs ``cv2.aruco.ArucoDetector.detectMarkers`` on the same images, decoded to
   grayscale beforehand, with ``CORNER_REFINE_NONE`` and ``CORNER_REFINE_SUBPIX``,
   with ``cv2.setNumThreads(1)`` (and on the speed sets also OpenCV's default).
   Only the detection call is timed, as LISE's ``ms`` is. Each image is detected
   ``--repeats`` times and the fastest time is kept, on both sides.
4. Scores each detector against the ground truth and writes the tables into the
   section "## Marker detection vs OpenCV" of ``BENCHMARKS.md`` (other sections
   are kept), and the raw results to ``bench/out/results.json``.

Scoring: a detection is a true positive when it has the id of a true marker and
the mean distance of its four corners to that marker's corners is below
``max(MATCH_MIN_PX, MATCH_SIDE_FRACTION × side)``; every other detection is a false
positive. Corner errors are taken corner by corner over the true positives.
OpenCV's corners are in its pixel convention (pixel centres on integers); they are
shifted by +0.5 px to LISE's (pixel centres at integer + 0.5, the image spans
[0, w] × [0, h]), which the ground truth uses.
"""

from __future__ import annotations

import argparse
import datetime as dt
import json
import os
import platform
import re
import shutil
import statistics
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np

ROOT = Path(__file__).resolve().parent.parent
OUT = ROOT / "bench" / "out"
SECTION = "## Marker detection vs OpenCV"
MATCH_MIN_PX = 2.0
MATCH_SIDE_FRACTION = 0.1
# OpenCV shifts to LISE's pixel convention.
OPENCV_OFFSET = 0.5


@dataclass
class Subset:
    """One set of synthetic images and what it measures."""

    name: str
    what: str
    count: int
    quick_count: int
    synth_args: list
    speed: bool = False  # timed with default threads too, reported as ms/MP
    expect_markers: bool = True


DICTIONARY = "ARUCO_ORIGINAL"  # the method's marker (SPEC.md); both detectors search only it
SMALL = ["--size", "1200x800", "--format", "png"]
# Mild, realistic camera effects unless a set varies one of them.
CALM = ["--gamma", "0.9:1.1", "--brightness", "0.9:1.1", "--vignetting", "0:0.2", "--gradient", "0:0.2"]
SHARP = ["--blur-px", "0:0.5", "--noise", "0:2"]
FRONTAL = ["--tilt-deg", "0:10"]
TWO_MARKERS = ["--markers", "2", "--marker-side-px", "40:160", "--px-per-mm", "1:4"]

# The image sets: `lise synth` flags (src/bin/lise/synth.rs) beyond the output
# folder, seed and counts, which are added per run.
SUBSETS = [
    Subset("sharp", "2 markers, sides 40–160 px, tilt ≤ 10°, blur σ ≤ 0.5 px, noise σ ≤ 2", 40, 10,
           SMALL + CALM + SHARP + FRONTAL + TWO_MARKERS),
    Subset("blurred", "as sharp, defocus blur σ 1–3 px", 40, 10,
           SMALL + CALM + FRONTAL + TWO_MARKERS + ["--blur-px", "1:3", "--noise", "0:2"]),
    Subset("noisy", "as sharp, sensor noise σ 8–20 levels", 40, 10,
           SMALL + CALM + FRONTAL + TWO_MARKERS + ["--blur-px", "0:0.5", "--noise", "8:20"]),
    Subset("tilted", "as sharp, out-of-plane tilt 15–25°", 40, 10,
           SMALL + CALM + SHARP + TWO_MARKERS + ["--tilt-deg", "15:25"]),
    Subset("tiny", "2 markers, sides 16–29 px, tilt ≤ 10°", 40, 10,
           SMALL + CALM + SHARP + FRONTAL + ["--markers", "2", "--marker-side-px", "16:29", "--px-per-mm", "1:4"]),
    Subset("no-marker", "concrete, asphalt, masonry without any marker, default effects", 30, 10,
           SMALL + ["--markers", "0", "--px-per-mm", "1:6"], expect_markers=False),
    Subset("decoys", "3–6 marker-like squares of random bits (no code of any common dictionary), no marker", 30, 10,
           SMALL + CALM + SHARP + FRONTAL + ["--markers", "0", "--decoys", "3:6", "--marker-side-px", "40:160", "--px-per-mm", "1:4"],
           expect_markers=False),
    Subset("1MP", "1224×816, 1 marker of 94 mm at 1–3 px/mm, default effects", 20, 5,
           ["--size", "1224x816", "--format", "png", "--markers", "1", "--px-per-mm", "1:3"], speed=True),
    Subset("20MP", "5184×3456, 1 marker of 94 mm at 2–8 px/mm, default effects", 5, 2,
           ["--size", "5184x3456", "--format", "png", "--markers", "1", "--px-per-mm", "2:8"], speed=True),
    # OpenCV's default minimum marker perimeter is 3 % of the longer image
    # side (a 39 px side at 5184 px), so it is not expected to find these.
    Subset("20MP-tiny", "5184×3456, 2 markers with sides 16–29 px, tilt ≤ 10°", 5, 2,
           ["--size", "5184x3456", "--format", "png"] + CALM + SHARP + FRONTAL
           + ["--markers", "2", "--marker-side-px", "16:29", "--px-per-mm", "2:8"]),
]
IMAGES_PER_SCENE = 5


# ----------------------------------------------------------------------------- ground truth


@dataclass
class Truth:
    image: str
    width: int
    height: int
    dictionary: str
    markers: list  # [(id, corners as 4×2 array)]
    extra: dict = field(default_factory=dict)


def load_truth(json_path: Path, image_path: Path) -> Truth:
    """Reads one image's ground truth as `lise synth` writes it."""
    doc = json.loads(json_path.read_text())
    markers = []
    decoys = 0
    dictionary = None
    for m in doc.get("markers", []):
        dictionary = dictionary or m.get("dictionary")
        if m.get("decoy") or m.get("id") is None:
            decoys += 1  # any detection on a decoy is a false positive
            continue
        corners = np.asarray(m["corners"], dtype=float).reshape(4, 2)
        markers.append((int(m["id"]), corners))
    return Truth(
        image=str(image_path),
        width=int(doc["width"]),
        height=int(doc["height"]),
        dictionary=dictionary,
        markers=markers,
        extra={"decoys": decoys, "camera": doc.get("camera"), "px_per_mm": doc.get("px_per_mm")},
    )


def list_images(folder: Path) -> list:
    out = []
    for p in sorted(folder.rglob("*")):
        if p.suffix.lower() in (".jpg", ".jpeg", ".png") and p.with_suffix(".json").exists():
            out.append(p)
    return out


# ----------------------------------------------------------------------------- detectors


@dataclass
class Run:
    """One detector's results on one image."""

    detections: list  # [(id, dictionary, 4×2 corners)]
    ms: float


def run_lise(binary: Path, images: list, dictionary: str, repeats: int, threads: int | None) -> dict:
    env = dict(os.environ)
    if threads is not None:
        env["RAYON_NUM_THREADS"] = str(threads)
    else:
        env.pop("RAYON_NUM_THREADS", None)
    args = [str(binary), "detect", "--json", "--dictionary", dictionary]
    results: dict = {}
    # Repeats as separate passes over the list, so caches are not artificially warm.
    for _ in range(repeats):
        proc = subprocess.run(args + [str(p) for p in images], env=env, capture_output=True, text=True)
        if proc.returncode != 0:
            raise SystemExit(f"lise detect failed ({proc.returncode}):\n{proc.stderr[-2000:]}")
        for line in proc.stdout.splitlines():
            if not line.strip():
                continue
            doc = json.loads(line)
            dets = [
                (int(d["id"]), d["dictionary"], np.asarray(d["corners"], dtype=float).reshape(4, 2))
                for d in doc["detections"]
            ]
            prev = results.get(doc["image"])
            if prev is None or doc["ms"] < prev.ms:
                results[doc["image"]] = Run(dets if prev is None else prev.detections, float(doc["ms"]))
    return results


def opencv_dictionary(name: str):
    return cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, "DICT_" + name))


def opencv_detector(dictionary: str, refine: str):
    params = cv2.aruco.DetectorParameters()
    params.cornerRefinementMethod = {
        "none": cv2.aruco.CORNER_REFINE_NONE,
        "subpix": cv2.aruco.CORNER_REFINE_SUBPIX,
    }[refine]
    return cv2.aruco.ArucoDetector(opencv_dictionary(dictionary), params)


def run_opencv(images: list, grays: dict, dictionary: str, refine: str, repeats: int, threads: int) -> dict:
    cv2.setNumThreads(threads)
    detector = opencv_detector(dictionary, refine)
    results = {}
    for _ in range(repeats):
        for p in images:
            gray = grays[str(p)]
            t0 = time.perf_counter()
            corners, ids, _rejected = detector.detectMarkers(gray)
            ms = (time.perf_counter() - t0) * 1e3
            prev = results.get(str(p))
            if prev is None:
                dets = []
                if ids is not None:
                    for c, i in zip(corners, ids.flatten()):
                        dets.append((int(i), dictionary, np.asarray(c, dtype=float).reshape(4, 2) + OPENCV_OFFSET))
                results[str(p)] = Run(dets, ms)
            elif ms < prev.ms:
                prev.ms = ms
    return results


# ----------------------------------------------------------------------------- scoring


def side_of(corners) -> float:
    return float(np.mean([np.linalg.norm(corners[i] - corners[(i + 1) % 4]) for i in range(4)]))


def score(truths: list, runs: dict) -> dict:
    true_markers = tp = fp = 0
    errors = []
    signed = []
    ms_per_mp = []
    ms = []
    fp_images = 0
    for t in truths:
        run = runs[t.image]
        mp = t.width * t.height / 1e6
        ms.append(run.ms)
        ms_per_mp.append(run.ms / mp)
        true_markers += len(t.markers)
        used = set()
        image_fp = 0
        for det_id, _dict, corners in run.detections:
            best = None
            for k, (true_id, true_corners) in enumerate(t.markers):
                if k in used or true_id != det_id:
                    continue
                d = np.linalg.norm(corners - true_corners, axis=1)
                limit = max(MATCH_MIN_PX, MATCH_SIDE_FRACTION * side_of(true_corners))
                if d.mean() < limit and (best is None or d.mean() < best[1].mean()):
                    best = (k, d, corners - true_corners)
            if best is None:
                fp += 1
                image_fp += 1
            else:
                used.add(best[0])
                tp += 1
                errors.extend(best[1].tolist())
                signed.append(best[2].mean(axis=0).tolist())
        fp_images += image_fp > 0
    out = {
        "images": len(truths),
        "true_markers": true_markers,
        "true_positives": tp,
        "false_positives": fp,
        "images_with_false_positives": fp_images,
        "detection_rate": tp / true_markers if true_markers else None,
        "corner_error_median_px": float(np.median(errors)) if errors else None,
        "corner_error_p95_px": float(np.percentile(errors, 95)) if errors else None,
        "mean_signed_offset_px": np.mean(signed, axis=0).tolist() if signed else None,
        "ms_median": statistics.median(ms) if ms else None,
        "ms_per_mp_median": statistics.median(ms_per_mp) if ms_per_mp else None,
    }
    return out


# ----------------------------------------------------------------------------- report


def machine() -> dict:
    model = "unknown"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    load = os.getloadavg() if hasattr(os, "getloadavg") else None
    return {"nproc": os.cpu_count(), "cpu": model, "loadavg_at_start": load, "os": platform.platform()}


def versions(binary: Path) -> dict:
    def out(cmd):
        try:
            return subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT).stdout.strip()
        except OSError:
            return "unknown"

    return {
        "lise": out([str(binary), "--version"]),
        "lise_commit": out(["git", "describe", "--always", "--dirty"]),
        "rustc": out(["rustc", "--version"]),
        "opencv": cv2.__version__,
        "numpy": np.__version__,
        "python": platform.python_version(),
    }


def fmt(v, spec="{:.2f}"):
    return "–" if v is None else spec.format(v)


def render(meta: dict, results: dict) -> str:
    offsets = [abs(v) for r in results.values() for d in r.values() for v in (d["mean_signed_offset_px"] or [])]
    offset_text = fmt(max(offsets) if offsets else None, "{:.2f}")
    lines = [SECTION, ""]
    lines += [
        f"Measured {meta['date']} with `{meta['command']}`",
        f"on {meta['machine']['cpu']} ({meta['machine']['nproc']} logical CPUs; 1-minute load average "
        f"{fmt((meta['machine']['loadavg_at_start'] or [None])[0], '{:.1f}')} at the start and "
        f"{fmt((meta['machine'].get('loadavg_at_end') or [None])[0], '{:.1f}')} at the end, from other work on the "
        "machine, so times are noisy).",
        f"Versions: {meta['versions']['lise']} at commit {meta['versions']['lise_commit']}"
        f"{' (built with uncommitted changes in the tree)' if meta['versions']['lise_commit'].endswith('-dirty') else ''}, "
        f"{meta['versions']['rustc']}; OpenCV {meta['versions']['opencv']} "
        f"(opencv-contrib-python-headless), NumPy {meta['versions']['numpy']}, Python {meta['versions']['python']}.",
        "",
        "Both detectors ran on the same images rendered by `lise synth`, searching the same dictionary, with their "
        "default parameters (OpenCV: `cv2.aruco.DetectorParameters()` as is, once with `CORNER_REFINE_NONE` and once "
        "with `CORNER_REFINE_SUBPIX`; LISE: `lise detect` defaults, edge-line corner refinement on). Times are the "
        "detection call alone on an already decoded grayscale image, the fastest of "
        f"{meta['repeats']} runs per image, on one thread (`cv2.setNumThreads(1)`, `RAYON_NUM_THREADS=1`) unless "
        "the row says \"default\" (LISE: rayon's pool, one thread per logical CPU; OpenCV: `cv2.getNumThreads()`). "
        "The detectors take turns pass by pass over the images. A detection counts as found when its id is right and its mean corner "
        f"distance to the truth is below max({MATCH_MIN_PX:g} px, {MATCH_SIDE_FRACTION:g} × marker side); any other "
        "detection is a false positive. Corner errors are per corner, over the found markers, in px; OpenCV's "
        "corners are shifted by +0.5 px into the ground truth's convention (pixel centres at integer + 0.5); the "
        f"mean signed corner offset of every detector on every set is at most {offset_text} px, so the conventions agree.",
        "",
        "A caveat on the corner errors: the images come from LISE's own renderer, an exact pinhole homography with "
        "straight, antialiased edges and no lens distortion. LISE refines corners by fitting lines to the marker's "
        "edges, which is at its best on such edges; on real photos (distortion, print and focus defects) expect "
        "larger errors for every detector.",
        "",
    ]
    lines += ["| set | images | markers | decoys | what |", "|---|---|---|---|---|"]
    for s in meta["subsets"]:
        lines.append(f"| {s['name']} | {s['images']} | {s['true_markers']} | {s['decoys']} | {s['what']} |")
    lines.append("")
    if any(s.get("synth") for s in meta["subsets"]):
        lines += ["<details><summary>The <code>lise synth</code> command of each set</summary>", ""]
        lines += [f"- {s['name']}: `{s['synth']}`" for s in meta["subsets"] if s.get("synth")]
        lines += ["", "</details>", ""]

    detectors = meta["detectors"]
    accuracy_sets = [s for s in meta["subsets"] if s["expect_markers"]]
    fp_sets = [s for s in meta["subsets"] if not s["expect_markers"]]
    speed_sets = [s for s in meta["subsets"] if s["speed"]]

    lines += ["### Detection rate and corner error", ""]
    lines += ["| set | detector | found | false pos. | corner error median | p95 | ms/image |", "|---|---|---|---|---|---|---|"]
    for s in accuracy_sets:
        for d in detectors:
            r = results.get(s["name"], {}).get(d)
            if r is None:
                continue
            lines.append(
                f"| {s['name']} | {d} | {r['true_positives']}/{r['true_markers']} ({fmt(100 * r['detection_rate'], '{:.1f}')} %) | "
                f"{r['false_positives']} | {fmt(r['corner_error_median_px'], '{:.3f}')} | {fmt(r['corner_error_p95_px'], '{:.3f}')} | "
                f"{fmt(r['ms_median'], '{:.1f}')} |"
            )
    lines.append("")
    lines += ["### False positives on images without a true marker", ""]
    lines += ["| set | detector | false detections | images with any | ms/image |", "|---|---|---|---|---|"]
    for s in fp_sets:
        for d in detectors:
            r = results.get(s["name"], {}).get(d)
            if r is None:
                continue
            lines.append(
                f"| {s['name']} | {d} | {r['false_positives']} | {r['images_with_false_positives']}/{r['images']} | "
                f"{fmt(r['ms_median'], '{:.1f}')} |"
            )
    lines.append("")
    lines += ["### Speed", ""]
    lines += ["| set | detector | threads | ms/image (median) | ms per MP | found |", "|---|---|---|---|---|---|"]
    for s in speed_sets:
        for d in meta["speed_detectors"]:
            r = results.get(s["name"], {}).get(d)
            if r is None:
                continue
            name, _, threads = d.partition(", ")
            if threads:
                threads = f"default ({meta['lise_default_threads'] if name == 'LISE' else meta['opencv_default_threads']})"
            lines.append(
                f"| {s['name']} | {name} | {threads or '1'} | {fmt(r['ms_median'], '{:.1f}')} | "
                f"{fmt(r['ms_per_mp_median'], '{:.1f}')} | {r['true_positives']}/{r['true_markers']} |"
            )
    lines += ["", f"Raw results: `bench/out/results.json` (not committed). Reproduce: `{meta['command']}`.", ""]
    return "\n".join(lines)


def write_section(text: str, path: Path) -> None:
    old = path.read_text() if path.exists() else "# Benchmarks\n"
    pattern = re.compile(r"^" + re.escape(SECTION) + r"\n.*?(?=^## |\Z)", re.S | re.M)
    if pattern.search(old):
        new = pattern.sub(lambda _m: text.rstrip("\n") + "\n\n", old, count=1)
    else:
        new = old.rstrip("\n") + "\n\n" + text.rstrip("\n") + "\n"
    path.write_text(new.rstrip("\n") + "\n")


# ----------------------------------------------------------------------------- main


def synthesise(binary: Path, subset: Subset, count: int, seed: int, folder: Path) -> list:
    if folder.exists():
        shutil.rmtree(folder)
    per_scene = min(IMAGES_PER_SCENE, count)
    scenes = -(-count // per_scene)
    cmd = [str(binary), "synth", str(folder), "--seed", str(seed), "--scenes", str(scenes),
           "--images-per-scene", str(per_scene), "--dictionary", DICTIONARY, *subset.synth_args]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        raise SystemExit(f"{' '.join(cmd)} failed:\n{proc.stderr[-2000:]}")
    return cmd


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--lise", type=Path, default=ROOT / "target" / "release" / "lise")
    ap.add_argument("--quick", action="store_true", help="a few images per set, for a smoke test")
    ap.add_argument("--repeats", type=int, default=3, help="timed runs per image; the fastest is kept")
    ap.add_argument("--seed", type=int, default=20240601)
    ap.add_argument("--subsets", default=",".join(s.name for s in SUBSETS), help="comma-separated sets to run")
    ap.add_argument("--images", type=Path, help="use these already rendered sets (one folder per set) instead of lise synth")
    ap.add_argument("--no-report", action="store_true", help="do not touch BENCHMARKS.md")
    ap.add_argument("--command", default=None, help=argparse.SUPPRESS)
    args = ap.parse_args()

    wanted = args.subsets.split(",")
    subsets = [s for s in SUBSETS if s.name in wanted]
    unknown = set(wanted) - {s.name for s in subsets}
    if unknown:
        raise SystemExit(f"unknown sets {sorted(unknown)}; known: {[s.name for s in SUBSETS]}")
    if not args.lise.exists():
        raise SystemExit(f"{args.lise} not found: build it with `cargo build --release --bin lise`")

    OUT.mkdir(parents=True, exist_ok=True)
    meta = {
        "date": dt.datetime.now(dt.timezone.utc).strftime("%Y-%m-%d %H:%M UTC"),
        "command": args.command or "scripts/bench-markers.sh" + (" --quick" if args.quick else ""),
        "machine": machine(),
        "versions": versions(args.lise),
        "repeats": args.repeats,
        "subsets": [],
    }
    accuracy_detectors = ["LISE", "OpenCV NONE", "OpenCV SUBPIX"]
    speed_detectors = accuracy_detectors + [d + ", default threads" for d in accuracy_detectors]
    meta["detectors"] = accuracy_detectors
    meta["speed_detectors"] = speed_detectors
    default_threads = cv2.getNumThreads()
    meta["opencv_default_threads"] = default_threads
    meta["lise_default_threads"] = os.cpu_count()  # rayon's default pool size

    results: dict = {}
    for subset in subsets:
        count = subset.quick_count if args.quick else subset.count
        folder = (args.images / subset.name) if args.images else (OUT / "images" / subset.name)
        t0 = time.time()
        synth_cmd = None
        if not args.images:
            synth_cmd = synthesise(args.lise, subset, count, args.seed + 1000 * SUBSETS.index(subset), folder)
        images = list_images(folder)[:count]
        if not images:
            raise SystemExit(f"no images with ground truth in {folder}")
        truths = [load_truth(p.with_suffix(".json"), p) for p in images]
        dictionary = next((t.dictionary for t in truths if t.dictionary), DICTIONARY)
        grays = {str(p): cv2.imread(str(p), cv2.IMREAD_GRAYSCALE) for p in images}
        for t in truths:
            g = grays[t.image]
            assert g is not None and g.shape == (t.height, t.width), t.image
        synth_s = time.time() - t0
        meta["subsets"].append(
            {"name": subset.name, "what": subset.what, "images": len(images), "dictionary": dictionary,
             "speed": subset.speed, "expect_markers": subset.expect_markers,
             "true_markers": sum(len(t.markers) for t in truths), "decoys": sum(t.extra["decoys"] for t in truths),
             "synth": " ".join(["lise", *(os.path.relpath(c, ROOT) if k == 1 else c for k, c in enumerate(synth_cmd[1:]))])
             if synth_cmd else None}
        )
        passes = {
            "LISE": lambda: run_lise(args.lise, images, dictionary, 1, 1),
            "OpenCV NONE": lambda: run_opencv(images, grays, dictionary, "none", 1, 1),
            "OpenCV SUBPIX": lambda: run_opencv(images, grays, dictionary, "subpix", 1, 1),
        }
        if subset.speed:
            passes["LISE, default threads"] = lambda: run_lise(args.lise, images, dictionary, 1, None)
            passes["OpenCV NONE, default threads"] = lambda: run_opencv(images, grays, dictionary, "none", 1, default_threads)
            passes["OpenCV SUBPIX, default threads"] = lambda: run_opencv(images, grays, dictionary, "subpix", 1, default_threads)
        # The detectors take turns pass by pass, so a change in the machine's load
        # hits them alike; each image keeps its fastest time.
        runs: dict = {}
        for _ in range(args.repeats):
            for name, one_pass in passes.items():
                fresh = one_pass()
                if name not in runs:
                    runs[name] = fresh
                    continue
                for img, r in fresh.items():
                    runs[name][img].ms = min(runs[name][img].ms, r.ms)
        results[subset.name] = {name: score(truths, r) for name, r in runs.items()}
        raw = {
            name: {img: {"ms": r.ms, "detections": [{"id": i, "dictionary": d, "corners": c.tolist()} for i, d, c in r.detections]}
                   for img, r in rs.items()}
            for name, rs in runs.items()
        }
        (OUT / f"raw_{subset.name}.json").write_text(json.dumps(raw))
        summary = ", ".join(
            f"{name}: {r['true_positives']}/{r['true_markers']} fp {r['false_positives']} {fmt(r['ms_median'], '{:.1f}')} ms"
            for name, r in results[subset.name].items()
        )
        print(f"[{subset.name}] {len(images)} images (rendered in {synth_s:.0f} s, {dictionary}): {summary}", flush=True)

    meta["results"] = results
    meta["machine"]["loadavg_at_end"] = os.getloadavg() if hasattr(os, "getloadavg") else None
    (OUT / "results.json").write_text(json.dumps(meta, indent=2))
    text = render(meta, results)
    if not args.no_report:
        write_section(text, ROOT / "BENCHMARKS.md")
        print(f"wrote the section '{SECTION}' of BENCHMARKS.md")
    else:
        print(text)


if __name__ == "__main__":
    main()
