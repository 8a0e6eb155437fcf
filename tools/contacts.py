#!/usr/bin/env python3
"""Where the contacts' indirect light goes wrong (issue 23, part 4; docs/results.md "Contacts").

The contacts are the pixels whose SSAO factor (`lpv render ... --ssao on --debug ssao`, one
cell) is under 0.75 inside the reference's mask, as `lpv compare --ssao-mask` counts them. Prints
their indirect energy (luminance sum, ours over the reference's) over all of them, over those
the reference lights directly (its direct.exr above 0, as `lpv compare` splits) and the others,
each with its share of the reference's light on the contacts; with --map, writes a picture of
the ratio on the contacts (5x5 sums, log2: red too bright, blue too dark, full at 4x) over the
reference's indirect light in grey, enlarged three times.

  tools/contacts.py OURS_DIR REFERENCE_DIR SSAO_PNG [--map OUT.png]
"""
import argparse

import numpy as np
import OpenEXR
import Imath
from PIL import Image
from scipy import ndimage


def exr(path):
    f = OpenEXR.InputFile(path)
    dw = f.header()["dataWindow"]
    w, h = dw.max.x - dw.min.x + 1, dw.max.y - dw.min.y + 1
    t = Imath.PixelType(Imath.PixelType.FLOAT)
    return np.stack([np.frombuffer(f.channel(c, t), np.float32).reshape(h, w) for c in "RGB"], -1).astype(np.float64)


def luminance(a):
    return a[..., 0] * 0.2126 + a[..., 1] * 0.7152 + a[..., 2] * 0.0722


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("ours")
    ap.add_argument("reference")
    ap.add_argument("ssao")
    ap.add_argument("--map")
    a = ap.parse_args()
    yo = luminance(exr(f"{a.ours}/indirect.exr"))
    yr = luminance(exr(f"{a.reference}/indirect.exr"))
    lit = luminance(exr(f"{a.reference}/direct.exr")) > 0
    mask = np.asarray(Image.open(f"{a.reference}/mask.png").convert("L")) > 127
    ao = np.asarray(Image.open(a.ssao).convert("L"), np.float64) / 255
    contacts = (ao < 0.75) & mask
    total = yr[contacts].sum()
    for name, sel in [("all", contacts), ("lit", contacts & lit), ("unlit", contacts & ~lit)]:
        if sel.any():
            print(f"contacts {name:5} pixels {sel.sum():6d}  share {yr[sel].sum() / total:.3f}  energy {yo[sel].sum() / yr[sel].sum():.3f}")
    if a.map:
        k = np.ones((5, 5))
        r = np.log2(np.maximum(ndimage.convolve(yo * contacts, k), 1e-12) / np.maximum(ndimage.convolve(yr * contacts, k), 1e-12))
        t = np.clip(np.abs(r) / 2, 0, 1)
        img = np.zeros(yo.shape + (3,))
        img[..., 0] = np.where(r > 0, t, 0)
        img[..., 2] = np.where(r < 0, t, 0)
        grey = np.clip(yr / np.percentile(yr[mask], 95), 0, 1) * 0.35
        img = np.where(contacts[..., None], img, grey[..., None])
        h, w = yo.shape
        Image.fromarray((img * 255).astype(np.uint8)).resize((3 * w, 3 * h), Image.NEAREST).save(a.map)


if __name__ == "__main__":
    main()
