#!/usr/bin/env bash
# Where the bounce light is lost and where it piles up (issue 10), all in one run:
#  1. transport alone, on the CPU reference: one VPL in an empty volume, the irradiance the
#     propagated volume gives at distance r over the VPL's own (examples/reach.rs), for both
#     schemes and for a trial of two grid levels, and the power a square of cells facing it
#     receives, the propagation against the sweep;
#  2. the built-in cornell box at 320x180 against tools/reference/cornell: mean indirect
#     luminance per fifth of the width (the box spans the middle three), energy and relative MAE,
#     for the defaults (the sweep transport) and its bins, and for the propagation transport
#     with the variants that separate transport (iterations, finer grids, the scheme),
#     occlusion, dampening and the VPL shifts;
#  3. cornell_sun at 256x256 and the atrium's shaded gallery (camera 1) at 320x180 against their
#     references, and the thin-wall leak, for the same variants.
# Prints Markdown tables. With --images, also writes docs/images/reach_*.png: the built-in cornell
# box's indirect light at 320x180 (one exposure for all, the path tracer's beside them) for the
# defaults and the propagation transport.
# Usage: tools/reach.sh [--no-transport] [--images]
set -euo pipefail
cd "$(dirname "$0")/.."
. scripts/vulkan-env.sh
transport=1
images=0
while [ $# -gt 0 ]; do
    case $1 in
        --no-transport) transport=0; shift ;;
        --images) images=1; shift ;;
        *) echo "usage: tools/reach.sh [--no-transport] [--images]" >&2; exit 2 ;;
    esac
done
sun=../shared/scenes/cornell_sun
[ -f "$sun/scene.gltf" ] || { echo "error: $sun/scene.gltf not found (shared/ beside the repository)" >&2; exit 1; }
cargo build --release --quiet -p lpv-cli
cargo build --release --quiet -p lpv --example reach
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
# Copies, so that rebuilding during the run does not change the binaries under it.
cp target/release/lpv "$out/lpv"
cp target/release/examples/reach "$out/reach"
lpv=$out/lpv

if [ "$transport" = 1 ]; then
    echo "## Transport alone (CPU reference, 1 m cells, one VPL of normal +x)"
    for scheme in six five; do
        echo
        "$out/reach" "$scheme"
    done
    # The power a square of cells facing the VPL receives, propagation against the sweep.
    echo
    "$out/reach" squares
    # A two-level trial: fine steps, then the light in flight continued on a 2x coarser grid.
    for k in "16 48" "32 32"; do
        echo
        read -r -a kk <<< "$k"
        "$out/reach" cascade "${kk[@]}"
    done
    echo
fi

rows=(
    "defaults (sweep, 4 bins per face side, lookup half a cell out)|"
    "--sweep-bins 2|--sweep-bins 2"
    "--sweep-bins 6|--sweep-bins 6"
    "--lookup-offset 0|--lookup-offset 0"
    "--lookup-offset 1|--lookup-offset 1"
    "sweep, --occlusion-model squared-cosine|--occlusion-model squared-cosine"
    "sweep, --dampening off|--dampening off"
    "sweep, --light-shift 0|--light-shift 0"
    "sweep, --occlusion off|--occlusion off"
    "--transport propagation|--transport propagation"
    "propagation, --lookup-offset 0 (the previous default)|--transport propagation --lookup-offset 0"
    "the same, --occlusion-model squared-cosine|--transport propagation --lookup-offset 0 --occlusion-model squared-cosine"
    "the same, --iterations 64|--transport propagation --lookup-offset 0 --iterations 64"
    "the same, --iterations 256|--transport propagation --lookup-offset 0 --iterations 256"
    "the same, --grid 64 (64 iterations)|--transport propagation --lookup-offset 0 --grid 64"
    "the same, --propagation five|--transport propagation --lookup-offset 0 --propagation five"
    "the same, --occlusion off|--transport propagation --lookup-offset 0 --occlusion off"
    "the same, --light-shift 0|--transport propagation --lookup-offset 0 --light-shift 0"
    "--preset paper|--preset paper"
)
echo "## Scenes against their references"
echo
echo "| settings | cornell fifths 2, 3, 4 (ratio to the path tracer) | cornell energy | MAE | cornell_sun energy | MAE | on lit | atrium gallery energy | MAE | thin-wall leak | propagate + apply (ms, cornell_sun, median of 3) |"
echo "|---|---|---|---|---|---|---|---|---|---|---|"
for row in "${rows[@]}"; do
    name=${row%%|*}
    read -r -a args <<< "${row#*|}"
    "$lpv" render cornell --width 320 --height 180 --frames 1 --out "$out/c" "${args[@]}" >/dev/null
    "$lpv" compare "$out/c" tools/reference/cornell --json > "$out/c.json"
    "$lpv" render "$sun/scene.gltf" --width 256 --height 256 --frames 3 --out "$out/s" "${args[@]}" >/dev/null
    "$lpv" compare "$out/s" "$sun/reference" --json > "$out/s.json"
    "$lpv" render atrium --camera 1 --width 320 --height 180 --frames 1 --out "$out/a" "${args[@]}" >/dev/null
    "$lpv" compare "$out/a" tools/reference/atrium --json > "$out/a.json"
    for cam in 0 1; do
        "$lpv" render thin-wall --camera "$cam" --width 160 --height 90 --frames 1 --out "$out/t$cam" "${args[@]}" >/dev/null
    done
    python3 - "$name" "$out" <<'PY'
import json, sys
name, out = sys.argv[1], sys.argv[2]
c, s, a = (json.load(open(f"{out}/{k}.json")) for k in "csa")
cols = c["indirect_columns"]
fifths = ", ".join(
    f"{o / r:.2f}" if r > 0 else "-" for o, r in zip(cols["ours"][1:4], cols["reference"][1:4])
)
leak = json.load(open(f"{out}/t1/timings.json"))["indirect_mean_luminance"] / json.load(
    open(f"{out}/t0/timings.json"))["indirect_mean_luminance"]
t = json.load(open(f"{out}/s/timings.json"))["passes"]
e = lambda m: f"{m['indirect']['energy']['luminance']:.3f} | {100 * m['indirect']['rel_mae']:.0f} %"
print(f"| {name} | {fifths} | {e(c)} | {e(s)} | {s['indirect_on_lit']['energy']['luminance']:.2f} | {e(a)} "
      f"| {leak:.3f} | {t['propagate'] + t['apply']:.1f} |")
PY
done

if [ "$images" = 1 ]; then
    # The indirect light alone, through one exposure: the path tracer's (tools/reference/cornell,
    # 320x180, the log-average exposure lpv tonemap picks for it) applied to every picture.
    ref=tools/reference/cornell/indirect.exr
    "$lpv" tonemap "$ref" docs/images/reach_reference.png > "$out/exposure.txt"
    exposure=$(sed -n 's/.*(exposure \([0-9.e+-]*\)).*/\1/p' "$out/exposure.txt")
    for pair in "sweep|" "propagation|--transport propagation --lookup-offset 0"; do
        name=${pair%%|*}
        read -r -a args <<< "${pair#*|}"
        "$lpv" render cornell --width 320 --height 180 --frames 1 --out "$out/p" "${args[@]}" >/dev/null
        "$lpv" tonemap "$out/p/indirect.exr" "docs/images/reach_$name.png" --exposure "$exposure" >/dev/null
    done
    echo
    echo "wrote docs/images/reach_reference.png, reach_sweep.png, reach_propagation.png (exposure $exposure)"
fi
