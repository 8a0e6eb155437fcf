#!/usr/bin/env python3
"""Where a render's band-pass error lies: a map, and the share of it in named parts of the image.

    lpv compare OURS REFERENCE
    tools/bandpass-map.py OURS REFERENCE [--box NAME=X0,Y0,X1,Y1 ...] [--map OUT.png] [--row Y]

OURS is an `lpv render` folder that `lpv compare` has scored against REFERENCE, a path-traced
one (indirect.exr, mask.png): compare writes the band-pass error per pixel into OURS as
error_bandpass.exr (crates/lpv-cli/src/compare.rs, `bandpass_error_map`: |band-pass of ours -
band-pass of the reference's indirect luminance| over the reference's mean, 0 outside the mask),
whose mean over the mask is the band-pass error it prints. The tool prints that figure, how much
of the error the worst pixels carry, and for each --box (fractions of the width and height, y
down, as `lpv compare`'s rectangles) its share of the error, its share of the mask's pixels and
the figure with that part's error taken out. --map writes the error per pixel, white at 0.5,
twice the size. --row prints both images' indirect luminance along pixel row Y.
"""
import argparse
import os
import sys

import numpy as np
from PIL import Image

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from contacts import exr, luminance  # noqa: E402


def parse_box(text):
    name, _, rect = text.partition("=")
    try:
        x0, y0, x1, y1 = (float(v) for v in rect.split(","))
    except ValueError:
        sys.exit(f"error: --box {text!r} is not NAME=X0,Y0,X1,Y1")
    if not (0 <= x0 < x1 <= 1 and 0 <= y0 < y1 <= 1):
        sys.exit(f"error: --box {text!r}: the corners must lie in 0..1 with X0 < X1 and Y0 < Y1")
    return name, (x0, y0, x1, y1)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("ours")
    ap.add_argument("reference")
    ap.add_argument("--box", action="append", default=[], type=parse_box)
    ap.add_argument("--map")
    ap.add_argument("--row", type=int)
    a = ap.parse_args()
    for path in (f"{a.ours}/indirect.exr", f"{a.reference}/indirect.exr"):
        if not os.path.exists(path):
            sys.exit(f"error: {path} does not exist")
    if not os.path.exists(f"{a.ours}/error_bandpass.exr"):
        sys.exit(f"error: {a.ours}/error_bandpass.exr does not exist: run `lpv compare {a.ours} {a.reference}` first")
    yo = luminance(exr(f"{a.ours}/indirect.exr"))
    yr = luminance(exr(f"{a.reference}/indirect.exr"))
    err = exr(f"{a.ours}/error_bandpass.exr")[..., 0]
    if not yo.shape == yr.shape == err.shape:
        sys.exit(f"error: ours is {yo.shape[1]}x{yo.shape[0]}, the reference {yr.shape[1]}x{yr.shape[0]}, "
                 f"error_bandpass.exr {err.shape[1]}x{err.shape[0]}: compare them again")
    mask_path = f"{a.reference}/mask.png"
    if os.path.exists(mask_path):
        mask = np.asarray(Image.open(mask_path).convert("L")) > 127
    else:
        mask = np.ones(yr.shape, dtype=bool)
    h, w = yr.shape
    if a.row is not None and not 0 <= a.row < h:
        sys.exit(f"error: --row {a.row} is outside the image (0 to {h - 1})")
    total = err[mask].sum()
    print(f"band-pass error {err[mask].mean():.4f}")
    worst = np.sort(err[mask])[::-1]
    carried = np.cumsum(worst) / total
    for q in (0.05, 0.10, 0.25, 0.50):
        k = max(int(q * len(worst)), 1)
        print(f"the worst {100 * q:.0f} % of the pixels carry {100 * carried[k - 1]:.1f} % of it")
    for name, (x0, y0, x1, y1) in a.box:
        part = np.zeros_like(mask)
        part[int(y0 * h):int(np.ceil(y1 * h)), int(x0 * w):int(np.ceil(x1 * w))] = True
        part &= mask
        rest = err[mask & ~part].sum() / mask.sum()
        print(f"{name}: {100 * err[part].sum() / total:.1f} % of the error on {100 * part.sum() / mask.sum():.1f} % "
              f"of the pixels; without it {rest:.4f}")
    if a.row is not None:
        print("x ours reference")
        for x in range(w):
            if mask[a.row, x]:
                print(f"{x} {yo[a.row, x]:.5f} {yr[a.row, x]:.5f}")
    if a.map:
        img = np.clip(err / 0.5, 0, 1)
        Image.fromarray((img * 255).astype(np.uint8)).resize((2 * w, 2 * h), Image.NEAREST).save(a.map)
        print(f"wrote {a.map}")


if __name__ == "__main__":
    main()
