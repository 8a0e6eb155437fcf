#!/usr/bin/env bash
# Nested cascades (issue 11), all in one run:
#  1. accuracy: the atrium's shaded gallery (camera 1) at 320x180 against tools/reference/atrium,
#     overall and in two regions near the camera (the right 30 % of the image, the near wall and
#     floor, which the finest of three cascades lights; the bottom 40 %), the built-in cornell box
#     and cornell_sun against theirs, and the thin-wall leak, for 1 to 4 cascades and for the
#     cascades' view shift;
#  2. with --images, docs/images/cascades_*.png: the indirect light of Sponza (the README camera,
#     --sun 30,70) and of the atrium at 640x360 with one volume and with three cascades (through
#     the one volume's exposure), and --debug cascades of the three;
#  3. with --bench, the paper's cascade table: lpv bench --cascades 1,2,4,6 of Sponza and of the
#     atrium at 1280x720 (FRAMES timed frames each, default 8).
# Every render is lpv render's default, the mean of a still scene's jittered frames (one frame
# alone shows the sweep's ray effect, docs/technique.md 4e). Prints Markdown tables.
# Usage: tools/cascades.sh [--images] [--bench [FRAMES]]
set -euo pipefail
cd "$(dirname "$0")/.."
. scripts/vulkan-env.sh
images=0
bench=0
frames=8
while [ $# -gt 0 ]; do
    case $1 in
        --images) images=1; shift ;;
        --bench) bench=1; shift; if [[ ${1:-} =~ ^[0-9]+$ ]]; then frames=$1; shift; fi ;;
        *) echo "usage: tools/cascades.sh [--images] [--bench [FRAMES]]" >&2; exit 2 ;;
    esac
done
sun=../shared/scenes/cornell_sun
sponza=../shared/scenes/sponza/Sponza.gltf
for f in "$sun/scene.gltf" "$sponza"; do
    [ -f "$f" ] || { echo "error: $f not found (shared/ beside the repository)" >&2; exit 1; }
done
cargo build --release --quiet -p lpv-cli
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
cp target/release/lpv "$out/lpv"
lpv=$out/lpv

rows=(
    "1 (one volume, the default)|--cascades 1"
    "2|--cascades 2"
    "3|--cascades 3"
    "4|--cascades 4"
    "3, --cascade-shift 0.25|--cascades 3 --cascade-shift 0.25"
    "3, --cascade-shift 0.5|--cascades 3 --cascade-shift 0.5"
    "3, --cascade-blend 1|--cascades 3 --cascade-blend 1"
    "3, --cascade-blend 4|--cascades 3 --cascade-blend 4"
)
echo "## Cascades against the references"
echo
echo "| cascades | atrium gallery energy | MAE | right 30 % energy | MAE | bottom 40 % energy | MAE | cornell energy | MAE | cornell_sun energy | MAE | on lit | thin-wall leak |"
echo "|---|---|---|---|---|---|---|---|---|---|---|---|---|"
for row in "${rows[@]}"; do
    name=${row%%|*}
    read -r -a args <<< "${row#*|}"
    "$lpv" render atrium --camera 1 --width 320 --height 180 --out "$out/a" "${args[@]}" >/dev/null
    "$lpv" compare "$out/a" tools/reference/atrium --json --region 0.7,0,1,1 > "$out/a.json"
    "$lpv" compare "$out/a" tools/reference/atrium --json --region 0,0.6,1,1 > "$out/b.json"
    "$lpv" render cornell --width 320 --height 180 --out "$out/c" "${args[@]}" >/dev/null
    "$lpv" compare "$out/c" tools/reference/cornell --json > "$out/c.json"
    "$lpv" render "$sun/scene.gltf" --width 256 --height 256 --out "$out/s" "${args[@]}" >/dev/null
    "$lpv" compare "$out/s" "$sun/reference" --json > "$out/s.json"
    for cam in 0 1; do
        "$lpv" render thin-wall --camera "$cam" --width 160 --height 90 --out "$out/t$cam" "${args[@]}" >/dev/null
    done
    python3 - "$name" "$out" <<'PY'
import json, sys
name, out = sys.argv[1], sys.argv[2]
a, b, c, s = (json.load(open(f"{out}/{k}.json")) for k in "abcs")
leak = json.load(open(f"{out}/t1/timings.json"))["indirect_mean_luminance"] / json.load(
    open(f"{out}/t0/timings.json"))["indirect_mean_luminance"]
e = lambda m: f"{m['energy']['luminance']:.3f} | {100 * m['rel_mae']:.1f} %"
print(f"| {name} | {e(a['indirect'])} | {e(a['indirect_in_region'])} | {e(b['indirect_in_region'])} "
      f"| {e(c['indirect'])} | {e(s['indirect'])} | {s['indirect_on_lit']['energy']['luminance']:.2f} | {leak:.3f} |")
PY
done

if [ "$images" = 1 ]; then
    view=(--eye -10,1.8,-0.5 --target 10,3.5,0.5 --fov 60 --sun 30,70)
    for scene in sponza atrium; do
        if [ "$scene" = sponza ]; then args=("$sponza" "${view[@]}"); else args=(atrium); fi
        "$lpv" render "${args[@]}" --width 640 --height 360 --out "$out/one" >/dev/null
        exposure=$(python3 -c "import json; print(json.load(open('$out/one/timings.json'))['exposure'])")
        "$lpv" render "${args[@]}" --cascades 3 --debug cascades --width 640 --height 360 \
            --exposure "$exposure" --out "$out/three" >/dev/null
        cp "$out/three/cascades.png" "docs/images/cascades_${scene}_debug.png"
        "$lpv" tonemap "$out/one/indirect.exr" "docs/images/cascades_${scene}_1_indirect.png" --exposure "$exposure" >/dev/null
        "$lpv" tonemap "$out/three/indirect.exr" "docs/images/cascades_${scene}_3_indirect.png" --exposure "$exposure" >/dev/null
    done
    echo
    echo "wrote docs/images/cascades_{sponza,atrium}_{debug,1_indirect,3_indirect}.png"
fi

if [ "$bench" = 1 ]; then
    for scene in sponza atrium; do
        if [ "$scene" = sponza ]; then args=("$sponza" --eye -10,1.8,-0.5 --target 10,3.5,0.5 --fov 60 --sun 30,70); else args=(atrium); fi
        echo
        echo "## lpv bench $scene --cascades 1,2,4,6 (1280x720, $frames frames)"
        echo
        "$lpv" bench "${args[@]}" --cascades 1,2,4,6 --frames "$frames" --json "$out/bench_$scene.json" | sed -n '/^| pass (median ms)/,$p'
    done
fi
