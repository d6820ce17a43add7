#!/bin/sh
# Side-by-side timing of the evaluator kernels and the Python stack on the same inputs, in one
# run on one machine (docs/performance.md, "## Evaluator").
#   bench/eval_vs_python.sh [BUILD_DIR]
set -eu
build=${1:-build}
dir=$(mktemp -d)
uptime
"$build/bench/bench_eval" --export "$dir" \
  --benchmark_out="$dir/cpp.json" --benchmark_out_format=json
/usr/bin/python3 "$(dirname "$0")/eval_vs_python.py" "$dir" > "$dir/python.json"
/usr/bin/python3 - "$dir" <<'PY'
import json, sys
d = sys.argv[1]
runs = [b for b in json.load(open(d + "/cpp.json"))["benchmarks"] if b.get("run_type") != "aggregate"]
cpp = {b["run_name"]: b["real_time"] for b in runs}
cpu = {b["run_name"]: b["cpu_time"] for b in runs}  # main thread CPU: all the work at 1 thread
py = json.load(open(d + "/python.json"))
def ratio(name, c, note):
    if name in py and c in cpp:
        print(f"{name:28s} python {py[name]:9.1f} ms   ours {cpp[c]:9.1f} ms   ratio {py[name] / cpp[c]:6.1f}x {note}")
ratio("chamfer_scipy_ms", "BM_Chamfer10k/1/real_time", "(scipy workers=1 vs ours 1 thread)")
ratio("chamfer_scipy_ms", "BM_Chamfer10k/2/real_time", "(scipy workers=1 vs ours 2 threads)")
ratio("chamfer_scipy_all_cores_ms", "BM_Chamfer10k/2/real_time", "(scipy workers=-1 vs ours 2 threads)")
ratio("chamfer_open3d_ms", "BM_Chamfer10k/2/real_time", "(Open3D default threads vs ours 2 threads)")
ratio("iou3d_open3d_ms", "BM_IoU3dDefaultGrid", "")
ratio("psnr_ssim_skimage_ms", "BM_ImageMetrics512/real_time", "(both 1 thread)")
# Single-thread work measured as CPU time on both sides (less sensitive to other load).
for name, c in (("chamfer_scipy_cpu_ms", "BM_Chamfer10k/1/real_time"), ("psnr_ssim_skimage_cpu_ms", "BM_ImageMetrics512/real_time")):
    if name in py and c in cpu:
        print(f"{name:28s} python {py[name]:9.1f} ms   ours {cpu[c]:9.1f} ms   ratio {py[name] / cpu[c]:6.1f}x (CPU time, 1 thread each)")
print("iou3d values: open3d (ray parity)", py.get("iou3d_open3d_value", py.get("iou3d_open3d_broken")),
      " ours", py["iou3d_cpp_value"], " grid points", py.get("iou3d_points"))
for k in ("BM_ChamferOldKdTree10k/real_time", "BM_SampleSurface2x10k", "BM_AllImageMetrics512/real_time",
          "BM_IoU3dDefaultGrid"):
    if k in cpp: print(f"{k:50s} {cpp[k]:9.1f} ms")
for n in (1, 2):
    s, d = f"BM_Sequence60AllMetrics/{n}/iterations:2/real_time", f"BM_Sequence60DecodeOnly/{n}/iterations:3/real_time"
    if s in cpp and d in cpp:
        print(f"sequence, {n} thread(s): score {cpp[s]:9.1f} ms  decode {cpp[d]:9.1f} ms  ratio {cpp[s] / cpp[d]:5.2f}x (wall)")
    if n == 1 and s in cpu and d in cpu:
        print(f"sequence, 1 thread: score {cpu[s]:9.1f} ms  decode {cpu[d]:9.1f} ms  ratio {cpu[s] / cpu[d]:5.2f}x (CPU time)")
PY
echo "raw results in $dir"
