#!/usr/bin/env bash
# The picture a person sees (issue 23): every scene with a path-traced reference, rendered with
# the given technique arguments and scored by `lpv compare` (energy, MAE, FLIP of the picture,
# FLIP of the scaled indirect light, band-pass error; cornell_sun with its second reference as
# the noise floor). One line per scene; the last four (thin-wall's room A, the atrium's
# courtyard, the room lit through its roof, the same room with its box and pillar turned) are
# held out: nothing was tuned on them.
#   tools/picture.sh NAME [lpv render arguments...]   -> out/picture/NAME/<scene>/, a table on stdout
set -euo pipefail
cd "$(dirname "$0")/.."
. scripts/vulkan-env.sh
export XDG_RUNTIME_DIR=${XDG_RUNTIME_DIR:-/tmp}
name=$1; shift
lpv=${LPV:-target/release/lpv}
[ -x "$lpv" ] || cargo build --release -q -p lpv-cli
shared=../shared/scenes/cornell_sun
out=out/picture/$name
mkdir -p "$out"
row() {
    local scene=$1 ref=$2 w=$3 h=$4; shift 4
    local dir=$out/$scene
    local floor=()
    [ -d "$ref/../reference_seed1" ] && floor=(--floor "$ref/../reference_seed1")
    "$lpv" render "$@" --width "$w" --height "$h" --out "$dir" >/dev/null 2>"$dir.log" || { echo "$scene: render failed (see $dir.log)"; return; }
    "$lpv" compare "$dir" "$ref" "${floor[@]}" --json >"$dir/compare.json"
    python3 - "$scene" "$dir/compare.json" <<'PY'
import json, sys
m = json.load(open(sys.argv[2]))
p = m["perceptual"]
f = m.get("floor", {}).get("perceptual", {})
fl = lambda k: f" ({f[k]:.3f})" if k in f else ""
print(f"{sys.argv[1]:14s} energy {m['indirect']['energy']['luminance']:.3f}  MAE {100*m['indirect']['rel_mae']:5.1f} %  "
      f"picture FLIP {p['picture_flip']:.3f}{fl('picture_flip')}  indirect FLIP {p['indirect_flip_scaled']:.3f}{fl('indirect_flip_scaled')}  "
      f"band-pass {p['indirect_bandpass']:.3f}{fl('indirect_bandpass')}")
PY
}
echo "== $name: $*"
row cornell_sun "$shared/reference" 256 256 "$shared/scene.gltf" "$@"
row cornell tools/reference/cornell 320 180 cornell "$@"
row atrium tools/reference/atrium 320 180 atrium --camera 1 "$@"
row cornell-spot tools/reference/cornell-spot 320 180 cornell-spot "$@"
row cornell-point tools/reference/cornell-point 320 180 cornell-point "$@"
row thin-wall-a tools/reference/thin-wall-a 320 180 thin-wall --camera 0 "$@"
row roof-room tools/reference/roof-room 320 180 tools/reference/scenes/roof_room.gltf "$@"
row roof-room-turned tools/reference/roof-room-turned 320 180 tools/reference/scenes/roof_room_turned.gltf "$@"
row atrium-courtyard tools/reference/atrium-courtyard 320 180 atrium --camera 0 "$@"
