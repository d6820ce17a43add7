#!/usr/bin/env bash
# Before/after figures of the ORMA motion-stage kernels on a shared machine: runs two bench_recon
# binaries (e.g. built from two commits) alternately, ROUNDS times each, pinned to one core
# (`taskset -c 0`: TBB then uses one thread), and prints per benchmark the median and the
# minimum of the main thread's CPU time and of the wall time per frame-iteration, with the load
# average before and after. CPU time is what docs/performance.md compares under load: wall time
# grows with the other processes on the core, CPU time much less (cache sharing still inflates it).
#
#   bench/recon_before_after.sh OLD/bench_recon NEW/bench_recon [ROUNDS=5] [FILTER]
set -euo pipefail
old=${1:?usage: $0 OLD_BENCH NEW_BENCH [ROUNDS] [FILTER]}
new=${2:?usage: $0 OLD_BENCH NEW_BENCH [ROUNDS] [FILTER]}
rounds=${3:-5}
filter=${4:-FrameIteration/256}
for b in "$old" "$new"; do
  [[ -x $b ]] || { echo "error: $b is not an executable bench_recon (build it with cmake --build BUILD --target bench_recon)" >&2; exit 2; }
done
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
echo "load before: $(cut -d' ' -f1-3 /proc/loadavg)"
for ((i = 0; i < rounds; ++i)); do
  for tag in old new; do
    bin=$old
    [[ $tag == new ]] && bin=$new
    taskset -c 0 "$bin" --benchmark_filter="$filter" --benchmark_min_time=1 --benchmark_format=csv 2>/dev/null |
      grep '^"BM_' >>"$tmp/$tag.csv"
  done
done
echo "load after: $(cut -d' ' -f1-3 /proc/loadavg)"
/usr/bin/python3 - "$tmp/old.csv" "$tmp/new.csv" <<'PY'
import csv, statistics, sys
def load(path):
    rows = {}
    for r in csv.reader(open(path)):
        rows.setdefault(r[0], []).append((float(r[2]), float(r[3])))  # real_time, cpu_time (ms)
    return rows
old, new = load(sys.argv[1]), load(sys.argv[2])
print("| benchmark | old CPU ms (median / min) | new CPU ms (median / min) | new/old CPU (median) | old wall ms (median) | new wall ms (median) | runs |")
print("|---|---|---|---|---|---|---|")
for name in old:
    if name not in new:
        continue
    oc = [c for _, c in old[name]]; nc = [c for _, c in new[name]]
    ow = [w for w, _ in old[name]]; nw = [w for w, _ in new[name]]
    print(f"| {name.strip(chr(34))} | {statistics.median(oc):.2f} / {min(oc):.2f} | {statistics.median(nc):.2f} / {min(nc):.2f} "
          f"| {statistics.median(nc) / statistics.median(oc):.2f} | {statistics.median(ow):.1f} | {statistics.median(nw):.1f} | {len(oc)} |")
PY
