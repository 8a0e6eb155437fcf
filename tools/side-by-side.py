#!/usr/bin/env python3
"""Pictures side by side, left to right, into one PNG (the three-panel pictures of
docs/results.md, each panel written by `lpv tonemap` at one exposure). Needs Pillow.

    python3 tools/side-by-side.py [--crop X0,Y0,X1,Y1] [--scale S] OUT.png IN1.png IN2.png [IN3.png ...]

--crop keeps the pixels X0 <= x < X1, Y0 <= y < Y1 of each; --scale enlarges each panel S times
(nearest pixel).
"""
import argparse
import sys

from PIL import Image

USAGE = "tools/side-by-side.py [--crop X0,Y0,X1,Y1] [--scale S] OUT.png IN1.png IN2.png [IN3.png ...]"
ap = argparse.ArgumentParser(usage=USAGE)
ap.add_argument("--crop")
ap.add_argument("--scale", type=int, default=1)
ap.add_argument("out")
ap.add_argument("inputs", nargs="+")
args = ap.parse_args()
if len(args.inputs) < 2:
    sys.exit("usage: " + USAGE)
panels = [Image.open(p).convert("RGB") for p in args.inputs]
if args.crop:
    box = tuple(int(v) for v in args.crop.split(","))
    panels = [p.crop(box) for p in panels]
if args.scale > 1:
    panels = [p.resize((p.width * args.scale, p.height * args.scale), Image.NEAREST) for p in panels]
h = panels[0].height
if any(p.height != h for p in panels):
    sys.exit("error: the pictures differ in height: " + ", ".join(f"{p.width}x{p.height}" for p in panels))
out = Image.new("RGB", (sum(p.width for p in panels), h))
x = 0
for p in panels:
    out.paste(p, (x, 0))
    x += p.width
out.save(args.out)
