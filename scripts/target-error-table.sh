#!/usr/bin/env bash
# For each scene and method: the method at its defaults and at `--target-error E`, both
# compared with brute force on the same VPLs and gather points (same seed), as a Markdown
# table: default error and time; requested, pilot estimate with its 95% interval, achieved
# error and time, and whether the achieved error lies in the interval (to 1e-5, float
# rounding where both are exact sums).
#
# usage: scripts/target-error-table.sh OUT SCENE...   (E, WIDTH, HEIGHT, VPLS, METHODS from
#        the environment: 0.01, 96, 72, 5000, every method but brute)
set -euo pipefail
out=${1:?usage: target-error-table.sh OUT SCENE...}
shift
ml=${MANYLIGHT:-$(dirname "$0")/../target/release/manylight}
e=${E:-0.01}; w=${WIDTH:-96}; h=${HEIGHT:-72}; vpls=${VPLS:-5000}
methods=${METHODS:-lightcuts mdlc stochastic-lightcuts mrcs lightslice importance-caching}
mkdir -p "$out"
table="$out/target.md"
{
    echo "| scene | method | default: error | p99 | time (s) | target | knob = value | pilot estimate [95% CI] | achieved | time (s) | in CI |"
    echo "|---|---|---|---|---|---|---|---|---|---|---|"
} > "$table"
for scene in "$@"; do
    name=$(basename "$(dirname "$scene")")_$(basename "${scene%.*}")
    common=(--width "$w" --height "$h" --vpls "$vpls" -q)
    "$ml" render "$scene" --method brute "${common[@]}" -o "$out/$name.brute.exr" 2>/dev/null
    for m in $methods; do
        for mode in default target; do
            extra=()
            [ "$mode" = target ] && extra=(--target-error "$e")
            img="$out/$name.$m.$mode.exr"
            "$ml" render "$scene" --method "$m" "${common[@]}" "${extra[@]}" -o "$img" \
                --stats "$out/$name.$m.$mode.json" 2>/dev/null
            "$ml" diff --json "$img" "$out/$name.brute.exr" > "$out/$name.$m.$mode.diff.json" 2>/dev/null
        done
        python3 - "$out" "$name" "$m" >> "$table" <<'PY'
import json, sys
out, name, m = sys.argv[1:4]
load = lambda k: json.load(open(f"{out}/{name}.{m}.{k}"))
d0, s0 = load("default.diff.json"), load("default.json")
d1, s1 = load("target.diff.json"), load("target.json")
t = s1["target_error"]
lo, hi = t["ci95"]
ach = d1["mean_rel_error"]
knob = f"{t['knob']} = {t['value']:.4g}" if t.get("knob") else "exact"
# 1e-5 absorbs the float rounding of two exact sums taken in different orders.
inside = "yes" if lo - 1e-5 <= ach <= hi + 1e-5 else "no"
print(f"| {name} | {m} | {100 * d0['mean_rel_error']:.2f}% | {100 * d0['p99_rel_error']:.2f}% | {s0['time_s']['total']:.2f} | {100 * t['target']:.0f}% "
      f"| {knob} | {100 * t['estimated_error']:.2f}% [{100 * lo:.2f}, {100 * hi:.2f}] | {100 * ach:.2f}% "
      f"| {s1['time_s']['total']:.2f} | {inside} |")
PY
    done
done
cat "$table"
