#!/usr/bin/env python3
"""Path-traced reference images of an `lpv export` folder, with Mitsuba 3.

Writes, like shared/scenes/cornell_sun/reference/:
  direct.exr    direct radiance (lights only), RGB float32, W m^-2 sr^-1
  indirect.exr  exactly one diffuse bounce: max_depth 3 minus max_depth 2, same seeds
  mask.exr      coverage (Y): the fraction of each pixel's samples that hit geometry
  mask.png      255 where coverage >= 0.999
  meta.json     sample counts, seeds, timings, means

Usage (see tools/reference/README.md):
  lpv export SCENE [--camera N | --eye ... --target ...] [--sun ...] --out DIR
  python3 tools/reference/render_reference.py DIR --width 256 --height 256 --spp 4096 --out REF
"""

import argparse
import json
import os
import sys
import time


def load_mitsuba():
    try:
        import mitsuba as mi
    except ImportError:
        sys.exit("error: mitsuba is not installed (pip install mitsuba)")
    for variant in ("llvm_ad_rgb", "scalar_rgb"):
        try:
            mi.set_variant(variant)
            return mi, variant
        except Exception:  # the LLVM variant needs libLLVM (DRJIT_LIBLLVM_PATH)
            continue
    sys.exit("error: no usable Mitsuba variant (llvm_ad_rgb needs libLLVM: set DRJIT_LIBLLVM_PATH)")


def gltf_spot_falloff(mi, inner_deg, outer_deg, n=1024):
    """glTF's spot falloff over a Mitsuba spot's projected-texture plane (see the spot above)."""
    import numpy as np
    ci, co = np.cos(np.radians(inner_deg)), np.cos(np.radians(outer_deg))
    tan = np.tan(np.radians(outer_deg))
    c = (np.arange(n) + 0.5) / n * 2.0 - 1.0
    x, y = np.meshgrid(c * tan, c * tan)
    cos = 1.0 / np.sqrt(1.0 + x * x + y * y)
    t = np.clip((cos - co) / max(ci - co, 0.001), 0.0, 1.0)
    return mi.Bitmap(np.ascontiguousarray((t * t)[:, :, None].astype(np.float32)))


def scene_dict(mi, folder, desc, width, height, seed_offset=0, coverage=False, skip=()):
    cam = desc["camera"]
    sensor = {
        "type": "perspective",
        "fov": cam["yfov_deg"],
        "fov_axis": "y",
        "to_world": mi.ScalarTransform4f().look_at(origin=cam["eye"], target=cam["target"], up=cam["up"]),
        "film": {"type": "hdrfilm", "width": width, "height": height, "rfilter": {"type": "box"}, "pixel_format": "rgb"},
        "sampler": {"type": "independent", "seed": seed_offset},
    }
    d = {"type": "scene", "sensor": sensor}
    for i, mesh in enumerate(desc["meshes"]):
        if mesh.get("name") in skip:
            continue
        mat = desc["materials"][mesh["material"]]
        if mat["texture"]:
            reflectance = {"type": "bitmap", "filename": os.path.join(folder, mat["texture"]), "raw": False}
        else:
            reflectance = {"type": "rgb", "value": mat["albedo"]}
        bsdf = {"type": "diffuse", "reflectance": reflectance}
        if mat["texture"] and any(a != 1.0 for a in mat["albedo"]):
            # baseColorFactor x texture: Mitsuba has no texture product, so scale the texture.
            sys.exit(f"error: material {mat['name']} has both a texture and a colour factor; not supported")
        if mat["double_sided"]:
            bsdf = {"type": "twosided", "bsdf": bsdf}
        if mat["mask"]:
            bsdf = {"type": "mask", "opacity": {"type": "bitmap", "filename": os.path.join(folder, mat["mask"]), "raw": True}, "bsdf": bsdf}
        shape = {"type": "ply", "filename": os.path.join(folder, mesh["file"]), "bsdf": bsdf, "face_normals": False}
        if coverage:
            # Every surface emits radiance 1 and nothing else is lit: a pixel's value is the
            # fraction of its samples that hit geometry.
            shape = {"type": "ply", "filename": os.path.join(folder, mesh["file"]),
                     "bsdf": {"type": "diffuse", "reflectance": {"type": "rgb", "value": 0.0}},
                     "emitter": {"type": "area", "radiance": {"type": "rgb", "value": 1.0}}}
            if mat["mask"]:
                shape["bsdf"] = {"type": "mask", "opacity": {"type": "bitmap", "filename": os.path.join(folder, mat["mask"]), "raw": True}, "bsdf": shape["bsdf"]}
        d[f"shape_{i}"] = shape
    if not coverage:
        for i, light in enumerate(desc["lights"]):
            if light.get("range") is not None:
                sys.exit(f"error: light {i} has a range ({light['range']} m); Mitsuba has no range window")
            if light["type"] == "directional":
                d[f"light_{i}"] = {"type": "directional", "direction": light["direction"], "irradiance": {"type": "rgb", "value": light["irradiance"]}}
            elif light["type"] == "point":
                d[f"light_{i}"] = {"type": "point", "position": light["position"], "intensity": {"type": "rgb", "value": light["intensity"]}}
            elif light["type"] == "spot":
                # Mitsuba's own falloff between beam_width and cutoff_angle is linear in the angle,
                # glTF's (KHR_lights_punctual) the square of a linear ramp in the cosine, which
                # differ by a few percent of a spot's power. So the spot's beam is flat out to the
                # outer cone (beam_width = cutoff_angle) and glTF's falloff is its projected
                # texture: Mitsuba looks a direction (x, y, z) up at
                # uv = 0.5 + 0.5 (x, y) / (z tan(cutoff)), where cos = 1 / sqrt(1 + |2 uv - 1|^2 tan^2).
                pos, axis = light["position"], light["direction"]
                target = [pos[k] + axis[k] for k in range(3)]
                d[f"light_{i}"] = {
                    "type": "spot",
                    "to_world": mi.ScalarTransform4f().look_at(origin=pos, target=target, up=[0, 1, 0] if abs(axis[1]) < 0.99 else [1, 0, 0]),
                    "intensity": {"type": "rgb", "value": light["intensity"]},
                    "cutoff_angle": light["outer_cone_deg"],
                    "beam_width": light["outer_cone_deg"],
                    "texture": {
                        "type": "bitmap",
                        "bitmap": gltf_spot_falloff(mi, light["inner_cone_deg"], light["outer_cone_deg"]),
                        "raw": True,
                        "filter_type": "bilinear",
                    },
                }
    return d


def render(mi, d, depth, spp, passes, seed_base, hide_emitters=True):
    import numpy as np
    d = dict(d)
    d["integrator"] = {"type": "path", "max_depth": depth, "hide_emitters": hide_emitters}
    scene = mi.load_dict(d)
    acc = None
    for p in range(passes):
        img = np.array(mi.render(scene, spp=spp // passes, seed=seed_base + p), dtype=np.float64)
        acc = img if acc is None else acc + img
    return acc / passes


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("scene", help="folder written by `lpv export`")
    ap.add_argument("--width", type=int, default=256)
    ap.add_argument("--height", type=int, default=256)
    ap.add_argument("--spp", type=int, default=4096, help="samples per pixel (split over --passes)")
    ap.add_argument("--passes", type=int, default=8)
    ap.add_argument("--out", required=True)
    ap.add_argument("--skip-mesh", action="append", default=[], metavar="NAME",
                    help="leave out a mesh: lpv culls single-sided back faces for the camera, Mitsuba cannot")
    a = ap.parse_args()
    import numpy as np
    mi, variant = load_mitsuba()
    with open(os.path.join(a.scene, "scene.json")) as f:
        desc = json.load(f)
    os.makedirs(a.out, exist_ok=True)
    t0 = time.time()
    d = scene_dict(mi, a.scene, desc, a.width, a.height, skip=set(a.skip_mesh))
    direct = render(mi, d, 2, a.spp, a.passes, 0)
    t1 = time.time()
    one = render(mi, d, 3, a.spp, a.passes, 0)
    indirect = np.maximum(one - direct, 0.0)
    t2 = time.time()
    cov = render(mi, scene_dict(mi, a.scene, desc, a.width, a.height, coverage=True, skip=set(a.skip_mesh)), 1, max(64, a.spp // 16), 1, 0, hide_emitters=False)
    coverage = cov[..., 1]
    mi.Bitmap(direct.astype(np.float32)).write(os.path.join(a.out, "direct.exr"))
    mi.Bitmap(indirect.astype(np.float32)).write(os.path.join(a.out, "indirect.exr"))
    mi.Bitmap(coverage.astype(np.float32)[..., None], mi.Bitmap.PixelFormat.Y).write(os.path.join(a.out, "mask.exr"))
    mask = ((coverage >= 0.999) * 255).astype(np.uint8)
    mi.Bitmap(mask[..., None], mi.Bitmap.PixelFormat.Y).write(os.path.join(a.out, "mask.png"))
    lum = lambda x: 0.2126 * x[..., 0] + 0.7152 * x[..., 1] + 0.0722 * x[..., 2]
    m = mask > 0
    meta = {
        "scene": desc.get("scene"),
        "width": a.width,
        "height": a.height,
        "spp": a.spp,
        "passes": a.passes,
        "skipped_meshes": a.skip_mesh,
        "variant": variant,
        "mitsuba": mi.__version__,
        "integrator": {"type": "path", "direct": "max_depth=2", "onebounce": "max_depth=3",
                       "indirect": "onebounce - direct, same seeds, clamped at 0"},
        "time_s": {"direct": t1 - t0, "onebounce": t2 - t1},
        "mask": {"pixels": int(m.sum()), "of": int(m.size), "rule": "coverage >= 0.999"},
        "direct": {"mean_lum": float(lum(direct)[m].mean()) if m.any() else 0.0},
        "indirect": {"mean_lum": float(lum(indirect)[m].mean()) if m.any() else 0.0},
    }
    with open(os.path.join(a.out, "meta.json"), "w") as f:
        json.dump(meta, f, indent=1)
    print(f"wrote {a.out}: direct, indirect, mask ({meta['mask']['pixels']} pixels) in {t2 - t0:.0f} s")


if __name__ == "__main__":
    main()
