#!/usr/bin/env python3
"""Renders the PWA icons in static/icons/ from static/icon.svg, offline.

Pillow cannot read SVG, and no SVG renderer is installed, so this reads the
few shapes static/icon.svg is made of (<rect> with x/y/width/height/rx/fill,
and a stroked <path> "M x y l dx dy" with a round cap) and draws them with
Pillow at 4x size, then scales down (that is the anti-aliasing). Anything
else in the SVG is an error, so the PNGs never silently drift from it.

    python3 scripts/make-icons.py     # rewrites static/icons/*.png

The PNGs are committed; run this again only when icon.svg changes.
"""
import re
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

from PIL import Image, ImageDraw

ROOT = Path(__file__).resolve().parent.parent
SVG = ROOT / "static" / "icon.svg"
OUT = ROOT / "static" / "icons"
NS = "{http://www.w3.org/2000/svg}"
SUPER = 4  # supersampling factor


def shapes():
    """The SVG's view box size and its shapes, in order."""
    root = ET.parse(SVG).getroot()
    x0, y0, w, h = (float(v) for v in root.get("viewBox").split())
    if (x0, y0) != (0, 0) or w != h:
        sys.exit(f"{SVG}: expected a square viewBox from 0 0, got {root.get('viewBox')}")
    out = []
    for el in root:
        tag = el.tag.removeprefix(NS)
        if tag == "rect":
            f = lambda k, d=0.0: float(el.get(k, d))
            out.append(("rect", f("x"), f("y"), f("width"), f("height"), f("rx"), el.get("fill")))
        elif tag == "path":
            m = re.fullmatch(r"\s*M\s*([\d.]+)[ ,]+([\d.]+)\s*l\s*(-?[\d.]+)[ ,]+(-?[\d.]+)\s*", el.get("d"))
            if not m or el.get("stroke-linecap") != "round":
                sys.exit(f"{SVG}: only 'M x y l dx dy' paths with round caps are understood: {el.get('d')}")
            x, y, dx, dy = map(float, m.groups())
            out.append(("line", x, y, x + dx, y + dy, float(el.get("stroke-width")), el.get("stroke")))
        else:
            sys.exit(f"{SVG}: <{tag}> is not understood by this script")
    return w, out


def render(size, *, content_scale=1.0, rounded=True):
    """The icon at `size` px. content_scale < 1 shrinks everything but the
    background about the centre (maskable icons keep their content inside
    the central safe circle); rounded=False paints the background full bleed."""
    view, items = shapes()
    big = size * SUPER
    img = Image.new("RGBA", (big, big), (0, 0, 0, 0))
    draw = ImageDraw.Draw(img)
    unit = big / view
    # The first shape is the background square: it is never shrunk.
    for i, item in enumerate(items):
        s = 1.0 if i == 0 else content_scale
        tx = lambda v: ((v - view / 2) * s + view / 2) * unit
        if item[0] == "rect":
            _, x, y, w, h, rx, fill = item
            box = [tx(x), tx(y), tx(x + w) - 1, tx(y + h) - 1]
            r = rx * s * unit if (rounded or i > 0) else 0
            draw.rounded_rectangle(box, radius=r, fill=fill) if r else draw.rectangle(box, fill=fill)
        else:
            _, x1, y1, x2, y2, width, colour = item
            wpx = width * s * unit
            p1, p2 = (tx(x1), tx(y1)), (tx(x2), tx(y2))
            draw.line([p1, p2], fill=colour, width=round(wpx))
            for cx, cy in (p1, p2):  # the round caps
                draw.ellipse([cx - wpx / 2, cy - wpx / 2, cx + wpx / 2, cy + wpx / 2], fill=colour)
    return img.resize((size, size), Image.LANCZOS)


def main():
    OUT.mkdir(parents=True, exist_ok=True)
    render(192).save(OUT / "icon-192.png", optimize=True)
    render(512).save(OUT / "icon-512.png", optimize=True)
    # Maskable: the platform crops to its own shape; only the central circle
    # of 80 % diameter is safe. The marker's corners sit at 0.44 of the size
    # from the centre, so 0.8 brings them to 0.35.
    render(512, content_scale=0.8, rounded=False).save(OUT / "maskable-512.png", optimize=True)
    # iOS rounds the corners itself and shows transparency as black.
    render(180, rounded=False).convert("RGB").save(OUT / "apple-touch-icon.png", optimize=True)
    for p in sorted(OUT.glob("*.png")):
        print(p.relative_to(ROOT), Image.open(p).size)


if __name__ == "__main__":
    main()
