#!/usr/bin/env bash
# Assembles OUT_DIR/part_*.exr (from render-array.sbatch) into OUT.exr. Run it after the
# array with --dependency=afterany:ARRAY_JOB_ID (it runs whether parts failed or not).
# With N, parts 0..N-1 are expected: missing ones are named, with the one command that
# resubmits exactly them (from OUT_DIR/resubmit.sh, written by submit-parts.sh), and the
# merge exits 1. manylight merge refuses (exit 2) overlapping or mismatched parts.
#
#   sbatch --dependency=afterany:$array merge.sbatch OUT_DIR OUT.exr [N]
#SBATCH --job-name=manylight-merge
#SBATCH --cpus-per-task=1
#SBATCH --output=manylight-merge-%j.out
set -euo pipefail
if [ $# -lt 2 ] || [ $# -gt 3 ]; then
  echo "usage: sbatch merge.sbatch OUT_DIR OUT.exr [N]" >&2
  exit 2
fi
dir=$1; out=$2; n=${3:-}
if [ -n "$n" ]; then
  missing=()
  for ((k = 0; k < n; k++)); do
    [ -f "$dir/part_$k.exr" ] || missing+=("$k")
  done
  if [ ${#missing[@]} -gt 0 ]; then
    list=$(IFS=,; echo "${missing[*]}")
    echo "manylight-merge: missing parts: $list of 0..$((n - 1)) (see their logs manylight-part-*_K.out in $dir)" >&2
    if [ -f "$dir/resubmit.sh" ]; then
      echo "manylight-merge: resubmit them (and this merge) with: ARRAY=$list bash $dir/resubmit.sh" >&2
    fi
    exit 1
  fi
fi
exec "${MANYLIGHT:-manylight}" merge "$dir"/part_*.exr --out "$out"
