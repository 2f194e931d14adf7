#!/usr/bin/env bash
# Generates the VPLs once for the array tasks (render --load-prep PREP). Give it the
# same scene options (--vpls, --bounces, --seed, --width, --height, ...) as the render.
#
#   sbatch prepare.sbatch SCENE PREP.bin [prepare options...]
#   sbatch --export=ALL,PILOT=2/4 prepare.sbatch SCENE PREP.bin [prepare options...] -- [render options...]
#
# With PILOT=K/N and the render options after `--`, it then measures part K of N with
# those options (`render --load-prep PREP --part K/N --estimate`: memory estimate, pilot
# peak RSS, wall time from a pilot of a sixteenth of the part's rows) into ESTIMATE
# (default: estimate.json beside PREP), which submit-parts.sh turns into --mem and --time.
#SBATCH --job-name=manylight-prepare
#SBATCH --cpus-per-task=1
#SBATCH --output=manylight-prepare-%j.out
set -euo pipefail
if [ $# -lt 2 ]; then
  echo "usage: sbatch prepare.sbatch SCENE PREP.bin [options...] [-- render options...]" >&2
  exit 2
fi
scene=$1; prep=$2; shift 2
prep_opts=()
while [ $# -gt 0 ] && [ "$1" != -- ]; do prep_opts+=("$1"); shift; done
bin=${MANYLIGHT:-manylight}
threads=${SLURM_CPUS_PER_TASK:-1}
"$bin" --threads "$threads" prepare "$scene" "${prep_opts[@]}" --quiet --out "$prep"
if [ $# -gt 0 ]; then
  shift # the --
  : "${PILOT:?the render options after -- are for PILOT=K/N}"
  estimate=${ESTIMATE:-$(dirname "$prep")/estimate.json}
  exec "$bin" --threads "$threads" render "$scene" --load-prep "$prep" --part "$PILOT" "$@" \
    --estimate "$estimate"
fi
