#!/usr/bin/env python3
"""The best indirect light a volume of the render's cells can draw, read by lpv's lookup.

    tools/cell-floor.py RENDER REFERENCE OUT [--damp D]

RENDER is an `lpv render ... --debug gbuffer` folder: position.exr, normal.exr, albedo.exr,
direct.exr and timings.json with the volume's placement. With `--debug volume-axes` too, the
tool first re-reads lpv's own volume through its model of the lookup and prints how far that is
from lpv's indirect.exr: the check that the model is the lookup. REFERENCE is a path-traced
folder (indirect.exr).

The tool finds, by linear least squares per colour channel, the volume whose read by the
default lookup (docs/technique.md 5: half a cell in front of the surface, the cells in front of
its plane, those a turned surface cuts weighed down, renormalised, the irradiance by axis blended by the normal's squared components with
the first moment's term, nothing outside the volume) comes closest to the reference's indirect radiance over every pixel
of this view. It writes what that volume gives as OUT/indirect.exr beside RENDER's direct.exr
and timings.json, and the volume's slots as OUT/volume_axes.exr (the layout of `--debug
volume-axes`, 0 where no pixel reads a slot). `lpv compare OUT REFERENCE` scores it as it scores
a render: how close a volume of these cells, read by this lookup, can come on this view. It is
fitted to one camera in the squared error, so a volume that must serve every view and hold the
light the transport can put there does no better; its slots need not be a light field at all.

The slots are bounded below by zero, as the volume's are (active sets over LSQR); a small
Tikhonov damping (--damp, times the mean column norm) settles the slots that few pixels read.
"""
import argparse
import json
import os
import shutil
import sys

import numpy as np
import Imath
import OpenEXR
import scipy.sparse
import scipy.sparse.linalg

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from contacts import exr as read_rgb  # noqa: E402  (a linear RGB EXR as float64, h x w x 3)


def write_rgb(path, rgb):
    h, w, _ = rgb.shape
    header = OpenEXR.Header(w, h)
    header["channels"] = {c: Imath.Channel(Imath.PixelType(Imath.PixelType.FLOAT)) for c in "RGB"}
    f = OpenEXR.OutputFile(path, header)
    f.writePixels({c: rgb[..., i].astype(np.float32).tobytes() for i, c in enumerate("RGB")})
    f.close()


def nonnegative_least_squares(M, b, damp, rounds=8):
    """min |M x - b|^2 + damp^2 |x|^2 over x >= 0, by active sets: solve (LSQR) over the free
    slots, fix the negative ones at zero, again, until none is negative or `rounds` ran out
    (then the rest are clamped: the residual printed is of the clamped solution)."""
    free = np.ones(M.shape[1], dtype=bool)
    x = np.zeros(M.shape[1])
    for r in range(1, rounds + 1):
        sub = M[:, free]
        x[:] = 0.0
        x[free] = scipy.sparse.linalg.lsqr(sub, b, damp=damp, atol=1e-10, btol=1e-10, iter_lim=20000)[0]
        negative = x < 0
        if not negative.any():
            return x, r
        free &= ~negative
    return np.maximum(x, 0.0), rounds


def taps(q, p, n, origin, h, res):
    """lpv's read_taps with the in-front rule: cell indices (N, 8) and weights (N, 8)."""
    gc = np.clip((q - origin) / h, 0.0, res)
    t = gc - 0.5
    i0 = np.floor(t)
    f = t - i0
    gp = (p - origin) / h
    idx = np.zeros((len(q), 8), dtype=np.int64)
    w = np.zeros((len(q), 8))
    kept = np.zeros((len(q), 8), dtype=bool)
    clear = np.ones((len(q), 8))
    # reference::clear_of_plane: the cells a turned surface cuts, weighed by their centre's
    # distance in front over the surface's rise across one cell.
    an = np.abs(n)
    rise = an.sum(axis=1) - an.max(axis=1)
    for corner in range(8):
        o = np.array([corner & 1, (corner >> 1) & 1, (corner >> 2) & 1])
        wc = np.prod(np.where(o == 1, f, 1.0 - f), axis=1)
        c = np.clip(i0 + o, 0, res - 1)
        d = np.einsum("ij,ij->i", c + 0.5 - gp, n)
        kept[:, corner] = d > 0.0
        clear[:, corner] = np.where(rise > 1e-4, np.clip(d / np.where(rise > 1e-4, rise, 1.0), 0.0, 1.0), 1.0)
        idx[:, corner] = (c[:, 2] * res + c[:, 1]) * res + c[:, 0]
        w[:, corner] = wc
    plain = w.copy()
    wk = np.where(kept, w * clear, 0.0)
    total = wk.sum(axis=1)
    any_front = kept.any(axis=1)
    out = np.where(any_front[:, None], wk / np.where(total > 0, total, 1.0)[:, None], 0.0)
    # Cells in front but none weighted: the plain read.
    fallback = any_front & (total <= 0)
    out[fallback] = plain[fallback]
    return idx, out


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0], usage=__doc__.split("\n\n")[1].strip())
    ap.add_argument("render")
    ap.add_argument("reference")
    ap.add_argument("out")
    ap.add_argument("--damp", type=float, default=1e-3)
    a = ap.parse_args()

    for name in ("position.exr", "normal.exr", "albedo.exr", "direct.exr", "timings.json"):
        if not os.path.exists(os.path.join(a.render, name)):
            sys.exit(f"cell-floor: {a.render}/{name} is missing (render with --debug gbuffer)")
    t = json.load(open(os.path.join(a.render, "timings.json")))
    vol = t["volume"]
    s = t["settings"]
    if s.get("lookup_basis") != "axes" or not s.get("lookup_in_front") or s.get("dampening") or len(t.get("cascades", [])) > 1:
        sys.exit("cell-floor: models the default lookup only (one volume, --lookup-basis axes, --lookup-in-front on, no dampening)")
    origin = np.array(vol["origin"], dtype=np.float64)
    h = float(vol["cell_size"])
    res = int(vol["resolution"])
    off = float(s["lookup_offset_cells"])

    pos = read_rgb(os.path.join(a.render, "position.exr"))
    nrm = read_rgb(os.path.join(a.render, "normal.exr"))
    alb = read_rgb(os.path.join(a.render, "albedo.exr"))
    ref = read_rgb(os.path.join(a.reference, "indirect.exr"))
    H, W, _ = pos.shape
    if ref.shape[:2] != (H, W):
        sys.exit(f"cell-floor: the reference is {ref.shape[1]}x{ref.shape[0]}, the render {W}x{H}")
    P, N, A, R = (x.reshape(-1, 3) for x in (pos, nrm, alb, ref))
    seen = np.linalg.norm(N, axis=1) > 0.5
    gcell = (P - origin) / h
    tol = 0.01
    inside = seen & (gcell.min(axis=1) >= -tol) & (gcell.max(axis=1) <= res + tol)
    rows = np.nonzero(inside)[0]
    p, n = P[rows], N[rows] / np.linalg.norm(N[rows], axis=1, keepdims=True)
    q = p + n * (off * h)
    idx, w = taps(q, p, n, origin, h, res)
    # Columns: (cell, axis, side) -> cell * 6 + 2 axis + (0 if n_axis >= 0 else 1), the lpv slot
    # order being immaterial to the fit.
    ri, ci, vals = [], [], []
    # The lookup per axis: n_a^2 on the slot of n_a's side, and the first moment's term
    # r = n_a (1 - |n_a|) / 2 on the + slot and -r on the - slot (docs/technique.md 5; linear in
    # the slots before the lookup's clamp at zero, which the model leaves out).
    for axis in range(3):
        na = n[:, axis]
        r = 0.5 * na * (1.0 - np.abs(na))
        for side, coef in ((0, np.where(na >= 0.0, na**2, 0.0) + r), (1, np.where(na < 0.0, na**2, 0.0) - r)):
            for corner in range(8):
                v = w[:, corner] * coef
                keep = v != 0
                ri.append(np.nonzero(keep)[0])
                ci.append(idx[keep, corner] * 6 + 2 * axis + side)
                vals.append(v[keep])
    ri, ci, vals = (np.concatenate(x) for x in (ri, ci, vals))
    axes_path = os.path.join(a.render, "volume_axes.exr")
    if os.path.exists(axes_path):
        # lpv's own volume read by this model against lpv's indirect.exr: the check that the
        # model is lpv's lookup.
        vol_ours = read_rgb(axes_path).reshape(6, res, res, res, 3)
        slots = np.stack([vol_ours[s_].reshape(-1, 3) for s_ in range(6)], axis=1).reshape(-1, 3)
        reread = np.zeros((len(rows), 3))
        np.add.at(reread, ri, vals[:, None] * slots[ci])
        reread = np.maximum(reread, 0.0) * A[rows] / np.pi
        ours = read_rgb(os.path.join(a.render, "indirect.exr")).reshape(-1, 3)[rows]
        y = lambda c: c @ np.array([0.2126, 0.7152, 0.0722])
        diff = np.abs(y(reread) - y(ours))
        print(f"lpv's volume re-read by this model against its indirect.exr: mean |difference| "
              f"{diff.mean() / y(ours).mean():.2e}, largest {diff.max() / y(ours).mean():.2e} of the mean luminance")
    used, ci = np.unique(ci, return_inverse=True)
    out = np.zeros_like(R)
    fitted = np.zeros((res**3 * 6, 3))
    for ch in range(3):
        # Radiance = albedo E / pi: the row's scale is its albedo.
        scale = A[rows, ch] / np.pi
        M = scipy.sparse.csr_matrix((vals * scale[ri], (ri, ci)), shape=(len(rows), len(used)))
        b = R[rows, ch]
        norms = np.sqrt(np.asarray(M.multiply(M).sum(axis=0)).ravel())
        lam = a.damp * norms.mean()
        x, rounds = nonnegative_least_squares(M, b, lam)
        out[rows, ch] = M @ x
        fitted[used, ch] = x
        print(f"channel {'RGB'[ch]}: {len(rows)} pixels, {len(used)} slots, residual "
              f"{np.linalg.norm(M @ x - b) / np.linalg.norm(b):.4f} of the reference's norm ({rounds} rounds)")
    os.makedirs(a.out, exist_ok=True)
    write_rgb(os.path.join(a.out, "indirect.exr"), out.reshape(H, W, 3))
    # The fitted slots in lpv's layout of volume_axes.exr (0 where no pixel reads a slot).
    layout = fitted.reshape(res**3, 6, 3).transpose(1, 0, 2).reshape(6 * res * res, res, 3)
    write_rgb(os.path.join(a.out, "volume_axes.exr"), layout)
    shutil.copy(os.path.join(a.render, "direct.exr"), os.path.join(a.out, "direct.exr"))
    shutil.copy(os.path.join(a.render, "timings.json"), os.path.join(a.out, "timings.json"))
    print(f"wrote {a.out}/indirect.exr (the {res}-cell floor), volume_axes.exr, and direct.exr and timings.json from {a.render}")


if __name__ == "__main__":
    main()
