#!/bin/bash
# peer-table.sh — time manylight against the C++ peer (IlluminationCut, built per
# ../shared/peer/README.md under $PEER, outside this repository) on identical VPLs, one
# thread each, interleaved.
#
#   PEER=/path/to/scratch ML=target/release/manylight bash scripts/peer-table.sh
#
# Optional: NS="3000 22000 100000" REPS=3 REF_THREADS_BIG=2 (threads for the untimed
# 100k brute-force reference) PEER_BRUTE_MAX=22000 (largest N at which the peer's own
# vplrenderer is run) SKIP_STATS=0.
# Writes $PEER/report/README.md, results.csv (every run), agreement.csv, cutstats.csv and
# every image/log/stats file under $PEER/report/runs/.
set -u
: "${PEER:?set PEER}" "${ML:?set ML (manylight binary)}"
NS=${NS:-"3000 22000 100000"}
REPS=${REPS:-3}
REF_THREADS_BIG=${REF_THREADS_BIG:-2}
PEER_BRUTE_MAX=${PEER_BRUTE_MAX:-22000}
SKIP_STATS=${SKIP_STATS:-0}
ROOT=$(cd "$(dirname "$0")/.." && pwd)
SCENE=${SCENE:-$ROOT/scenes/cornell_mcguire/scene.toml}
OBJ=${OBJ:-$(dirname "$SCENE")/CornellBox-Original.obj}
TOOLS=${TOOLS:-$ROOT/../shared/peer/tools}
PY=/usr/bin/python3                      # has numpy (python3-numpy)
PBIN=$PEER/build/renderer
PSTATS=$PEER/bin-stats/renderer
CAM="-vp 0 1 6.8 -vi 0 1 0 -vu 0 1 0 -fov 19.5"   # = scene.toml [camera]; -fov is vertical
REP=${REPORT:-$PEER/report}
RUNS=$REP/runs
DATA=$PEER/data
mkdir -p "$REP" "$RUNS" "$DATA"
export RAYON_NUM_THREADS=1
CSV=$REP/results.csv
echo "vpls,rep,pair,side,config,wall_s,user_s,sys_s,reported_s,render_s,err_vs_ml_brute,err_vs_peer_brute,avg_cut,shadow_rays_per_gp,load1_before,load1_after,other_cpu_cores,start_utc" > "$CSV"
log() { echo "[$(date -u +%H:%M:%S)] $*" >&2; }

# CPU busy jiffies (all cores) from /proc/stat
busy() { awk '/^cpu /{print $2+$3+$4+$7+$8+$9}' /proc/stat; }
HZ=$(getconf CLK_TCK)

# timed NAME cmd... : runs cmd, writes NAME.time (wall user sys), NAME.load
# (load1 before, load1 after, average cores used by other processes during the run)
timed() {
  local name=$1; shift
  local l0 b0 b1 l1
  l0=$(cut -d' ' -f1 /proc/loadavg); b0=$(busy)
  /usr/bin/time -f "%e %U %S" -o "$name.time" "$@" > "$name.log" 2>&1
  local rc=$?
  b1=$(busy); l1=$(cut -d' ' -f1 /proc/loadavg)
  read -r w u s < <(tail -1 "$name.time")
  local other
  other=$(awk -v b0="$b0" -v b1="$b1" -v hz="$HZ" -v u="$u" -v s="$s" -v w="$w" \
      'BEGIN{o=((b1-b0)/hz-u-s)/(w>0?w:1); if(o<0)o=0; printf "%.2f", o}')
  echo "$l0 $l1 $other" > "$name.load"
  [ $rc -eq 0 ] || log "FAILED ($rc): $*  (see $name.log)"
  return $rc
}

mrel() {   # mean_rel_error of IMAGE against REFERENCE
  "$ML" diff "$1" "$2" --json 2>/dev/null | $PY -c 'import json,sys; print(json.load(sys.stdin)["mean_rel_error"])'
}

# ours NAME N args... : manylight render on the saved VPLs, one thread
ours() {
  local name=$1 n=$2; shift 2
  timed "$RUNS/$name" "$ML" --threads 1 render "$SCENE" --load-vpls "$DATA/ml_$n.vpl" \
      --width 256 --height 256 --spp 1 "$@" -o "$RUNS/$name.exr" --stats "$RUNS/$name.json" -q
}
# peer NAME N args... : peer renderer on the converted VPLs, one thread; PFM -> EXR (+ emission)
peer() {
  local name=$1 n=$2; shift 2
  cp "$DATA/peer_$n.vpl" "$RUNS/$name.vpl"      # the peer would overwrite a missing file
  timed "$RUNS/$name" "${PEER_RENDERER:-$PBIN}" -threads 1 -i "$OBJ" -size 256 256 -fb RGB_FLOAT32 \
      -vplfile "$RUNS/$name.vpl" "$@" $CAM -o "$RUNS/$name.pfm"
  local rc=$?
  cmp -s "$DATA/peer_$n.vpl" "$RUNS/$name.vpl" || log "WARNING: peer changed its VPL file ($name)"
  rm -f "$RUNS/$name.vpl"
  $PY "$TOOLS/peer2exr.py" "$RUNS/$name.pfm" "$RUNS/$name.exr" "$DATA/emission.exr"
  return $rc
}

# record N REP PAIR SIDE CONFIG NAME : append one CSV row
record() {
  local n=$1 rep=$2 pair=$3 side=$4 cfg=$5 name=$6
  local f=$RUNS/$name
  read -r w u s < <(tail -1 "$f.time")
  read -r l0 l1 oth < "$f.load"
  local e_ml e_pb="" reported="" render="" cut="" rays=""
  e_ml=$(mrel "$f.exr" "$DATA/ml_brute_$n.exr")
  if [ "$side" = peer ]; then
    [ -f "$DATA/peer_brute_$n.exr" ] && [ "$name" != "peer_brute_$n" ] && e_pb=$(mrel "$f.exr" "$DATA/peer_brute_$n.exr")
    reported=$(grep -a '^render' "$f.log" | sed -E 's/.* ([0-9.]+) ms.*/\1/' | awk '{printf "%.3f", $1/1000}')
  else
    read -r reported render cut rays < <($PY - "$f.json" <<'EOF'
import json, sys
d = json.load(open(sys.argv[1]))
gp = d["gather_points"]["surface"] + d["gather_points"]["volume"]
cut = d.get("avg_cut_size")
print(d["time_s"]["total"], d["time_s"]["render"], "" if cut is None else round(cut, 2),
      round(d["shadow_rays"] / gp, 2) if gp else "")
EOF
)
  fi
  echo "$n,$rep,$pair,$side,\"$cfg\",$w,$u,$s,$reported,$render,$e_ml,$e_pb,$cut,$rays,$l0,$l1,$oth,$(date -u +%FT%TZ)" >> "$CSV"
  log "N=$n rep=$rep $pair $side: wall ${w}s err $e_ml load $l0 other-cpu $oth"
}

# ---------------------------------------------------------------- VPLs and references
$PY - "$DATA/empty.vpl" <<'EOF'
import struct, sys   # a manylight VPL file with no lights: our render of it is the emission alone
open(sys.argv[1], "wb").write(b"MLVPL\x00\x00\x01" + struct.pack("<4Q", 1, 0, 0, 0))
EOF
"$ML" --threads 1 render "$SCENE" --method brute --load-vpls "$DATA/empty.vpl" --width 256 --height 256 \
    -o "$DATA/emission.exr" -q || exit 1
AGR=$REP/agreement.csv
echo "vpls,ml_brute_wall_s,ml_brute_threads,peer_brute_wall_s,mean_rel_error,rel_rmse,p99_rel_error,frac_above_2pct,mean_rgb_rel_diff_r,mean_rgb_rel_diff_g,mean_rgb_rel_diff_b,load1_ml,load1_peer" > "$AGR"
for n in $NS; do
  log "VPLs: $n (scene bounces)"
  # the VPL set does not depend on the image size: a tiny render only to save them
  "$ML" --threads 1 render "$SCENE" --method brute --vpls "$n" --width 8 --height 8 \
      --save-vpls "$DATA/ml_$n.vpl" -o "$DATA/tiny_$n.exr" -q || exit 1
  $PY "$TOOLS/mlvpl2peer.py" "$DATA/ml_$n.vpl" "$DATA/peer_$n.vpl" >&2 || exit 1
  # reference: our brute force on these VPLs (1 thread, timed, up to PEER_BRUTE_MAX)
  if [ "$n" -le "$PEER_BRUTE_MAX" ]; then t=1; else t=$REF_THREADS_BIG; fi
  log "reference: manylight brute, $t thread(s)"
  timed "$RUNS/ml_brute_$n" "$ML" --threads $t render "$SCENE" --method brute --load-vpls "$DATA/ml_$n.vpl" \
      --width 256 --height 256 --spp 1 -o "$DATA/ml_brute_$n.exr" --stats "$RUNS/ml_brute_$n.json" -q || exit 1
  cp "$DATA/ml_brute_$n.exr" "$RUNS/ml_brute_$n.exr"
  if [ "$n" -le "$PEER_BRUTE_MAX" ]; then
    log "peer vplrenderer (brute force)"
    peer "peer_brute_$n" "$n" -renderer vplrenderer -spp 1
    cp "$RUNS/peer_brute_$n.exr" "$DATA/peer_brute_$n.exr"
    record "$n" 1 brute ours "brute" "ml_brute_$n"
    record "$n" 1 brute peer "vplrenderer" "peer_brute_$n"
    read -r lm _ _ < "$RUNS/ml_brute_$n.load"; read -r lp _ _ < "$RUNS/peer_brute_$n.load"
    "$ML" diff "$DATA/peer_brute_$n.exr" "$DATA/ml_brute_$n.exr" --json 2>/dev/null | $PY -c '
import json, sys
d = json.load(sys.stdin); r = d["mean_rgb_rel_diff"]
print(",".join(str(x) for x in [d["mean_rel_error"], d["rel_rmse"], d["p99_rel_error"], d["frac_above_2pct"], *r]))' \
      | sed "s/^/$n,$(cut -d' ' -f1 "$RUNS/ml_brute_$n.time"),1,$(cut -d' ' -f1 "$RUNS/peer_brute_$n.time"),/; s/\$/,$lm,$lp/" >> "$AGR"
  fi
done

# ---------------------------------------------------------------- the interleaved table
# pair | our config | our flags | peer config | peer flags (all before -renderer)
PAIRS=(
  "lightcuts-0.02|lightcuts --error 0.02 (default)|--method lightcuts|ctrenderer -error 0.02|-error 0.02 -renderer ctrenderer -spp 1"
  "lightcuts-0.01|lightcuts --error 0.01|--method lightcuts --error 0.01|ctrenderer -error 0.01|-error 0.01 -renderer ctrenderer -spp 1"
  "lightcuts-divisive|lightcuts --error 0.02 (default)|--method lightcuts|lcrenderer (fixed 1% avg-channel error)|-renderer lcrenderer -spp 1"
  "illumcut-sampling-0.02|lightcuts --error 0.02 (default)|--method lightcuts|icrenderer -error 0.02 -sampling sampling|-error 0.02 -sampling sampling -renderer icrenderer -spp 1"
  "illumcut-sampling-0.01|lightcuts --error 0.02 (default)|--method lightcuts|icrenderer -error 0.01 -sampling sampling|-error 0.01 -sampling sampling -renderer icrenderer -spp 1"
  "illumcut-full-0.02|lightcuts --error 0.01|--method lightcuts --error 0.01|icrenderer -error 0.02 -sampling full|-error 0.02 -sampling full -renderer icrenderer -spp 1"
  "mdlc|mdlc --error 0.02 (default), spp 1|--method mdlc|mdrenderer (fixed 1% per channel), spp 1|-renderer mdrenderer -spp 1"
  "lightslice-400|lightslice --slices 400 --columns 400|--method lightslice --slices 400 --columns 400|lsrenderer -seed 400 -budget 400 (defaults)|-seed 400 -budget 400 -renderer lsrenderer -spp 1"
  "lightslice-512x900|lightslice (defaults: 512 slices, 900 columns)|--method lightslice|lsrenderer -seed 512 -budget 900|-seed 512 -budget 900 -renderer lsrenderer -spp 1"
)
for n in $NS; do
  for rep in $(seq 1 "$REPS"); do
    for p in "${PAIRS[@]}"; do
      IFS='|' read -r pair ocfg oflags pcfg pflags <<< "$p"
      # shellcheck disable=SC2086
      ours "ml_${pair}_${n}_r$rep" "$n" $oflags && record "$n" "$rep" "$pair" ours "$ocfg" "ml_${pair}_${n}_r$rep"
      # shellcheck disable=SC2086
      peer "peer_${pair}_${n}_r$rep" "$n" $pflags && record "$n" "$rep" "$pair" peer "$pcfg" "peer_${pair}_${n}_r$rep"
    done
  done
done

# ---------------------------------------------------------------- cut statistics (22k, peer stats build)
CUTS=$REP/cutstats.csv
echo "vpls,program,config,avg_clusters_per_gp,avg_rays_per_gp,avg_ub_per_gp,render_s" > "$CUTS"
if [ "$SKIP_STATS" = 0 ] && [ -x "$PSTATS" ]; then
  n=22000
  for spec in "ct-0.02|-error 0.02 -renderer ctrenderer -spp 1" "ct-0.01|-error 0.01 -renderer ctrenderer -spp 1" \
              "lc|-renderer lcrenderer -spp 1" "ic-sampling-0.02|-error 0.02 -sampling sampling -renderer icrenderer -spp 1"; do
    IFS='|' read -r cfg fl <<< "$spec"
    # shellcheck disable=SC2086
    PEER_RENDERER=$PSTATS peer "stats_$cfg" $n $fl
    f=$RUNS/stats_$cfg.log
    echo "$n,peer-stats-build,$cfg,$(grep -a 'Avg clusters/gatherpoints' "$f" | awk '{print $NF}'),$(grep -a 'Avg rays/gatherpoints' "$f" | awk '{print $NF}'),$(grep -a 'Avg ub/gatherpoints' "$f" | awk '{print $NF}'),$(grep -a '^render' "$f" | sed -E 's/.* ([0-9.]+) ms.*/\1/' | awk '{printf "%.3f", $1/1000}')" >> "$CUTS"
  done
fi

# ---------------------------------------------------------------- report
$PY - "$REP" "$REPS" "$ML" "$PBIN" <<'EOF'
import csv, statistics as st, sys, os, platform, subprocess
rep_dir, reps, ml, pbin = sys.argv[1], int(sys.argv[2]), sys.argv[3], sys.argv[4]
rows = list(csv.DictReader(open(os.path.join(rep_dir, "results.csv"))))
def f(x):
    try: return float(x)
    except (TypeError, ValueError): return None
def med(xs):
    xs = [x for x in xs if x is not None]
    return st.median(xs) if xs else None
def fmt(x, p=2, pct=False):
    if x is None: return "–"
    return f"{100*x:.{p}f}%" if pct else f"{x:.{p}f}"
import json, re
def prep_s(r):
    """ours: light-tree build (tree_build_s in --stats); peer: sum of its printed 'preprocess ... took' lines"""
    name = ("ml_" if r["side"] == "ours" else "peer_") + f"{r['pair']}_{r['vpls']}_r{r['rep']}"
    if r["pair"] == "brute": return None
    try:
        if r["side"] == "ours":
            return json.load(open(os.path.join(rep_dir, "runs", name + ".json"))).get("tree_build_s")
        txt = open(os.path.join(rep_dir, "runs", name + ".log"), errors="replace").read()
        ms = [float(x) for x in re.findall(r"preprocess for .*? took: ([0-9.]+) ms", txt)]
        return sum(ms) / 1000 if ms else None
    except OSError:
        return None
groups = {}
for r in rows:
    groups.setdefault((int(r["vpls"]), r["pair"]), {}).setdefault(r["side"], []).append(r)
order = ["brute", "lightcuts-0.02", "lightcuts-0.01", "lightcuts-divisive", "illumcut-sampling-0.02",
         "illumcut-sampling-0.01", "illumcut-full-0.02", "mdlc", "lightslice-400", "lightslice-512x900"]
out = []
out.append("# manylight vs the C++ peer (IlluminationCut, winmad/IlluminationCut): one run, identical VPLs\n")
out.append(f"Generated by `peer-table.sh` (PEER={os.environ.get('PEER')}, ML={ml}). Scene "
           "`scenes/cornell_mcguire/scene.toml` (peer: `CornellBox-Original.obj`, camera `-vp 0 1 6.8 -vi 0 1 0 "
           "-vu 0 1 0 -fov 19.5`), 256×256, 1 spp (pixel centres on both), one thread each "
           "(`manylight --threads 1`, `RAYON_NUM_THREADS=1`; peer `-threads 1`), VPLs generated by manylight "
           "(scene bounces, seed 1) and converted with `mlvpl2peer.py`. Runs interleaved ours, peer, ours, peer …; "
           f"{reps} repetitions per cell, medians quoted (brute: 1 run).\n")
out.append("**Times** are wall time of the whole process (`/usr/bin/time -f %e`; scene load, BVH, light tree, "
           "render, image write). *ours reported* = `time_s.total` from `--stats`; *peer reported* = the peer's "
           "printed `render … ms`. **Errors** are `manylight diff` `mean_rel_error` against OUR brute force on the "
           "same VPLs (peer images: `peer2exr.py`, mirrored, plus our emission-only image, since the peer draws no "
           "emitters); *peer err (own ref)* is against the peer's vplrenderer on the same VPLs. "
           "*cpu s* = user+sys CPU time of the process (less sensitive than wall time to other "
           "load on this 2-core machine). **ratio** = median peer / median ours (>1: ours faster). **load** = 1-min loadavg before "
           "the runs of the cell (min–max), and *other cores* = mean CPU cores used by other processes during "
           "them (from /proc/stat minus the run's own user+sys).\n")
out.append("| VPLs | method | ours config | ours wall s | ours cpu s | ours reported s | ours err | peer config | peer wall s | peer cpu s | peer reported s | peer err | peer err (own ref) | ratio peer/ours (wall) | ratio (cpu) | load1 | other cores |")
out.append("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
for n in sorted({k[0] for k in groups}):
    for pair in order:
        g = groups.get((n, pair))
        if not g: continue
        o, p = g.get("ours", []), g.get("peer", [])
        ow, pw = med([f(r["wall_s"]) for r in o]), med([f(r["wall_s"]) for r in p])
        loads = [f(r["load1_before"]) for r in o + p]
        oth = [f(r["other_cpu_cores"]) for r in o + p]
        oth = [x for x in oth if x is not None]
        ratio = pw / ow if ow and pw else None
        cpu = lambda rs: med([f(r["user_s"]) + f(r["sys_s"]) for r in rs])
        oc, pc = cpu(o), cpu(p)
        cratio = pc / oc if oc and pc else None
        out.append("| " + " | ".join([
            f"{n:,}", pair, o[0]["config"] if o else "–", fmt(ow), fmt(oc), fmt(med([f(r["reported_s"]) for r in o])),
            fmt(med([f(r["err_vs_ml_brute"]) for r in o]), 2, True), p[0]["config"] if p else "–", fmt(pw), fmt(pc),
            fmt(med([f(r["reported_s"]) for r in p])), fmt(med([f(r["err_vs_ml_brute"]) for r in p]), 2, True),
            fmt(med([f(r["err_vs_peer_brute"]) for r in p]), 2, True), fmt(ratio) + "×" if ratio else "–",
            fmt(cratio) + "×" if cratio else "–",
            f"{min(loads):.2f}–{max(loads):.2f}" if loads else "–",
            f"{st.mean(oth):.2f} (max {max(oth):.2f})" if oth else "–"]) + " |")
out.append("")
# repetition spread
out.append("Spread of the wall times over the repetitions (min–max, s):\n")
out.append("| VPLs | method | ours | peer | peer err min–max |")
out.append("|---|---|---|---|---|")
for n in sorted({k[0] for k in groups}):
    for pair in order:
        g = groups.get((n, pair))
        if not g or pair == "brute": continue
        ow = [f(r["wall_s"]) for r in g.get("ours", [])]; pw = [f(r["wall_s"]) for r in g.get("peer", [])]
        pe = [f(r["err_vs_ml_brute"]) for r in g.get("peer", [])]
        out.append(f"| {n:,} | {pair} | {min(ow):.2f}–{max(ow):.2f} | {min(pw):.2f}–{max(pw):.2f} | "
                   f"{100*min(pe):.2f}–{100*max(pe):.2f}% |")
out.append("")
out.append("Light-tree build / clustering preprocess inside those wall times (median s; ours `tree_build_s`, "
           "peer the sum of its printed `Clustering preprocess … took` lines, which its printed `render` excludes):\n")
out.append("| VPLs | method | ours tree build s | peer preprocess s |")
out.append("|---|---|---|---|")
for n in sorted({k[0] for k in groups}):
    for pair in order:
        g = groups.get((n, pair))
        if not g or pair == "brute": continue
        out.append(f"| {n:,} | {pair} | {fmt(med([prep_s(r) for r in g.get('ours', [])]), 3)} | "
                   f"{fmt(med([prep_s(r) for r in g.get('peer', [])]), 3)} |")
out.append("")
agr = list(csv.DictReader(open(os.path.join(rep_dir, "agreement.csv"))))
if agr:
    out.append("## Image agreement: brute force, ours vs the peer's vplrenderer, same VPLs\n")
    out.append("| VPLs | mean rel. error | rel. RMSE | p99 rel. error | pixels > 2% | mean RGB diff (peer vs ours) |")
    out.append("|---|---|---|---|---|---|")
    for a in agr:
        out.append(f"| {int(a['vpls']):,} | {100*float(a['mean_rel_error']):.3f}% | {100*float(a['rel_rmse']):.3f}% | "
                   f"{100*float(a['p99_rel_error']):.2f}% | {100*float(a['frac_above_2pct']):.2f}% | "
                   + ", ".join(f"{100*float(a[c]):+.3f}%" for c in ("mean_rgb_rel_diff_r", "mean_rgb_rel_diff_g", "mean_rgb_rel_diff_b")) + " |")
    out.append("")
cuts = list(csv.DictReader(open(os.path.join(rep_dir, "cutstats.csv"))))
ours_lc = [r for r in rows if r["vpls"] == "22000" and r["side"] == "ours" and r["pair"] in ("lightcuts-0.02", "lightcuts-0.01")]
if cuts or ours_lc:
    out.append("## Cut sizes at 22k VPLs\n")
    out.append("| program | config | avg cut (nodes / gather point) | shadow rays / gather point | render s |")
    out.append("|---|---|---|---|---|")
    seen = set()
    for r in ours_lc:
        if r["config"] in seen: continue
        seen.add(r["config"])
        same = [x for x in ours_lc if x["config"] == r["config"]]
        out.append(f"| manylight | {r['config']} | {r['avg_cut']} | {r['shadow_rays_per_gp']} | "
                   f"{fmt(med([f(x['render_s']) for x in same]))} (time_s.render, median) |")
    for c in cuts:
        out.append(f"| peer (stats build) | {c['config']} | {c['avg_clusters_per_gp']} | {c['avg_rays_per_gp']} | {c['render_s']} (printed render) |")
    out.append("")
out.append("## Notes\n")
out.append("- manylight's `--error` default is 0.02, so \"default\" and `--error 0.02` are one setting; the second "
           "Lightcuts level run is `--error 0.01`.")
out.append("- The peer's `lcrenderer` and `mdrenderer` do not read `-error`: lc uses its constructor default (1%, "
           "average over channels, max cut 1,000,000), md a hard-coded 1% per channel (max cut 10,000 pairs). Only "
           "`ctrenderer` and `icrenderer` read `-error`.")
out.append("- The peer seeds its random numbers with `time(NULL)`: ct, ic and ls errors vary from run to run (spread "
           "table); manylight's runs are deterministic.")
out.append("- MDLC at 1 spp on both (the peer's mdrenderer works at 1 spp): each pixel's gather tree is one point, "
           "so this is MDLC's least favourable case in both programs.")
out.append("- The peer's clamping distance was set to 0.0001 (edit 6 of the build notes), i.e. unclamped like manylight.")
out.append("- Pairs are matched by intent, not by an error search: compare the error columns before reading a ratio.")
out.append("")
out.append("Raw data: `results.csv` (every run), `agreement.csv`, `cutstats.csv`; images, logs and stats JSON in `runs/`.\n")
try:
    host = platform.node(); cpu = [l for l in open("/proc/cpuinfo") if l.startswith("model name")][0].split(":")[1].strip()
    out.append(f"Host: {host}, {os.cpu_count()} cores ({cpu}).")
except Exception:
    pass
open(os.path.join(rep_dir, "README.md"), "w").write("\n".join(out) + "\n")
print(os.path.join(rep_dir, "README.md"))
EOF
