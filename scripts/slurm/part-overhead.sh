#!/usr/bin/env bash
# Part overhead: CPU time (user + sys) of N single-threaded `--part K/N` tasks ÷ CPU time
# of one single-threaded render of the whole image, without and with `--load-prep`
# (the prepare run's CPU time is counted in the latter). Prints a Markdown table.
#
#   scripts/slurm/part-overhead.sh [N] [SIZE]      (defaults 4, 64)
set -euo pipefail
repo=$(cd "$(dirname "$0")/../.." && pwd)
bin=${MANYLIGHT:-$repo/target/release/manylight}
n=${1:-4}; size=${2:-64}
scene=$repo/scenes/cornell_mcguire/scene.toml
work=$(mktemp -d /tmp/manylight-overhead.XXXXXX)
trap 'rm -rf "$work"' EXIT
cpu() { # runs "$@", prints its user+sys seconds
  /usr/bin/time -f "%U %S" -o "$work/t" "$@" >/dev/null
  awk '{ printf "%.2f", $1 + $2 }' "$work/t"
}
echo "| method | VPLs | single (s CPU) | $n parts (s CPU) | ratio | prepare + $n parts --load-prep (s CPU) | ratio |"
echo "|---|---|---|---|---|---|---|"
for m in ${METHODS:-brute lightcuts mrcs lightslice}; do
  vpls=${VPLS:-100000}; [ "$m" = brute ] && vpls=${BRUTE_VPLS:-5000}
  opts=(--width "$size" --height "$size" --vpls "$vpls")
  one=$(cpu "$bin" --threads 1 render "$scene" "${opts[@]}" --method "$m" -q -o "$work/one.exr")
  parts=0
  # shellcheck disable=SC2086  # PREP_OPTS is an option list
  tprep=$(cpu "$bin" --threads 1 prepare "$scene" "${opts[@]}" ${PREP_OPTS:---light-tree} -q -o "$work/prep.bin")
  for ((k = 0; k < n; k++)); do
    t=$(cpu "$bin" --threads 1 render "$scene" "${opts[@]}" --method "$m" --part "$k/$n" -q -o "$work/a$k.exr")
    parts=$(echo "$parts + $t" | bc)
    t=$(cpu "$bin" --threads 1 render "$scene" "${opts[@]}" --method "$m" --part "$k/$n" --load-prep "$work/prep.bin" -q -o "$work/b$k.exr")
    tprep=$(echo "$tprep + $t" | bc)
  done
  "$bin" merge "$work"/b*.exr -o "$work/merged.exr"
  "$bin" diff --exact "$work/merged.exr" "$work/one.exr" >/dev/null
  printf "| %s | %s | %.2f | %.2f | %.2f | %.2f | %.2f |\n" "$m" "$vpls" "$one" "$parts" \
    "$(echo "$parts / $one" | bc -l)" "$tprep" "$(echo "$tprep / $one" | bc -l)"
done
