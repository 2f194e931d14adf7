#!/usr/bin/env bash
# prepare → N-task array render → merge: the merge waits for every part however it ended
# (afterany), and names the parts that failed with the command that resubmits exactly
# them (ARRAY=2,5 bash OUT_DIR/resubmit.sh).
#
#   scripts/slurm/submit-parts.sh N SCENE OUT_DIR [render options...]
#   ARRAY=2,5 scripts/slurm/submit-parts.sh N SCENE OUT_DIR [render options...]
#   MEM=8G TIME=2:00:00 scripts/slurm/submit-parts.sh N SCENE OUT_DIR [render options...]
#
# Resources from measured figures: after preparing, the prepare job measures part N/2 of
# N with the tasks' own options (`render --estimate` into OUT_DIR/estimate.json: the
# memory estimate render checks, the pilot's peak RSS, and the part's wall time fitted
# from a pilot of a sixteenth of its rows, at least 16). This script waits for that job
# (sbatch --wait), then gives each task
#   --mem  = max(memory estimate, pilot peak RSS) × 1.25 + 256 MiB, rounded up to MiB;
#   --time = 2 × the measured part time, rounded up to minutes, at least 10 minutes;
# and prints one line with the request and how it was computed. MEM and TIME (in
# sbatch's formats) override either figure, and so do --mem/--time in SBATCH_ARGS; with
# both given nothing is measured or waited for, and the array is queued behind prepare
# (afterok) at once. MEM is also the prepare job's request, as it renders a pilot part.
#
# ARRAY submits only those parts; prepare and its measurement are skipped when
# OUT_DIR/prep.bin and OUT_DIR/estimate.json exist (render refuses a preparation made for
# other options, so keep the options; delete estimate.json to measure again). Parts
# already rendered from the same inputs and settings are skipped by the tasks themselves.
#
# Scene options that decide the VPLs (--vpls, --bounces, --clamp, --vpl-distribution,
# --seed, --width, --height) go to prepare as well; more prepare options (--light-tree
# for Lightcuts with many VPLs) in PREP_ARGS. Extra sbatch options (partition, cpus):
# SBATCH_ARGS="--partition=x --cpus-per-task=4". Prints the merge job id; the image is
# OUT_DIR/merged.exr.
set -euo pipefail
if [ $# -lt 3 ]; then
  echo "usage: $0 N SCENE OUT_DIR [render options...]" >&2
  exit 2
fi
n=$1; shift
# Absolute paths: the jobs run in OUT_DIR.
scene=$(realpath "$1"); mkdir -p "$2"; out=$(cd "$2" && pwd); shift 2
# The command again, for resubmitting parts (merge.sbatch prints it with ARRAY=...).
{
  echo "# written by submit-parts.sh: ARRAY=K,K,... bash $out/resubmit.sh"
  # MEM and TIME as given now, unless set when resubmitting (TIME=4:00:00 for parts
  # that ran out of time).
  # shellcheck disable=SC2016  # ${MEM-...} expands when resubmit.sh runs
  printf 'MANYLIGHT=%q SBATCH_ARGS=%q PREP_ARGS=%q MEM=${MEM-%q} TIME=${TIME-%q} ' \
    "${MANYLIGHT:-}" "${SBATCH_ARGS:-}" "${PREP_ARGS:-}" "${MEM:-}" "${TIME:-}"
  printf '%q ' "$(realpath "$0")" "$n" "$scene" "$out" "$@"
  echo
} > "$out/resubmit.sh"
here=$(cd "$(dirname "$0")" && pwd)
# The options prepare understands, with their values.
prep_opts=()
args=("$@")
for ((i = 0; i < ${#args[@]}; i++)); do
  case ${args[i]} in
    --vpls|--bounces|--clamp|--vpl-distribution|--seed|--width|--height|--backend)
      prep_opts+=("${args[i]}" "${args[i+1]:-}"); i=$((i + 1)) ;;
    --vpls=*|--bounces=*|--clamp=*|--vpl-distribution=*|--seed=*|--width=*|--height=*|--backend=*)
      prep_opts+=("${args[i]}") ;;
  esac
done
# --mem/--time already in SBATCH_ARGS count as given (they come last, so they win).
mem=${MEM:-}; time=${TIME:-}
# shellcheck disable=SC2086  # SBATCH_ARGS is an option list
for a in ${SBATCH_ARGS:-}; do
  case $a in
    --mem|--mem=*|--mem-per-cpu|--mem-per-cpu=*|--mem-per-gpu|--mem-per-gpu=*) mem=${mem:-sbatch_args} ;;
    --time|--time=*|-t|-t*) time=${time:-sbatch_args} ;;
  esac
done
estimate=$out/estimate.json
prep_mem=()
if [ -n "${MEM:-}" ]; then prep_mem=(--mem="$MEM"); fi
# shellcheck disable=SC2206  # SBATCH_ARGS is an option list
common=(--parsable --chdir="$out" ${SBATCH_ARGS:-})
after=()
prep_job=none
prepare=1
if [ -n "${ARRAY:-}" ] && [ -f "$out/prep.bin" ]; then
  prepare=0
  if { [ -z "$mem" ] || [ -z "$time" ]; } && [ ! -f "$estimate" ]; then prepare=1; fi
fi
if [ "$prepare" = 1 ] && [ -n "$mem" ] && [ -n "$time" ]; then
  # shellcheck disable=SC2086  # PREP_ARGS is an option list
  prep_job=$(sbatch "${prep_mem[@]}" "${common[@]}" "$here/prepare.sbatch" "$scene" "$out/prep.bin" \
    "${prep_opts[@]}" ${PREP_ARGS:-})
  after=(--dependency=afterok:"$prep_job")
elif [ "$prepare" = 1 ]; then
  # Prepare, then measure part N/2 with the tasks' own options; wait for both.
  rm -f "$estimate"
  echo "submit-parts: preparing and measuring part $((n / 2))/$n first (waits for the prepare job; MEM= and TIME= skip this)" >&2
  # shellcheck disable=SC2086  # PREP_ARGS is an option list
  if ! prep_job=$(sbatch --wait "${prep_mem[@]}" "${common[@]}" --export="ALL,PILOT=$((n / 2))/$n" \
      "$here/prepare.sbatch" "$scene" "$out/prep.bin" "${prep_opts[@]}" ${PREP_ARGS:-} -- "$@"); then
    echo "submit-parts: the prepare job failed; see $out/manylight-prepare-${prep_job:-*}.out" >&2
    exit 1
  fi
fi
# A figure at the top level of the estimate JSON (`  "seconds": 12.5,`).
figure() {
  local v
  v=$(sed -n "s/^  \"$1\": \([0-9.eE+-]*\),\{0,1\}$/\1/p" "$estimate")
  [ -n "$v" ] || [ "$1" = peak_rss_bytes ] || { echo "submit-parts: no $1 in $estimate" >&2; exit 1; }
  echo "${v:-0}"
}
mib() { awk -v b="$1" 'BEGIN { printf "%.1f", b / 1048576 }'; }
res=(); why=""
because() { why=${why:+$why; }$1; }
case $mem in
  "") bytes=$(figure memory_bytes); rss=$(figure peak_rss_bytes)
      mem=$(awk -v b="$bytes" -v r="$rss" 'BEGIN { m = (r > b ? r : b) * 1.25 / 1048576
        printf "%dM", (m == int(m) ? m : int(m) + 1) + 256 }')
      res+=(--mem="$mem")
      because "memory estimate $(mib "$bytes") MiB, pilot peak RSS $(mib "$rss") MiB: the larger × 1.25 + 256 MiB" ;;
  sbatch_args) because "memory from SBATCH_ARGS" ;;
  *) res+=(--mem="$mem"); because "--mem from MEM" ;;
esac
case $time in
  "") secs=$(figure seconds)
      time=$(awk -v s="$secs" 'BEGIN { m = 2 * s / 60; m = (m == int(m) ? m : int(m) + 1)
        printf "%d", (m < 10 ? 10 : m) }')
      res+=(--time="$time")
      because "part $((n / 2))/$n measured at $(printf '%.1f' "$secs") s: × 2, in minutes, at least 10" ;;
  sbatch_args) because "time from SBATCH_ARGS" ;;
  *) res+=(--time="$time"); because "--time from TIME" ;;
esac
echo "submit-parts: each task requests ${res[*]:-no --mem/--time of its own} ($why; MEM=/TIME= override)" >&2
array_job=$(sbatch "${res[@]}" "${common[@]}" --export="ALL,PREP=$out/prep.bin,PARTS=$n" \
  "${after[@]}" --array="${ARRAY:-0-$((n - 1))}" \
  "$here/render-array.sbatch" "$scene" "$out" "$@")
merge_job=$(sbatch "${common[@]}" --dependency=afterany:"$array_job" \
  "$here/merge.sbatch" "$out" "$out/merged.exr" "$n")
echo "prepare $prep_job, array $array_job (${ARRAY:-0-$((n - 1))}), merge $merge_job" >&2
echo "$merge_job"
