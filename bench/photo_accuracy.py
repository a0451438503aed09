#!/usr/bin/env python3
"""Per-photo accuracy of `lise estimate --json` lines against the truth that
`lise synth` writes beside each image (<image>.json: px_per_mm_at_centre, the
surface's scale at the photo's centre).

    python3 bench/photo_accuracy.py estimates.jsonl [--by-texture] [--by-scale] [--field px_per_mm|trimmed_mean|mean]
    python3 bench/photo_accuracy.py a.jsonl b.jsonl ...   # an ensemble of models

Prints the mean ± sd, median and within-10 %/20 % shares of the absolute
percentage error, the bias, and how often the stated interval held the truth;
per texture photo with --by-texture, per band of true scale with --by-scale
(0.4 px/mm wide from 0.5); with --json one object instead. Given several
files (the same photos estimated by several models), each photo's estimate is
their geometric mean, an ensemble, and the interval is not scored. Standard
library only.
"""
import argparse
import json
import math
import statistics
import sys
from collections import defaultdict
from pathlib import Path


def truth_of(image):
    meta = json.loads(Path(image).with_suffix(".json").read_text())
    texture = meta.get("photo", {}).get("file") or meta.get("texture", "?")
    return meta.get("px_per_mm_at_centre", meta["px_per_mm"]), Path(str(texture)).stem


def summary(rows):
    errors = [abs(r["error"]) for r in rows]
    held = [r["held"] for r in rows if r["held"] is not None]
    return {
        "photos": len(rows),
        "mean": statistics.fmean(errors),
        "sd": statistics.pstdev(errors),
        "median": statistics.median(errors),
        "within_10": sum(e <= 10 for e in errors) / len(errors),
        "within_20": sum(e <= 20 for e in errors) / len(errors),
        "bias": statistics.fmean(r["error"] for r in rows),
        "coverage": statistics.fmean(held) if held else None,
        "warned": sum(bool(r["warnings"]) for r in rows) / len(rows),
    }


def line(name, s):
    cov = "  –  " if s["coverage"] is None else f"{100 * s['coverage']:4.0f} %"
    return (
        f"{name:<28} {s['photos']:>6} {s['mean']:7.2f} ± {s['sd']:5.2f} {s['median']:7.2f} "
        f"{100 * s['within_10']:6.0f} % {100 * s['within_20']:6.0f} % {s['bias']:+7.2f} {cov}  {100 * s['warned']:4.0f} %"
    )


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("estimates", nargs="+")
    ap.add_argument("--field", default="px_per_mm")
    ap.add_argument("--by-texture", action="store_true")
    ap.add_argument("--by-scale", action="store_true")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    runs = [read_estimates(path) for path in args.estimates]
    for path, run in zip(args.estimates[1:], runs[1:]):
        if run.keys() != runs[0].keys():
            sys.exit(f"{path}: not the photos of {args.estimates[0]}")
    rows = []
    for image, e in runs[0].items():
        truth, texture = truth_of(image)
        value = math.exp(statistics.fmean(math.log(run[image][args.field]) for run in runs))
        lo, hi = e.get("interval", [None, None])
        held = None if lo is None or e.get("coverage") is None or len(runs) > 1 else lo <= truth <= hi
        rows.append({"texture": texture, "truth": truth, "error": 100 * (value / truth - 1), "held": held,
                     "warnings": e.get("warnings", [])})
    if not rows:
        sys.exit(f"{args.estimates[0]}: no estimates")
    total = summary(rows)
    groupings = []
    if args.by_texture:
        groupings.append(("by_texture", lambda r: r["texture"]))
    if args.by_scale:
        groupings.append(("by_scale", scale_band))
    grouped = {}
    for key, of in groupings:
        groups = defaultdict(list)
        for r in rows:
            groups[of(r)].append(r)
        grouped[key] = {k: summary(v) for k, v in sorted(groups.items())}
    if args.json:
        print(json.dumps({"all": total, **grouped}))
        return
    print(f"{'photos':<28} {'n':>6} {'mean ± sd %':>15} {'median':>7} {'≤10 %':>8} {'≤20 %':>8} {'bias':>7} {'held':>6}  {'warned':>6}")
    for groups in grouped.values():
        for name, s in groups.items():
            print(line(name, s))
    print(line("all", total))


def read_estimates(path):
    """The estimates of a `lise estimate --json` file, by image."""
    lines = (json.loads(text) for text in Path(path).read_text().splitlines() if text.strip())
    return {e["image"]: e for e in lines}


def scale_band(row, start=0.5, width=0.4):
    """The band of true scale a photo falls in, e.g. "0.90–1.30 px/mm"."""
    k = max(0, math.floor((row["truth"] - start) / width))
    lo = start + k * width
    return f"{lo:.2f}–{lo + width:.2f} px/mm"


if __name__ == "__main__":
    main()
