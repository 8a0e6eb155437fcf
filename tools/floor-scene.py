#!/usr/bin/env python3
"""An open floor for `lpv bench-lights`: a 2 m x 2 m grey (albedo 0.8) quad at y = 0, seen from
1.6 m up and 1.6 m back at 45 degrees, with nothing else near it, so that a cached light's error
is the volume's alone (no walls on the volume's faces, no corners). `--fraction F` puts the floor
F of a cell above a cell boundary of the fitted 32^3 volume (cell 2 m / 32 = 0.0625 m) by adding
a 1 cm triangle out of view at the height that moves the scene's bounds (the volume is centred
on them). Writes one self-contained .gltf (the buffer inline).

    python3 tools/floor-scene.py OUT.gltf [--fraction F]
"""
import argparse
import base64
import json
import struct

CELLS = 32
EXTENT = 2.0


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("out")
    ap.add_argument("--fraction", type=float, default=0.0, help="the floor's place in its cell, 0 to 1")
    args = ap.parse_args()
    if not 0.0 <= args.fraction < 1.0:
        ap.error(f"--fraction {args.fraction} is out of range (0 to below 1)")
    h = EXTENT / CELLS
    # The volume's origin is centre - 1 m; with the marker at height H the centre is H / 2, so
    # the floor lies (1 - H / 2) / h cells above the origin: fraction f needs H = 2 h (1 - f) mod 2h.
    marker = (2.0 * h * (1.0 - args.fraction)) % (2.0 * h)
    pos = [-1, 0, -1, 1, 0, -1, 1, 0, 1, -1, 0, 1]
    nrm = [0, 1, 0] * 4
    idx = [0, 2, 1, 0, 3, 2]
    tri = [0.99, marker, -0.99, 1.0, marker, -0.99, 1.0, marker, -1.0]
    blob = struct.pack("12f", *pos) + struct.pack("12f", *nrm) + struct.pack("6H", *idx) + b"\0" * 4
    blob += struct.pack("9f", *tri) + struct.pack("9f", *([0, 1, 0] * 3))
    prims = [{"attributes": {"POSITION": 0, "NORMAL": 1}, "indices": 2, "material": 0}]
    if marker > 0.0:
        prims.append({"attributes": {"POSITION": 3, "NORMAL": 4}, "material": 0})
    gltf = {
        "asset": {"version": "2.0", "generator": "lpv tools/floor-scene.py"},
        "scene": 0,
        "scenes": [{"nodes": [0, 1]}],
        "nodes": [{"mesh": 0}, {"camera": 0, "translation": [0, 1.6, 1.6], "rotation": [-0.3826834, 0, 0, 0.9238795]}],
        "cameras": [{"type": "perspective", "perspective": {"yfov": 0.9, "znear": 0.05, "zfar": 20, "aspectRatio": 16 / 9}}],
        "meshes": [{"primitives": prims}],
        "materials": [{"pbrMetallicRoughness": {"baseColorFactor": [0.8, 0.8, 0.8, 1], "metallicFactor": 0}}],
        "buffers": [{"byteLength": len(blob), "uri": "data:application/octet-stream;base64," + base64.b64encode(blob).decode()}],
        "bufferViews": [
            {"buffer": 0, "byteOffset": 0, "byteLength": 48},
            {"buffer": 0, "byteOffset": 48, "byteLength": 48},
            {"buffer": 0, "byteOffset": 96, "byteLength": 12},
            {"buffer": 0, "byteOffset": 112, "byteLength": 36},
            {"buffer": 0, "byteOffset": 148, "byteLength": 36},
        ],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": 4, "type": "VEC3", "min": [-1, 0, -1], "max": [1, 0, 1]},
            {"bufferView": 1, "componentType": 5126, "count": 4, "type": "VEC3"},
            {"bufferView": 2, "componentType": 5123, "count": 6, "type": "SCALAR"},
            {"bufferView": 3, "componentType": 5126, "count": 3, "type": "VEC3", "min": [0.99, marker, -1.0], "max": [1.0, marker, -0.99]},
            {"bufferView": 4, "componentType": 5126, "count": 3, "type": "VEC3"},
        ],
    }
    with open(args.out, "w") as f:
        json.dump(gltf, f)


if __name__ == "__main__":
    main()
