#!/usr/bin/env bash
# Generator throughput on a sample of real jobs (docs/performance.md "Generator"): per-job
# breakdown from `paw4d-gen render --timing-json` (Blender start-up, scene build, Cycles render
# per frame, per-frame updates, our C++ geometry, writing), and Cycles' persistent data on/off on
# the same job in the same run.
#
#   bench/gen_throughput.sh BUILD_DIR OUT_DIR [quick]
#
# Sources: the built-in procedural animals (9k vertices, DeformingThings4D layout). Runs:
#   small/    4 jobs (dog/fox x walk/trot, one camera mode each), FRAMES (12) frames, 128x128, 8 spp
#   medium/   1 job, MED_FRAMES (8) frames, 256x256, 16 spp, persistent data ON   } same job, same
#   medium_np 1 job, MED_FRAMES (8) frames, 256x256, 16 spp, persistent data OFF  } plan, back to back
#   paper/    1 job, PAPER_FRAMES (4) frames, 512x512, 64 spp (the paper's setting)
# "quick" shrinks every run (2 jobs, 6 frames; paper 2 frames) for a smoke test. RUNS="small paper"
# (environment) picks runs; the summary lists the runs that have a timing file.
# Writes OUT_DIR/<run>.timing.json, OUT_DIR/load.txt (load average before/after each run) and
# prints a summary table. Run Blender niced on shared machines: nice -n 10 bench/gen_throughput.sh ...
set -euo pipefail
BUILD=${1:?usage: gen_throughput.sh BUILD_DIR OUT_DIR [quick]}
OUT=${2:?usage: gen_throughput.sh BUILD_DIR OUT_DIR [quick]}
QUICK=${3:-}
RUNS=${RUNS:-small medium medium_np paper}
GEN="$BUILD/bin/paw4d-gen"
[ -x "$GEN" ] || { echo "gen_throughput.sh: $GEN not built (cmake --build $BUILD --target paw4d-gen)" >&2; exit 2; }
mkdir -p "$OUT"
frames=${FRAMES:-12}; med_frames=${MED_FRAMES:-8}; paper_frames=${PAPER_FRAMES:-4}
[ "$QUICK" = quick ] && { frames=6; med_frames=4; paper_frames=2; }

"$GEN" animals --out "$OUT/src" --species dog,fox --actions walk,trot --identities 1 --frames 60 --vertices 9000 >/dev/null
touch "$OUT/load.txt"
run() {  # run NAME PLAN_ARGS... ; env PAW4D_BENCH_NO_PERSISTENT_DATA passes through
  local name=$1
  shift
  case " $RUNS " in *" $name "*) ;; *) return 0 ;; esac
  # --min-duration 0: the short sample runs keep their few frames.
  "$GEN" plan --source "$OUT/src" --out "$OUT/$name.plan.json" --num-ablation 0 --min-duration 0.01 "$@" >/dev/null
  rm -rf "$OUT/$name"
  echo "$name start: $(cut -d' ' -f1-3 /proc/loadavg)" >>"$OUT/load.txt"
  "$GEN" render --plan "$OUT/$name.plan.json" --out "$OUT/$name" --timing-json "$OUT/$name.timing.json" >/dev/null
  echo "$name end:   $(cut -d' ' -f1-3 /proc/loadavg)" >>"$OUT/load.txt"
}
small_allow="$OUT/small.allow"
if [ "$QUICK" = quick ]; then ls "$OUT/src" | grep _walk >"$small_allow"; else ls "$OUT/src" | grep -v '\.' >"$small_allow"; fi
one_allow="$OUT/one.allow"
ls "$OUT/src" | grep '^dog.*_walk$' | head -1 >"$one_allow"

run small --allow-list "$small_allow" --modes-per-source 1 --max-frames "$frames" --width 128 --height 128 --samples 8
run medium --allow-list "$one_allow" --camera-modes follow --max-frames "$med_frames" --width 256 --height 256 --samples 16
PAW4D_BENCH_NO_PERSISTENT_DATA=1 run medium_np --allow-list "$one_allow" --camera-modes follow --max-frames "$med_frames" \
  --width 256 --height 256 --samples 16
run paper --allow-list "$one_allow" --camera-modes follow --max-frames "$paper_frames" --width 512 --height 512 --samples 64

/usr/bin/python3 - "$OUT" <<'EOF'
import json, os, sys
out = sys.argv[1]
print("| run | job | frames | total s | start-up s (CPU) | scene build s | Cycles render s: frame 0 / later mean (CPU) | per-frame updates s | other Blender s | our C++ geometry s | writing s | outside render (wall) | outside render (CPU) |")
print("|---|---|---|---|---|---|---|---|---|---|---|---|---|")
def mean(x):
    return sum(x) / max(len(x), 1)
for run in ("small", "medium", "medium_np", "paper"):
    if not os.path.exists(f"{out}/{run}.timing.json"):
        continue
    t = json.load(open(f"{out}/{run}.timing.json"))
    for j in t["jobs"] + [dict(t["totals"], name="(all)")]:
        fr, fc = j.get("frame_render_s") or [], j.get("frame_render_cpu_s") or []
        per = f"{fr[0]:.2f} / {mean(fr[1:]):.2f} ({fc[0]:.1f} / {mean(fc[1:]):.1f})" if fr and fc else f"{j['blender_render_s']:.1f} total"
        # CPU share outside render(): Blender start-up + scene build CPU, plus our C++ and the
        # other Blender wall times (single-threaded: wall ~ CPU) against the job's CPU total.
        outside_cpu = j["blender_startup_cpu_s"] + j["scene_build_cpu_s"] + j["prepare_s"] + j["convert_s"] + j["blender_other_s"]
        cpu_total = outside_cpu + j["blender_render_cpu_s"]
        print(f"| {run}{'' if j.get('persistent_data', True) else ' (no persistent data)'} | {j['name']} | {j['frames']} | {j['total_s']:.1f} | "
              f"{j['blender_startup_s']:.2f} ({j['blender_startup_cpu_s']:.2f}) | {j['scene_build_s']:.2f} | {per} | {j['frame_update_s']:.3f} | "
              f"{j['blender_other_s']:.2f} | {j['prepare_s']:.2f} | {j['convert_s']:.2f} | {100 * j['outside_render_fraction']:.1f} % | "
              f"{100 * outside_cpu / max(cpu_total, 1e-9):.1f} % |")
EOF
cat "$OUT/load.txt"
