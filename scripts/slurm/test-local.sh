#!/usr/bin/env bash
# A real Slurm test on one machine: installs slurm-wlm and munge (Debian, as root),
# starts munged, slurmctld and slurmd on localhost with a minimal slurm.conf of its own
# (SLURM_CONF in a temporary directory, ports 16817/16818; /etc/slurm is not touched),
# submits prepare → 4-task array render of the Cornell box → merge, waits (bounded),
# checks that the tasks asked for the --mem and --time the prepare job's measurement gave
# and that the merged image is bit-identical to a single-process render (`manylight diff
# --exact`); then makes one part fail and checks that the merge names it and prints the
# command that resubmits it alone, that the resubmission completes the image bit for bit,
# and that resubmitting the whole array skips every finished part; then scancels a part
# while it holds its staged output (a test hook keeps the task there) and checks that
# it ended by SIGTERM (exit 143) leaving no image or temporary, and that the
# resubmission (with TIME= overriding the measured time) completes the image again;
# runs a 2-line sweep through lines-array.sbatch, and stops the daemons it started.
#
#   scripts/slurm/test-local.sh            (builds target/release/manylight if needed)
#   TIMEOUT=300 METHOD=mrcs scripts/slurm/test-local.sh
set -euo pipefail
repo=$(cd "$(dirname "$0")/../.." && pwd)
timeout_s=${TIMEOUT:-300}
method=${METHOD:-lightcuts}
start=$(date +%s)
log() { echo "test-local: $*" >&2; }

if ! command -v slurmctld >/dev/null || ! command -v munged >/dev/null; then
  [ "$(id -u)" = 0 ] || { log "needs root to install slurm-wlm and munge"; exit 2; }
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq
  apt-get install -y -qq slurm-wlm munge >/dev/null
fi
[ "$(id -u)" = 0 ] || { log "needs root (slurmd runs jobs as the submitting user)"; exit 2; }

bin=${MANYLIGHT:-$repo/target/release/manylight}
if [ ! -x "$bin" ]; then
  (cd "$repo" && cargo build --release --bin manylight)
fi

work=$(mktemp -d /tmp/manylight-slurm.XXXXXX)
chmod 755 "$work"
pids=()
cleanup() {
  # Stop only what this script started, by pid.
  for ((i = ${#pids[@]} - 1; i >= 0; i--)); do
    kill "${pids[i]}" 2>/dev/null || true
  done
  for p in "${pids[@]}"; do
    for _ in $(seq 50); do kill -0 "$p" 2>/dev/null || break; sleep 0.1; done
  done
  if [ "${KEEP:-0}" = 1 ]; then log "kept $work"; else rm -rf "$work"; fi
}
trap cleanup EXIT

# munge: reuse a running munged, else start one on our own socket.
if [ ! -s /etc/munge/munge.key ]; then
  mungekey --create --keyfile=/etc/munge/munge.key
  chown munge:munge /etc/munge/munge.key; chmod 400 /etc/munge/munge.key
fi
sock=$work/munge/munge.socket
mkdir -p "$work/munge"; chown munge:munge "$work/munge"
setpriv --reuid=munge --regid=munge --init-groups /usr/sbin/munged --foreground --socket="$sock" \
  --pid-file="$work/munge/munged.pid" --seed-file="$work/munge/seed" \
  --log-file="$work/munge/munged.log" >"$work/munge/stdout" 2>&1 &
pids+=($!)
for _ in $(seq 50); do [ -S "$sock" ] && break; sleep 0.1; done
[ -S "$sock" ] || { log "munged did not start"; exit 1; }

host=$(hostname -s)
node=$(slurmd -C | head -n1 | sed "s/^NodeName=[^ ]*/NodeName=$host NodeAddr=127.0.0.1/")
mkdir -p "$work/state" "$work/spool"
export SLURM_CONF=$work/slurm.conf
cat > "$SLURM_CONF" <<CONF
ClusterName=manylighttest
SlurmctldHost=$host(127.0.0.1)
SlurmctldPort=16817
SlurmdPort=16818
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$sock
SlurmUser=root
SlurmdUser=root
StateSaveLocation=$work/state
SlurmdSpoolDir=$work/spool
SlurmctldPidFile=$work/slurmctld.pid
SlurmdPidFile=$work/slurmd.pid
SlurmctldLogFile=$work/slurmctld.log
SlurmdLogFile=$work/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
ReturnToService=2
MpiDefault=none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
$node State=UNKNOWN
PartitionName=test Nodes=$host Default=YES MaxTime=INFINITE State=UP
CONF

/usr/sbin/slurmctld -D -i -f "$SLURM_CONF" >"$work/slurmctld.out" 2>&1 &
pids+=($!)
/usr/sbin/slurmd -D -f "$SLURM_CONF" -N "$host" >"$work/slurmd.out" 2>&1 &
pids+=($!)
deadline=$((start + timeout_s))
until sinfo -h -o %T 2>/dev/null | grep -qx idle; do
  if [ "$(date +%s)" -ge "$deadline" ]; then
    log "node never became idle"; tail -n 20 "$work"/slurm*.log >&2 || true; exit 1
  fi
  sleep 0.5
done
log "cluster up after $(($(date +%s) - start)) s: $(sinfo -h -o '%N %c CPUs %m MB %T')"

scene=$repo/scenes/cornell_mcguire/scene.toml
opts=(--width 48 --height 32 --vpls 2000 --method "$method")
mkdir -p "$work/out"
merge_job=$(MANYLIGHT=$bin SBATCH_ARGS="--export=ALL,MANYLIGHT=$bin" \
  "$repo/scripts/slurm/submit-parts.sh" 4 "$scene" "$work/out" "${opts[@]}" 2>"$work/out/submit.txt") \
  || { cat "$work/out/submit.txt" >&2; exit 1; }
# Finished jobs leave squeue; wait until the merge job has.
while squeue -h -j "$merge_job" 2>/dev/null | grep -q .; do
  if [ "$(date +%s)" -ge "$deadline" ]; then
    log "timed out after ${timeout_s} s"; squeue >&2 || true; exit 1
  fi
  sleep 1
done
if [ ! -s "$work/out/merged.exr" ]; then
  log "no merged image; job logs:"; tail -n 5 "$work"/out/*.out >&2 || true; exit 1
fi
log "jobs done after $(($(date +%s) - start)) s"
# The tasks asked for what the measurement of part 2/4 gave, and the script said why.
request=$(grep "each task requests" "$work/out/submit.txt") || { cat "$work/out/submit.txt" >&2; exit 1; }
log "${request#submit-parts: }"
mem=$(sed -n 's/.*requests --mem=\([0-9]*\)M --time=\([0-9]*\) .*/\1/p' <<<"$request")
{ [ -n "$mem" ] && [ "$mem" -gt 256 ]; } || { log "no measured --mem in: $request"; exit 1; }
grep -q '"part": "2/4"' "$work/out/estimate.json" || { log "part 2/4 not measured"; cat "$work/out/estimate.json" >&2; exit 1; }
array_job=$(sed -n 's/.*array \([0-9]*\) .*/\1/p' "$work/out/submit.txt")
job=$(scontrol show job "${array_job}_0")
{ grep -q "TimeLimit=00:10:00" <<<"$job" && grep -q "MinMemoryNode=${mem}M" <<<"$job"; } \
  || { log "part 0 did not request --mem=${mem}M --time=10:"; echo "$job" >&2; exit 1; }

"$bin" render "$scene" "${opts[@]}" --quiet --out "$work/single.exr"
"$bin" diff --exact "$work/out/merged.exr" "$work/single.exr"

wait_job() {
  while squeue -h -j "$1" 2>/dev/null | grep -q .; do
    if [ "$(date +%s)" -ge "$deadline" ]; then
      log "timed out waiting for job $1"; squeue >&2 || true; exit 1
    fi
    sleep 1
  done
}
# A part that fails: part 2's output path is a directory, so its task exits 2. The merge
# (afterany) runs anyway, names part 2 and prints the command that resubmits it alone.
t_fail=$(date +%s)
fail=$work/fail
mkdir -p "$fail/part_2.exr"
submit() {
  MANYLIGHT=$bin SBATCH_ARGS="--export=ALL,MANYLIGHT=$bin" \
    "$repo/scripts/slurm/submit-parts.sh" 4 "$scene" "$fail" "${opts[@]}" 2>"$fail/submit.txt"
}
merge_job=$(submit)
wait_job "$merge_job"
mlog=$fail/manylight-merge-$merge_job.out
grep -q "missing parts: 2 of 0..3" "$mlog" || { log "the merge did not name part 2:"; cat "$mlog" >&2; exit 1; }
[ ! -e "$fail/merged.exr" ] || { log "merged despite a missing part"; exit 1; }
cmd=$(sed -n 's/.*resubmit them (and this merge) with: //p' "$mlog")
[ -n "$cmd" ] || { log "no resubmit command:"; cat "$mlog" >&2; exit 1; }
rmdir "$fail/part_2.exr"
merge_job=$(cd "$fail" && eval "$cmd" 2>"$fail/resubmit.txt")
grep -q "(2)" "$fail/resubmit.txt" || { log "the resubmission was not part 2 alone:"; cat "$fail/resubmit.txt" >&2; exit 1; }
# It reused the measurement instead of preparing again.
! grep -q "preparing and measuring" "$fail/resubmit.txt" || { log "the resubmission measured again"; exit 1; }
wait_job "$merge_job"
"$bin" diff --exact "$fail/merged.exr" "$work/single.exr"
# The whole array again: every part is already there, so every task skips it.
merge_job=$(submit)
array_job=$(sed -n 's/.*array \([0-9]*\) .*/\1/p' "$fail/submit.txt")
wait_job "$merge_job"
skipped=$(grep -l "up to date" "$fail"/manylight-part-"$array_job"_*.out 2>/dev/null | wc -l)
[ "$skipped" = 4 ] || { log "$skipped of 4 parts skipped on resubmission"; tail -n 3 "$fail"/manylight-part-"$array_job"_*.out >&2 || true; exit 1; }
"$bin" diff --exact "$fail/merged.exr" "$work/single.exr"
log "failed part named, resubmitted alone and merged bit-identically; a full resubmission skipped all 4 parts ($(($(date +%s) - t_fail)) s)"

# scancel of a running part. Part 1 again, alone, with the test hook that holds each
# staged output (written in full to a temporary, not yet renamed into place) for 60 s: the
# task is cancelled while its image exists only as that temporary. Slurm sends SIGTERM;
# the task must exit 143 (128 + 15) leaving neither part_1.exr nor a temporary.
t_cancel=$(date +%s)
rm "$fail/part_1.exr" "$fail/part_1.json"
cancel_job=$(sbatch --parsable --chdir="$fail" --array=1 \
  --export="ALL,MANYLIGHT=$bin,PREP=$fail/prep.bin,PARTS=4,MANYLIGHT_TEST_STAGE_DELAY_MS=60000" \
  "$repo/scripts/slurm/render-array.sbatch" "$scene" "$fail" "${opts[@]}")
clog=$fail/manylight-part-${cancel_job}_1.out
until grep -q "test: staged .*part_1.exr" "$clog" 2>/dev/null; do
  if [ "$(date +%s)" -ge "$deadline" ]; then log "part 1 never staged its image"; cat "$clog" >&2 || true; exit 1; fi
  sleep 0.2
done
scancel "$cancel_job"
wait_job "$cancel_job"
job=$(scontrol show job "${cancel_job}_1")
{ grep -q "JobState=CANCELLED" <<<"$job" && grep -q "ExitCode=143:0" <<<"$job"; } \
  || { log "the cancelled task did not end by SIGTERM (exit 143):"; echo "$job" >&2; cat "$clog" >&2; exit 1; }
grep -q "interrupted by SIGTERM" "$clog" || { log "no SIGTERM line in the task's log:"; cat "$clog" >&2; exit 1; }
left=$(find "$fail" -maxdepth 1 \( -name 'part_1.*' -o -name '.manylight-*' \) -print)
[ -z "$left" ] || { log "the cancelled part left: $left"; exit 1; }
merge_job=$(cd "$fail" && ARRAY=1 TIME=15 bash "$fail/resubmit.sh" 2>"$fail/resubmit.txt")
grep -q -- "--time=15 .*--time from TIME" "$fail/resubmit.txt" || { log "TIME= did not override:"; cat "$fail/resubmit.txt" >&2; exit 1; }
wait_job "$merge_job"
"$bin" diff --exact "$fail/merged.exr" "$work/single.exr"
log "scancel of a part with its output staged: exit 143, nothing left; its resubmission merged bit-identically ($(($(date +%s) - t_cancel)) s)"

# The sweep pattern: a 2-line list through lines-array.sbatch.
printf '%s\n' \
  "render $scene --width 16 --height 16 --vpls 500 --method lightcuts --error 0.05 -q -o $work/sweep/lc.exr" \
  "render $scene --width 16 --height 16 --vpls 500 --method brute -q -o $work/sweep/brute.exr" \
  > "$work/sweep.txt"
sweep_job=$(sbatch --parsable --chdir="$work" --export=ALL,MANYLIGHT="$bin" --array=0-1 \
  "$repo/scripts/slurm/lines-array.sbatch" "$work/sweep.txt")
while squeue -h -j "$sweep_job" 2>/dev/null | grep -q .; do
  if [ "$(date +%s)" -ge "$deadline" ]; then log "sweep timed out"; exit 1; fi
  sleep 1
done
for f in lc brute; do
  [ -s "$work/sweep/$f.exr" ] || { log "sweep output $f.exr missing"; tail -n 5 "$work"/manylight-lines-*.out >&2 || true; exit 1; }
done
log "PASS: merged 4-task Slurm render == single render ($method); 2-task sweep array ran; $(($(date +%s) - start)) s"
