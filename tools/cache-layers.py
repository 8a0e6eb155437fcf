#!/usr/bin/env python3
"""A cached light's light on a receiver plane, layer by layer (issue 23, part 8): the 1D model
behind docs/results.md's "Where a small cached light's light goes: the read".

An open plane receives from a point light of range R (KHR window W = 1 - (r/R)^4) at depth d
below it the flux Phi(d) = 2 pi I int_{d/R}^1 (1 - (d / (mu R))^4) dmu (plane flux, normalised
here to 2 pi I = 1; none above the light, none past the range). The irradiance-by-axis slot a
plane perpendicular to an axis reads is the trilinear read of the cells; over a whole plane the
lateral weights sum out, so the plane's flux is the read of the layer sums along the axis: the
model is exact for infinite axis-aligned planes, and a cell is 1. Layer sums:

- box: what `lpv.lights` caches (docs/technique.md 1c): the cell's mean of the field, so a layer
  holds the mean of Phi over its thickness;
- fit: the layer sums that best give every receiver plane within the light's reach (depths from
  -R - 1.5 to R + 1.5 cells, 0 where no light arrives) its flux through the read, non-negative
  least squares: what a projection fitted to the read could at best reach with one volume.

Reads: `lpv.apply`'s default (half a cell in front of the surface, the cells in front of its
plane only, weights renormalised) and the plain read at the surface. Printed: the flux of the
receiver at depth R / 2 (where `lpv bench-lights` puts its lights) over the exact flux, mean and
range over random placements of the light in its cell. Needs numpy.

    python3 tools/cache-layers.py [--placements N]
"""
import argparse

import numpy as np


def plane_flux(d, radius):
    if d <= 0.0 or d >= radius:
        return 0.0
    mu = np.linspace(d / radius, 1.0, 801)
    return np.trapezoid(1.0 - (d / (mu * radius)) ** 4, mu)


def read_weights(y, centres, offset, in_front):
    """The read's weights of the layers for a receiver plane at height y (normal +y)."""
    w = np.maximum(0.0, 1.0 - np.abs(y + offset - centres))
    if in_front:
        kept = w * (centres > y)
        if 0.0 < kept.sum() < w.sum() - 1e-9:
            w = kept / kept.sum()
    return w


def box_layers(radius, centres, n=4000):
    """Each layer's mean of the plane flux over its thickness (the light at height 0)."""
    ys = -radius + (np.arange(n) + 0.5) * radius / n
    layers = np.zeros(len(centres))
    for y in ys:
        layers[np.argmin(np.abs(y - centres))] += plane_flux(-y, radius) * radius / n
    return layers


def nnls(a, b, sweeps=4000):
    """min |a x - b| with x >= 0, by projected coordinate descent on the normal equations."""
    g, c = a.T @ a, a.T @ b
    x = np.zeros(a.shape[1])
    for _ in range(sweeps):
        for j in range(len(x)):
            if g[j, j] > 0.0:
                x[j] = max(0.0, x[j] - (g[j] @ x - c[j]) / g[j, j])
    return x


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--placements", type=int, default=24)
    args = ap.parse_args()
    rng = np.random.default_rng(0)
    print("| range (cells) | read | box: mean | lowest | highest | fit: mean | lowest | highest |")
    print("|---:|---|---:|---:|---:|---:|---:|---:|")
    for radius in (1.0, 2.0):
        for offset, in_front, name in ((0.5, True, "default (half a cell in front)"), (0.0, False, "at the surface")):
            box, fit = [], []
            for _ in range(args.placements):
                centres = np.arange(-5, 6) + 0.5 + rng.uniform()
                ys = np.linspace(-radius - 1.5, radius + 1.5, 241)
                a = np.array([read_weights(y, centres, offset, in_front) for y in ys])
                b = np.array([plane_flux(-y, radius) for y in ys])
                at = read_weights(-0.5 * radius, centres, offset, in_front)
                exact = plane_flux(0.5 * radius, radius)
                box.append(at @ box_layers(radius, centres) / exact)
                fit.append(at @ nnls(a, b) / exact)
            row = [f"{v:.3f}" for s in (box, fit) for v in (np.mean(s), min(s), max(s))]
            print(f"| {radius:g} | {name} | " + " | ".join(row) + " |")


if __name__ == "__main__":
    main()
