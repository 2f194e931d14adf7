#!/usr/bin/env bash
# One part of an image per array task: task K renders `--part K/N`, N from PARTS.
#
#   sbatch --export=ALL,PARTS=4 --array=0-3 render-array.sbatch SCENE OUT_DIR [render options...]
#   sbatch --export=ALL,PARTS=4 --array=2,3 render-array.sbatch ...   (only parts 2 and 3)
#
# writes OUT_DIR/part_K.exr; a part already there from the same inputs and settings is
# skipped (render --part without --force); on SIGTERM (scancel, time limit) the task ends
# with exit code 143 and leaves no part file. Merge with merge.sbatch (submit-parts.sh
# chains prepare → array → merge, and gives the tasks --mem and --time measured by a
# pilot part; submitted by hand, give them on the sbatch line). Environment:
#   PARTS      the image's part count (default: the array's size, for an array 0..N-1)
#   MANYLIGHT  the binary (default: manylight on PATH)
#   PREP       a `manylight prepare` file to reuse (render --load-prep)
#SBATCH --job-name=manylight-part
#SBATCH --cpus-per-task=1
#SBATCH --output=manylight-part-%A_%a.out
set -euo pipefail
if [ $# -lt 2 ]; then
  echo "usage: sbatch --array=0-(N-1) $0 SCENE OUT_DIR [render options...]" >&2
  exit 2
fi
scene=$1; out_dir=$2; shift 2
: "${SLURM_ARRAY_TASK_ID:?not an array task: submit with sbatch --array=0-(N-1)}"
n=${PARTS:-}
if [ -z "$n" ]; then
  if [ "${SLURM_ARRAY_TASK_MIN:-0}" != 0 ]; then
    echo "set PARTS=N (the image's part count): an array that does not start at 0 does not say it" >&2
    exit 2
  fi
  n=${SLURM_ARRAY_TASK_COUNT:?}
fi
k=$SLURM_ARRAY_TASK_ID
prep=()
if [ -n "${PREP:-}" ]; then prep=(--load-prep "$PREP"); fi
mkdir -p "$out_dir"
exec "${MANYLIGHT:-manylight}" --threads "${SLURM_CPUS_PER_TASK:-1}" render "$scene" \
  --part "$k/$n" "${prep[@]}" "$@" --quiet --stats "$out_dir/part_$k.json" \
  --out "$out_dir/part_$k.exr"
