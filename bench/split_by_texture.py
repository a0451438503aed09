#!/usr/bin/env python3
"""Splits a survey by the texture photo each of its photos shows, for
training and scoring one model per structure (scripts/bench-per-structure.sh).

    python3 bench/split_by_texture.py labels labels.csv OUT   # OUT/<texture>/labels.csv
    python3 bench/split_by_texture.py photos DIR OUT [--name F]   # OUT/<texture>/photos.txt (or F)

The texture of a photo is the one bench/photo_accuracy.py scores it under
(from the <image>.json that `lise synth` writes beside it). Label rows keep their paths (relative to where
`lise label` ran, so `lise patches --photos-from` that folder reads them);
photo lists hold absolute paths, one per line. Standard library only.
"""
import argparse
import csv
import sys
from collections import defaultdict
from pathlib import Path

from photo_accuracy import truth_of


def texture_of(image):
    return truth_of(image)[1]


def split_labels(labels, out):
    base = labels.parent
    with labels.open(newline="") as f:
        reader = csv.reader(f)
        header = next(reader)
        column = header.index("path")
        groups = defaultdict(list)
        for row in reader:
            groups[texture_of(base / row[column])].append(row)
    for texture, rows in sorted(groups.items()):
        folder = out / texture
        folder.mkdir(parents=True, exist_ok=True)
        with (folder / "labels.csv").open("w", newline="") as f:
            writer = csv.writer(f, lineterminator="\n")
            writer.writerow(header)
            writer.writerows(rows)
        print(f"{texture}\t{len(rows)} label rows")


def split_photos(survey, out, name):
    groups = defaultdict(list)
    for image in sorted(survey.glob("*/*.jpg")):
        groups[texture_of(image)].append(str(image.resolve()))
    if not groups:
        sys.exit(f"{survey}: no photos (*/*.jpg)")
    for texture, images in sorted(groups.items()):
        folder = out / texture
        folder.mkdir(parents=True, exist_ok=True)
        (folder / name).write_text("".join(f"{i}\n" for i in images))
        print(f"{texture}\t{len(images)} photos")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("kind", choices=["labels", "photos"])
    ap.add_argument("source", type=Path)
    ap.add_argument("out", type=Path)
    ap.add_argument("--name", default="photos.txt", help="the photo list's file name (photos only)")
    args = ap.parse_args()
    if args.kind == "labels":
        split_labels(args.source, args.out)
    else:
        split_photos(args.source, args.out, args.name)


if __name__ == "__main__":
    main()
