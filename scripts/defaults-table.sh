#!/usr/bin/env bash
# Every method at its defaults against brute force on the same VPLs and gather points
# (same seed): mean and 99th-percentile relative error and time, as a Markdown table;
# Lightcuts also at the paper's rule (--error 0.02 --max-cut 1000).
#
# usage: scripts/defaults-table.sh OUT SCENE[:WxH]...   (VPLS, METHODS from the
#        environment: 100000, every method but brute; W×H defaults to 96×54). A brute-force
#        reference already in OUT (same scene, size and VPLs) is reused.
set -euo pipefail
out=${1:?usage: defaults-table.sh OUT SCENE[:WxH]...}
shift
ml=${MANYLIGHT:-$(dirname "$0")/../target/release/manylight}
vpls=${VPLS:-100000}
methods=${METHODS:-lightcuts lightcuts-paper mdlc stochastic-lightcuts mrcs lightslice importance-caching}
mkdir -p "$out"
table="$out/defaults.md"
{
    echo "| scene | size | method | mean error | p99 error | time (s) | brute force (s) | meets 1% / 3% |"
    echo "|---|---|---|---|---|---|---|---|"
} > "$table"
for arg in "$@"; do
    scene=${arg%%:*}
    size=96x54
    [ "$scene" != "$arg" ] && size=${arg#*:}
    w=${size%x*}; h=${size#*x}
    name=$(basename "$(dirname "$scene")")_$(basename "${scene%.*}")
    common=(--width "$w" --height "$h" --vpls "$vpls" -q)
    # An earlier run's reference in OUT is reused.
    if [ ! -f "$out/$name.brute.exr" ] || [ ! -f "$out/$name.brute.json" ]; then
        "$ml" render "$scene" --method brute "${common[@]}" -o "$out/$name.brute.exr" \
            --stats "$out/$name.brute.json" 2>/dev/null
    fi
    for m in $methods; do
        case $m in
            lightcuts-paper) flags=(--method lightcuts --error 0.02 --max-cut 1000) ;;
            *) flags=(--method "$m") ;;
        esac
        "$ml" render "$scene" "${flags[@]}" "${common[@]}" -o "$out/$name.$m.exr" \
            --stats "$out/$name.$m.json" 2>/dev/null
        "$ml" diff --json "$out/$name.$m.exr" "$out/$name.brute.exr" > "$out/$name.$m.diff.json" 2>/dev/null
        python3 - "$out" "$name" "$m" "$size" >> "$table" <<'PY'
import json, sys
out, name, m, size = sys.argv[1:5]
d = json.load(open(f"{out}/{name}.{m}.diff.json"))
s = json.load(open(f"{out}/{name}.{m}.json"))
b = json.load(open(f"{out}/{name}.brute.json"))
mean, p99 = d["mean_rel_error"], d["p99_rel_error"]
ok = "yes" if mean <= 0.01 and p99 <= 0.03 else "no"
label = "lightcuts (paper: 0.02, 1000)" if m == "lightcuts-paper" else m
print(f"| {name} | {size} | {label} | {100 * mean:.2f}% | {100 * p99:.2f}% | {s['time_s']['total']:.2f} "
      f"| {b['time_s']['total']:.2f} | {ok} |")
PY
    done
done
cat "$table"
