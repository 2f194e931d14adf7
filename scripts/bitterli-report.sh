#!/usr/bin/env bash
# Renders each of Benedikt Bitterli's scenes (pbrt-v4 versions, ../shared/scenes/bitterli or
# $BITTERLI) with brute force and Lightcuts at 1/K of the reference's size, compares each
# with its Tungsten reference box-filtered K×K (`manylight diff`), and writes a Markdown
# table and the side-by-side PNGs (reference | manylight | error ×4) to OUT.
#
# usage: scripts/bitterli-report.sh OUT [K]     (K = 8; SPP, VPLS, BOUNCES, METHODS from the
#        environment: 4, 20000, 64, "brute lightcuts"; the originals used 65 path vertices)
set -euo pipefail
out=${1:?usage: bitterli-report.sh OUT [K]}
k=${2:-8}
root=${BITTERLI:-$(dirname "$0")/../../shared/scenes/bitterli}
ml=${MANYLIGHT:-$(dirname "$0")/../target/release/manylight}
spp=${SPP:-4}; vpls=${VPLS:-20000}; bounces=${BOUNCES:-64}
methods=${METHODS:-brute lightcuts}
if [ ! -d "$root" ]; then
    echo "bitterli-report: no scenes at $root (set BITTERLI)" >&2
    exit 2
fi
mkdir -p "$out"
table="$out/table.md"
{
    echo "| scene | method | size | time (s) | mean RGB reference | mean RGB manylight | relative difference (R G B) | 8×8 block mean rel. error |"
    echo "|---|---|---|---|---|---|---|---|"
} > "$table"
for dir in "$root"/*/; do
    name=$(basename "$dir")
    scene="$dir/scene-v4.pbrt"
    [ -f "$scene" ] || continue
    ref="$dir/TungstenRender.exr"
    "$ml" info "$scene" > "$out/$name.info.txt" 2> "$out/$name.warnings.txt"
    size=$("$ml" diff --json "$ref" "$ref" | python3 -c 'import json,sys; d=json.load(sys.stdin); print(d["width"], d["height"])')
    read -r w h <<< "$size"
    w=$((w / k)); h=$((h / k))
    for m in $methods; do
        img="$out/$name.$m.exr"
        start=$(date +%s.%N)
        "$ml" render "$scene" --method "$m" --width "$w" --height "$h" --spp "$spp" \
            --vpls "$vpls" --bounces "$bounces" -q -o "$img" --stats "$out/$name.$m.json" 2>/dev/null
        end=$(date +%s.%N)
        "$ml" diff --json "$img" "$ref" --side-by-side "$out/$name.$m.png" --error-scale 4 \
            > "$out/$name.$m.diff.json" 2>/dev/null
        python3 - "$out/$name.$m.diff.json" "$name" "$m" "${w}x$h" "$start" "$end" >> "$table" <<'PY'
import json, sys
d = json.load(open(sys.argv[1]))
name, m, size, t0, t1 = sys.argv[2:7]
f = lambda v: " ".join(f"{x:.4f}" for x in v)
p = lambda v: " ".join(f"{100 * x:+.2f}%" for x in v)
print(f"| {name} | {m} | {size} | {float(t1) - float(t0):.1f} | {f(d['mean_rgb_b'])} | {f(d['mean_rgb_a'])} "
      f"| {p(d['mean_rgb_rel_diff'])} | {100 * d['block8_mean_rel_error']:.1f}% |")
PY
    done
done
cat "$table"
