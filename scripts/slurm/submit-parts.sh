#!/usr/bin/env bash
# prepare → N-task array render → merge, chained with --dependency=afterok.
#
#   scripts/slurm/submit-parts.sh N SCENE OUT_DIR [render options...]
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
prep_job=$(sbatch "${common[@]}" "$here/prepare.sbatch" "$scene" "$out/prep.bin" "${prep_opts[@]}" ${PREP_ARGS:-})
array_job=$(PREP="$out/prep.bin" sbatch "${common[@]}" --export=ALL,PREP="$out/prep.bin" \
  --dependency=afterok:"$prep_job" --array=0-$((n - 1)) \
  "$here/render-array.sbatch" "$scene" "$out" "$@")
merge_job=$(sbatch "${common[@]}" --dependency=afterok:"$array_job" \
  "$here/merge.sbatch" "$out" "$out/merged.exr")
echo "prepare $prep_job, array $array_job, merge $merge_job" >&2
echo "$merge_job"
