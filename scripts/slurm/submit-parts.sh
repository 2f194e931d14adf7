#!/usr/bin/env bash
# prepare → N-task array render → merge: the array waits for prepare (afterok), the merge
# for every part however it ended (afterany), and names the parts that failed with the
# command that resubmits exactly them (ARRAY=2,5 bash OUT_DIR/resubmit.sh).
#
#   scripts/slurm/submit-parts.sh N SCENE OUT_DIR [render options...]
#   ARRAY=2,5 scripts/slurm/submit-parts.sh N SCENE OUT_DIR [render options...]
#
# ARRAY submits only those parts (prepare is skipped when OUT_DIR/prep.bin exists: render
# refuses a preparation made for other options); parts already rendered from the same
# inputs and settings are skipped by the tasks themselves.
#
# Scene options that decide the VPLs (--vpls, --bounces, --clamp, --vpl-distribution,
# --seed, --width, --height) go to prepare as well; more prepare options (--light-tree
# for Lightcuts with many VPLs) in PREP_ARGS. Extra sbatch options (partition,
# time, cpus): SBATCH_ARGS="--partition=x --cpus-per-task=4". Prints the merge job id;
# the image is OUT_DIR/merged.exr.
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
  printf 'MANYLIGHT=%q SBATCH_ARGS=%q PREP_ARGS=%q ' "${MANYLIGHT:-}" "${SBATCH_ARGS:-}" "${PREP_ARGS:-}"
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
# shellcheck disable=SC2086  # SBATCH_ARGS and PREP_ARGS are option lists
common=(--parsable --chdir="$out" ${SBATCH_ARGS:-})
after=()
prep_job=none
if [ -z "${ARRAY:-}" ] || [ ! -f "$out/prep.bin" ]; then
  prep_job=$(sbatch "${common[@]}" "$here/prepare.sbatch" "$scene" "$out/prep.bin" "${prep_opts[@]}" ${PREP_ARGS:-})
  after=(--dependency=afterok:"$prep_job")
fi
array_job=$(sbatch "${common[@]}" --export=ALL,PREP="$out/prep.bin",PARTS="$n" \
  "${after[@]}" --array="${ARRAY:-0-$((n - 1))}" \
  "$here/render-array.sbatch" "$scene" "$out" "$@")
merge_job=$(sbatch "${common[@]}" --dependency=afterany:"$array_job" \
  "$here/merge.sbatch" "$out" "$out/merged.exr" "$n")
echo "prepare $prep_job, array $array_job (${ARRAY:-0-$((n - 1))}), merge $merge_job" >&2
echo "$merge_job"
