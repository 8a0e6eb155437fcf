#!/usr/bin/env python3
"""Writes roof_room.gltf: a held-out test scene (issue 23, part 5) that no default was fitted to.

A room 6 m x 3 m x 4 m, lit only by a sun through a 2 m x 1 m opening in its roof, with a
low box and a tall pillar; walls of different albedos (a red-brown left wall, a blue right
wall, white back and front), a warm grey floor. The camera stands by the front wall, looking
across the room at the sunlit patch and the shaded corner behind the pillar.

Every surface is a double-sided quad without thickness. The floor and the ceiling are 3 x 3
grids of quads (the ceiling without its middle one: the opening) and each wall three quads,
all on the same cuts, so that surfaces meet on shared vertices: no camera inside sees the
background through a seam, and nothing reaches outside the room.

Run from the repository root: python3 tools/reference/scenes/make_roof_room.py [--turned]
The file it writes is committed beside it; run again only to change the scene.

--turned writes roof_room_turned.gltf instead: the same room with the box turned 25 degrees
and the pillar 40 degrees about their vertical axes (issue 23: a held-out scene whose surfaces
do not all face along the volume's axes; the built-in boxes' 17-degree blocks were the only
such surfaces the lookup was tried on).
"""

import base64
import json
import math
import os
import struct
import sys

W, H, D = 6.0, 3.0, 4.0  # x, y (up), z
HOLE_X = (2.0, 4.0)
HOLE_Z = (1.5, 2.5)

MATERIALS = {
    "floor": (0.60, 0.55, 0.50),
    "ceiling": (0.80, 0.80, 0.80),
    "white_wall": (0.75, 0.75, 0.75),
    "left_wall": (0.65, 0.30, 0.22),
    "right_wall": (0.22, 0.32, 0.65),
    "box": (0.70, 0.70, 0.70),
    "pillar": (0.55, 0.60, 0.45),
}


def quad(origin, du, dv):
    """Two triangles spanning origin, origin + du, origin + du + dv, origin + dv; normal du x dv."""
    o = origin
    p = [o, add(o, du), add(add(o, du), dv), add(o, dv)]
    n = normalize(cross(du, dv))
    return p, n


def add(a, b):
    return tuple(x + y for x, y in zip(a, b))


def cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def normalize(a):
    length = math.sqrt(sum(x * x for x in a))
    return tuple(x / length for x in a)


def box_quads(lo, hi, turn_deg=0.0):
    """The five visible faces of a box standing on the floor (no bottom), outward normals,
    turned by turn_deg about the vertical through its centre."""
    (x0, y0, z0), (x1, y1, z1) = lo, hi
    sx, sy, sz = x1 - x0, y1 - y0, z1 - z0
    quads = [
        quad((x0, y1, z0), (0, 0, sz), (sx, 0, 0)),  # top, +y
        quad((x0, y0, z1), (sx, 0, 0), (0, sy, 0)),  # front, +z
        quad((x1, y0, z0), (-sx, 0, 0), (0, sy, 0)),  # back, -z
        quad((x1, y0, z1), (0, 0, -sz), (0, sy, 0)),  # right, +x
        quad((x0, y0, z0), (0, 0, sz), (0, sy, 0)),  # left, -x
    ]
    c, s = math.cos(math.radians(turn_deg)), math.sin(math.radians(turn_deg))
    cx, cz = (x0 + x1) / 2, (z0 + z1) / 2

    def turn(v, about=True):
        x, y, z = v
        if about:
            x, z = x - cx, z - cz
        x, z = c * x + s * z, -s * x + c * z
        return (x + cx, y, z + cz) if about else (x, y, z)

    return [([turn(v) for v in p], turn(n, about=False)) for p, n in quads]


def meshes(turned=False):
    out = {}
    # One set of cuts for every surface, so that where two surfaces meet they share the edge's
    # vertices (no T-junction: the rasterizer leaves no pixel of the seam uncovered) and nothing
    # reaches outside the room (a strip outside, lit by the sun, would leak into the corner
    # through the shadow map's filter).
    xs = [0.0, HOLE_X[0], HOLE_X[1], W]
    zs = [0.0, HOLE_Z[0], HOLE_Z[1], D]
    cells = [(i, j) for i in range(3) for j in range(3)]
    # Floor facing up; the ceiling facing down without its middle quad: the opening.
    out["floor"] = [quad((xs[i], 0, zs[j]), (0, 0, zs[j + 1] - zs[j]), (xs[i + 1] - xs[i], 0, 0)) for i, j in cells]
    out["ceiling"] = [
        quad((xs[i], H, zs[j]), (xs[i + 1] - xs[i], 0, 0), (0, 0, zs[j + 1] - zs[j])) for i, j in cells if (i, j) != (1, 1)
    ]
    # Walls facing in, each in three quads along its length.
    up = (0, H, 0)
    out["white_wall"] = [quad((xs[i], 0, 0), (xs[i + 1] - xs[i], 0, 0), up) for i in range(3)]  # z = 0, +z
    out["white_wall"] += [quad((xs[i + 1], 0, D), (xs[i] - xs[i + 1], 0, 0), up) for i in range(3)]  # z = D, -z
    out["left_wall"] = [quad((0, 0, zs[j + 1]), (0, 0, zs[j] - zs[j + 1]), up) for j in range(3)]  # x = 0, +x
    out["right_wall"] = [quad((W, 0, zs[j]), (0, 0, zs[j + 1] - zs[j]), up) for j in range(3)]  # x = W, -x
    # Furniture standing on the floor (its bottom 1 cm below, into the floor).
    out["box"] = box_quads((0.8, -0.01, 2.5), (2.0, 0.9, 3.4), 25.0 if turned else 0.0)
    out["pillar"] = box_quads((4.3, -0.01, 0.6), (5.0, 2.2, 1.3), 40.0 if turned else 0.0)
    return out


def look_at_quaternion(eye, target):
    """The rotation taking glTF's camera axes (looking along -z, y up) to look from eye at target."""
    f = normalize(tuple(t - e for t, e in zip(target, eye)))
    r = normalize(cross(f, (0.0, 1.0, 0.0)))
    u = cross(r, f)
    # Columns: r, u, -f.
    m = [[r[0], u[0], -f[0]], [r[1], u[1], -f[1]], [r[2], u[2], -f[2]]]
    tr = m[0][0] + m[1][1] + m[2][2]
    if tr > 0:
        s = math.sqrt(tr + 1.0) * 2
        return [(m[2][1] - m[1][2]) / s, (m[0][2] - m[2][0]) / s, (m[1][0] - m[0][1]) / s, 0.25 * s]
    i = max(range(3), key=lambda k: m[k][k])
    j, k = (i + 1) % 3, (i + 2) % 3
    s = math.sqrt(1.0 + m[i][i] - m[j][j] - m[k][k]) * 2
    q = [0.0, 0.0, 0.0, (m[k][j] - m[j][k]) / s]
    q[i] = 0.25 * s
    q[j] = (m[j][i] + m[i][j]) / s
    q[k] = (m[k][i] + m[i][k]) / s
    return q


def sun_quaternion(azimuth_deg, elevation_deg):
    """A directional light's node rotation: its -z axis along the direction the light travels,
    from a sun at the azimuth (degrees from +x towards +z) and elevation given."""
    a, e = math.radians(azimuth_deg), math.radians(elevation_deg)
    towards_sun = (math.cos(e) * math.cos(a), math.sin(e), math.cos(e) * math.sin(a))
    return look_at_quaternion((0, 0, 0), tuple(-x for x in towards_sun))


def main():
    turned = "--turned" in sys.argv[1:]
    blob = bytearray()
    views, accessors, gl_meshes, nodes, materials = [], [], [], [], []
    names = list(MATERIALS)
    for name in names:
        r, g, b = MATERIALS[name]
        materials.append({"name": name, "doubleSided": True,
                          "pbrMetallicRoughness": {"baseColorFactor": [r, g, b, 1.0], "metallicFactor": 0.0,
                                                   "roughnessFactor": 1.0}})
    for index, (name, quads) in enumerate(meshes(turned).items()):
        pos, nrm, idx = [], [], []
        for p, n in quads:
            base = len(pos)
            pos += p
            nrm += [n] * 4
            idx += [base, base + 1, base + 2, base, base + 2, base + 3]
        lo = [min(v[c] for v in pos) for c in range(3)]
        hi = [max(v[c] for v in pos) for c in range(3)]
        for data, kind, count, extra in [
            (b"".join(struct.pack("<3f", *v) for v in pos), "VEC3", len(pos), {"min": lo, "max": hi}),
            (b"".join(struct.pack("<3f", *v) for v in nrm), "VEC3", len(nrm), {}),
            (b"".join(struct.pack("<I", i) for i in idx), "SCALAR", len(idx), {}),
        ]:
            views.append({"buffer": 0, "byteOffset": len(blob), "byteLength": len(data)})
            blob += data
            accessors.append({"bufferView": len(views) - 1, "componentType": 5125 if kind == "SCALAR" else 5126,
                              "count": count, "type": kind, **extra})
        a = len(accessors) - 3
        gl_meshes.append({"name": name, "primitives": [
            {"attributes": {"POSITION": a, "NORMAL": a + 1}, "indices": a + 2, "material": names.index(name)}]})
        nodes.append({"name": name, "mesh": index})
    eye, target = (5.4, 1.6, 3.6), (1.2, 0.9, 0.6)
    nodes.append({"name": "camera", "camera": 0, "translation": list(eye),
                  "rotation": look_at_quaternion(eye, target)})
    nodes.append({"name": "sun", "rotation": sun_quaternion(20.0, 58.0),
                  "extensions": {"KHR_lights_punctual": {"light": 0}}})
    doc = {
        "asset": {"version": "2.0", "generator": "lpv tools/reference/scenes/make_roof_room.py"},
        "extensionsUsed": ["KHR_lights_punctual"],
        "extensions": {"KHR_lights_punctual": {"lights": [
            {"name": "sun", "type": "directional", "color": [1.0, 1.0, 1.0], "intensity": 10.0}]}},
        "scene": 0,
        "scenes": [{"name": "roof_room", "nodes": list(range(len(nodes)))}],
        "nodes": nodes,
        "meshes": gl_meshes,
        "materials": materials,
        "cameras": [{"name": "camera", "type": "perspective", "perspective": {"yfov": math.radians(70.0), "znear": 0.01}}],
        "accessors": accessors,
        "bufferViews": views,
        "buffers": [{"byteLength": len(blob),
                     "uri": "data:application/octet-stream;base64," + base64.b64encode(bytes(blob)).decode()}],
    }
    name = "roof_room_turned.gltf" if turned else "roof_room.gltf"
    path = os.path.join(os.path.dirname(os.path.abspath(__file__)), name)
    with open(path, "w") as f:
        json.dump(doc, f, indent=1)
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
