#!/usr/bin/env python3
"""Which of the volume's slots the sunlit contacts read, in lpv's volume and in the fitted one.

    tools/cell-slots.py RENDER FIT REFERENCE SSAO_PNG [--top N]

RENDER: an `lpv render ... --debug gbuffer --debug volume-axes` folder; FIT: the folder
tools/cell-floor.py wrote from it (its volume_axes.exr); REFERENCE: the path tracer's folder;
SSAO_PNG: `--debug ssao` of the same view (tools/ssao.sh). The contacts the reference lights
directly (tools/contacts.py's split) read slots through the lookup's taps; the N slots of the
largest summed tap weight are printed with their luminance in lpv's volume and in the fit
(W/m^2), the cell by its integer grid coordinates and the slot as +x, -x, +y, -y, +z, -z.
"""
import argparse
import importlib.util
import json
import os
from collections import defaultdict

import numpy as np
from PIL import Image

here = os.path.dirname(os.path.abspath(__file__))
spec = importlib.util.spec_from_file_location("cell_floor", os.path.join(here, "cell-floor.py"))
cf = importlib.util.module_from_spec(spec)
spec.loader.exec_module(cf)
LUMA = np.array([0.2126, 0.7152, 0.0722])
SLOTS = ["+x", "-x", "+y", "-y", "+z", "-z"]


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0], usage=__doc__.split("\n\n")[1].strip())
    for name in ("render", "fit", "reference", "ssao"):
        ap.add_argument(name)
    ap.add_argument("--top", type=int, default=12)
    a = ap.parse_args()
    t = json.load(open(os.path.join(a.render, "timings.json")))
    v = t["volume"]
    origin, h, res = np.array(v["origin"]), float(v["cell_size"]), int(v["resolution"])
    off = float(t["settings"]["lookup_offset_cells"])
    P = cf.read_rgb(os.path.join(a.render, "position.exr")).reshape(-1, 3)
    N = cf.read_rgb(os.path.join(a.render, "normal.exr")).reshape(-1, 3)
    ours = cf.read_rgb(os.path.join(a.render, "volume_axes.exr")).reshape(6, res, res, res, 3) @ LUMA
    fit = cf.read_rgb(os.path.join(a.fit, "volume_axes.exr")).reshape(6, res, res, res, 3) @ LUMA
    ao = np.asarray(Image.open(a.ssao).convert("L"), dtype=np.float64).reshape(-1) / 255.0
    lit = cf.read_rgb(os.path.join(a.reference, "direct.exr")).reshape(-1, 3) @ LUMA > 0
    mask = np.asarray(Image.open(os.path.join(a.reference, "mask.png")).convert("L")).reshape(-1) > 127
    sel = np.nonzero((ao < 0.75) & lit & mask & (np.linalg.norm(N, axis=1) > 0.5))[0]
    p, n = P[sel], N[sel] / np.linalg.norm(N[sel], axis=1, keepdims=True)
    idx, w = cf.taps(p + n * off * h, p, n, origin, h, res)
    weight = defaultdict(float)
    for k in range(len(sel)):
        for axis in range(3):
            slot = 2 * axis + (0 if n[k, axis] >= 0 else 1)
            for c in range(8):
                if w[k, c] * n[k, axis] ** 2 > 0:
                    weight[(slot, idx[k, c])] += w[k, c] * n[k, axis] ** 2
    g = (p - origin) / h
    print(f"{len(sel)} sunlit contact pixels, grid coordinates {np.round(g.min(0), 3)} to {np.round(g.max(0), 3)}")
    print("slot  cell (x, y, z)   tap weight   lpv (W/m^2)   fitted (W/m^2)")
    for (slot, cell), wt in sorted(weight.items(), key=lambda kv: -kv[1])[: a.top]:
        z, y, x = cell // (res * res), (cell // res) % res, cell % res
        print(f"{SLOTS[slot]:>4}  ({x:2d}, {y:2d}, {z:2d})   {wt:10.2f}   {ours[slot, z, y, x]:11.3f}   {fit[slot, z, y, x]:14.3f}")


if __name__ == "__main__":
    main()
