#!/usr/bin/env bash
# Per-pass speed-up of the working tree over a git revision, both builds run back to back on
# this machine.
#
#   tools/bench-compare.sh REV [--rounds R] [--json FILE] [lpv bench options...]
#
# Builds REV (any revision) in a worktree under target/bench-compare/ and the working tree's
# release binary, then runs old, new, old, new... for R rounds (default 3) with the same bench
# options (scene, --frames, --width, --height, technique flags) and prints, per pass, the old
# and new medians (median over rounds of each run's median) and old/new. A revision without
# `lpv bench` is timed with its `lpv render --out TMP` (timings.json; at least 10 frames, its
# own minimum). Needs git and cargo; no python.
set -euo pipefail

usage() {
    echo "usage: tools/bench-compare.sh REV [--rounds R] [--json FILE] [lpv bench options...]" >&2
    exit 2
}
[ $# -ge 1 ] || usage
rev=$1
shift
rounds=3
json=
bench_args=()
while [ $# -gt 0 ]; do
    case $1 in
        --rounds) [ $# -ge 2 ] || usage; rounds=$2; shift 2 ;;
        --json) [ $# -ge 2 ] || usage; json=$2; shift 2 ;;
        -h|--help) usage ;;
        *) bench_args+=("$1"); shift ;;
    esac
done
case $rounds in
    ''|*[!0-9]*) echo "error: --rounds $rounds is not a whole number" >&2; exit 1 ;;
esac
if [ "$rounds" -lt 1 ] || [ "$rounds" -gt 100 ]; then
    echo "error: --rounds $rounds is out of range (1 to 100)" >&2
    exit 1
fi

root=$(git rev-parse --show-toplevel)
cd "$root"
sha=$(git rev-parse --verify --quiet "$rev^{commit}") || { echo "error: '$rev' is not a git revision" >&2; exit 1; }
short=$(git rev-parse --short "$sha")
base="$root/target/bench-compare"
tree="$base/$(printf '%s' "$rev" | tr -c 'A-Za-z0-9._-' '_')-$short"
# One target folder for every old revision built here, seeded once from this tree's release
# build: the registry dependencies rarely change between revisions, so only lpv's crates build.
old_target="$base/target"
mkdir -p "$base"
[ -f scripts/vulkan-env.sh ] && . scripts/vulkan-env.sh

if [ ! -d "$tree" ]; then
    git worktree add --detach --quiet "$tree" "$sha"
fi
if [ ! -d "$old_target/release" ] && [ -d "$root/target/release" ]; then
    mkdir -p "$old_target"
    cp -a "$root/target/release" "$old_target/release"
fi
echo "building $rev ($short) in $tree" >&2
# Every revision's worktree shares $old_target, and cargo judges a workspace crate fresh by its
# sources' mtimes against its last build, which may have been another revision's: a worktree
# made earlier has older files, so without this its crates could be taken from whichever
# revision was built last (seen: a revision failed to compile against a later lpv-scene).
# Touching them rebuilds this revision's own crates; the registry dependencies stay built.
find "$tree/crates" -type f -exec touch {} +
(cd "$tree" && CARGO_TARGET_DIR="$old_target" cargo build --release --quiet -p lpv-cli)
old_bin="$base/lpv-$short"
cp "$old_target/release/lpv" "$old_bin"
echo "building the working tree" >&2
cargo build --release --quiet -p lpv-cli
new_bin="$base/lpv-new"
cp "$root/target/release/lpv" "$new_bin"

runs=$(mktemp -d "$base/runs.XXXXXX")
trap 'rm -rf "$runs"' EXIT

# The old binary's command: its bench, or its render when it has none.
old_has_bench=1
"$old_bin" bench --help >/dev/null 2>&1 || old_has_bench=0
render_args=()
if [ $old_has_bench = 0 ]; then
    # render takes the bench options but --frames must be 10 or more there.
    i=0
    while [ $i -lt ${#bench_args[@]} ]; do
        a=${bench_args[$i]}
        if [ "$a" = --frames ] && [ $((i + 1)) -lt ${#bench_args[@]} ]; then
            n=${bench_args[$((i + 1))]}
            if [ "$n" -lt 10 ] 2>/dev/null; then
                echo "note: $rev has no 'lpv bench'; its 'lpv render' times 10 frames (its minimum), not $n" >&2
                n=10
            fi
            render_args+=(--frames "$n")
            i=$((i + 2))
        else
            render_args+=("$a")
            i=$((i + 1))
        fi
    done
fi

olds=()
news=()
for r in $(seq 1 "$rounds"); do
    echo "round $r of $rounds" >&2
    if [ $old_has_bench = 1 ]; then
        "$old_bin" bench "${bench_args[@]}" --json "$runs/old$r.json" >/dev/null
    else
        "$old_bin" render "${render_args[@]}" --out "$runs/old$r" >/dev/null
        cp "$runs/old$r/timings.json" "$runs/old$r.json"
    fi
    olds+=("$runs/old$r.json")
    "$new_bin" bench "${bench_args[@]}" --json "$runs/new$r.json" >/dev/null
    news+=("$runs/new$r.json")
done

dirty=
git diff --quiet HEAD -- || dirty=" with uncommitted changes"
echo "old: $rev ($short); new: working tree at $(git rev-parse --short HEAD)$dirty; $rounds rounds, alternating; options: ${bench_args[*]:-(defaults)}"
echo
report=("$new_bin" bench-report)
if [ -n "$json" ]; then
    report+=(--json "$json")
fi
"${report[@]}" "${olds[@]}" -- "${news[@]}"
