#!/bin/sh
# Side-by-side timing of the evaluator kernels and the Python stack on the same inputs, in one
# run on one machine (docs/performance.md, "## Evaluator").
#   bench/eval_vs_python.sh [BUILD_DIR]
set -eu
build=${1:-build}
dir=$(mktemp -d)
"$build/bench/bench_eval" --export "$dir" \
  --benchmark_out="$dir/cpp.json" --benchmark_out_format=json
/usr/bin/python3 "$(dirname "$0")/eval_vs_python.py" "$dir" > "$dir/python.json"
/usr/bin/python3 - "$dir" <<'PY'
import json, sys
d = sys.argv[1]
cpp = {b["run_name"]: b["real_time"] for b in json.load(open(d + "/cpp.json"))["benchmarks"]
       }
py = json.load(open(d + "/python.json"))
def ratio(name, c):
    if name in py and c in cpp:
        print(f"{name:24s} python {py[name]:9.1f} ms   ours {cpp[c]:9.1f} ms   ratio {py[name] / cpp[c]:6.1f}x")
ratio("chamfer_scipy_ms", "BM_ChamferKdTree10k")
ratio("chamfer_open3d_ms", "BM_ChamferKdTree10k")
ratio("iou3d_open3d_ms", "BM_IoU3dDefaultGrid")
ratio("psnr_ssim_skimage_ms", "BM_ImageMetrics512")
print("iou3d values: open3d (ray parity)", py.get("iou3d_open3d_value", py.get("iou3d_open3d_broken")),
      " ours (winding number)", py["iou3d_cpp_value"], " grid points", py.get("iou3d_points"))
for k in ("BM_Sequence60AllMetrics/2/iterations:1/real_time",
          "BM_Sequence60DecodeOnly/real_time"):
    if k in cpp: print(f"{k:50s} {cpp[k]:9.1f} ms")
PY
echo "raw results in $dir"
