#!/usr/bin/env python3
"""How much of a small cached light's light reaches a floor through the volume (issue 23, part 8).

A point light of range R cells (KHR_lights_punctual window W = 1 - (r/R)^4) hangs R/2 above a
floor, as `lpv bench-lights` places its lights. Each cell holds what `lpv.lights` caches (docs/
technique.md 1c): the box average of the light's field, I W(r) / r^2 Y(w), here by Monte Carlo
over the ball (r uniform, weight W; the volume element's r^2 cancels the inverse square). The
floor reads it as `lpv.apply` does: two-band irradiance of the trilinear read at `offset` cells
above the floor, all eight cells or only those whose centres lie above the floor (the lookup in
front, weights renormalised), clamped at zero. Printed: the flux the floor receives within the
light's range over the exact flux, int I W a / r^3 dA, mean and range over random placements of
the grid (the light's place within its cell). Needs numpy.

    python3 tools/cache-nearfield.py [--placements N]
"""
import argparse

import numpy as np

SH_C0 = 0.28209479177387814
SH_C1 = 0.4886025119029199
LOBE_C0 = 0.886226925452758
LOBE_C1 = 1.0233267079464885


def cached_cells(rng, light, radius, lo, samples):
    """The cells' box averages (cell size 1) of the light's two-band field, by cell index."""
    w = rng.normal(size=(samples, 3))
    w /= np.linalg.norm(w, axis=1)[:, None]
    r = rng.uniform(0.0, radius, samples)
    weight = 4.0 * np.pi * radius * (1.0 - (r / radius) ** 4) / samples
    cell = np.floor(light + w * r[:, None] - lo).astype(int)
    y = np.stack([np.full(samples, SH_C0), SH_C1 * w[:, 1], SH_C1 * w[:, 2], SH_C1 * w[:, 0]], 1)
    out = {}
    keys = (cell[:, 0] + 64) * 16384 + (cell[:, 1] + 64) * 128 + (cell[:, 2] + 64)
    for k in np.unique(keys):
        m = keys == k
        out[tuple(cell[m][0])] = (y[m] * weight[m][:, None]).sum(0)
    return out


def floor_irradiance(cells, lo, x, offset, in_front):
    """Irradiance on the floor (normal +z) at x from the cells, read `offset` cells above it."""
    t = x + np.array([0.0, 0.0, offset]) - lo - 0.5
    i0 = np.floor(t)
    f = t - i0
    acc, total = np.zeros(4), 0.0
    for o in np.ndindex(2, 2, 2):
        o = np.array(o)
        c = i0 + o
        weight = np.prod(np.where(o == 1, f, 1.0 - f))
        if in_front and c[2] + 0.5 + lo[2] - x[2] <= 0.0:
            continue
        acc += weight * cells.get(tuple(c.astype(int)), np.zeros(4))
        total += weight
    if in_front and 0.0 < total < 1.0:
        acc /= total
    # Light reaching the floor travels along -z: the lobe about -n.
    return max(acc[0] * LOBE_C0 - LOBE_C1 * acc[2], 0.0)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--placements", type=int, default=8)
    ap.add_argument("--samples", type=int, default=200000)
    args = ap.parse_args()
    rng = np.random.default_rng(0)
    print("| range (cells) | offset (cells) | lookup | floor's flux / exact: mean | lowest | highest |")
    print("|---:|---:|---|---:|---:|---:|")
    for radius in (1.0, 2.0):
        for offset, in_front in ((0.5, True), (0.5, False), (0.25, False), (0.0, False)):
            ratios = []
            for _ in range(args.placements):
                lo = -rng.uniform(0.0, 1.0, 3)
                a = 0.5 * radius
                cells = cached_cells(rng, np.array([0.0, 0.0, a]), radius, lo, args.samples)
                xs = np.linspace(-radius, radius, 40)
                exact = got = 0.0
                for x in xs:
                    for y in xs:
                        r = np.sqrt(x * x + y * y + a * a)
                        if r >= radius:
                            continue
                        exact += (1.0 - (r / radius) ** 4) * a / r**3
                        got += floor_irradiance(cells, lo, np.array([x, y, 0.0]), offset, in_front)
                ratios.append(got / exact)
            rule = "in front" if in_front else "all eight"
            print(f"| {radius:g} | {offset:g} | {rule} | {np.mean(ratios):.3f} | {min(ratios):.3f} | {max(ratios):.3f} |")


if __name__ == "__main__":
    main()
