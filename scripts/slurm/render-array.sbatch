#!/usr/bin/env bash
# One part of an image per array task: task K of an array 0..N-1 renders `--part K/N`.
#
#   sbatch --array=0-3 render-array.sbatch SCENE OUT_DIR [manylight render options...]
#
# writes OUT_DIR/part_K.exr; merge them with merge.sbatch (see submit-parts.sh, which
# also chains prepare → array → merge with --dependency=afterok). Environment:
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
if [ "${SLURM_ARRAY_TASK_MIN:-0}" != 0 ]; then
  echo "array must start at 0 (got ${SLURM_ARRAY_TASK_MIN})" >&2
  exit 2
fi
n=${SLURM_ARRAY_TASK_COUNT:?}
k=$SLURM_ARRAY_TASK_ID
prep=()
if [ -n "${PREP:-}" ]; then prep=(--load-prep "$PREP"); fi
mkdir -p "$out_dir"
exec "${MANYLIGHT:-manylight}" --threads "${SLURM_CPUS_PER_TASK:-1}" render "$scene" \
  --part "$k/$n" "${prep[@]}" "$@" --quiet --stats "$out_dir/part_$k.json" \
  --out "$out_dir/part_$k.exr"
