#!/usr/bin/env python3
"""Pictures side by side, left to right, into one PNG (the three-panel pictures of
docs/results.md, each panel written by `lpv tonemap` at one exposure). Needs Pillow.

    python3 tools/side-by-side.py OUT.png IN1.png IN2.png [IN3.png ...]
"""
import sys

from PIL import Image

if len(sys.argv) < 4:
    sys.exit("usage: tools/side-by-side.py OUT.png IN1.png IN2.png [IN3.png ...]")
panels = [Image.open(p).convert("RGB") for p in sys.argv[2:]]
h = panels[0].height
if any(p.height != h for p in panels):
    sys.exit("error: the pictures differ in height: " + ", ".join(f"{p.width}x{p.height}" for p in panels))
out = Image.new("RGB", (sum(p.width for p in panels), h))
x = 0
for p in panels:
    out.paste(p, (x, 0))
    x += p.width
out.save(sys.argv[1])
