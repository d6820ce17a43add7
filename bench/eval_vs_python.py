#!/usr/bin/python3
"""Times the Python stack a user would otherwise write on the exact inputs bench_eval exports.

    bench_eval --export DIR && /usr/bin/python3 bench/eval_vs_python.py DIR
Prints one line per kernel: median wall ms over repetitions (same machine, same run).
"""
import json
import sys
import time

import numpy as np


CPU = {}  # name -> median process CPU ms (all threads), for the single-thread comparisons


def median_ms(fn, reps=5, name=None):
    """Median wall ms; with `name`, also records the median process CPU ms in CPU[name]."""
    times, cpu = [], []
    for _ in range(reps):
        t0, c0 = time.perf_counter(), time.process_time()
        fn()
        times.append((time.perf_counter() - t0) * 1000)
        cpu.append((time.process_time() - c0) * 1000)
    if name:
        CPU[name] = float(np.median(cpu))
    return float(np.median(times))


d = sys.argv[1]
out = {}
P = np.load(d + "/pred_samples.npy")
G = np.load(d + "/gt_samples.npy")

from scipy.spatial import cKDTree


THRESHOLDS = (0.01, 0.02, 0.05)  # metres, as FscoreThresholds()


def scores(a, b):
    """The same outputs as ChamferFromDistances: accuracy, completeness, Chamfer, squared
    Chamfer and the F-scores, from the two nearest-distance arrays."""
    out = [a.mean(), b.mean(), 0.5 * (a.mean() + b.mean()), (a * a).mean() + (b * b).mean()]
    for t in THRESHOLDS:
        p, r = (a < t).mean(), (b < t).mean()
        out.append(2 * p * r / (p + r) if p + r > 0 else 0.0)
    return out


def chamfer_scipy(workers):
    a = cKDTree(G).query(P, workers=workers)[0]
    b = cKDTree(P).query(G, workers=workers)[0]
    return scores(a, b)


out["chamfer_scipy_ms"] = median_ms(lambda: chamfer_scipy(1), reps=9, name="chamfer_scipy_cpu_ms")
out["chamfer_scipy_all_cores_ms"] = median_ms(lambda: chamfer_scipy(-1), reps=9)
out["chamfer_scipy_value"] = chamfer_scipy(1)[2]

try:
    import open3d as o3d

    def pc(a):
        return o3d.geometry.PointCloud(o3d.utility.Vector3dVector(a))

    def chamfer_o3d():
        p, g = pc(P), pc(G)
        a = np.asarray(p.compute_point_cloud_distance(g))
        b = np.asarray(g.compute_point_cloud_distance(p))
        return scores(a, b)

    out["chamfer_open3d_ms"] = median_ms(chamfer_o3d, reps=9)

    grid = np.load(d + "/grid.npy")
    lo, hi, h = grid[:3], grid[3:6], grid[6]
    first = np.floor(lo / h - 0.5).astype(int) - 1
    last = np.ceil(hi / h - 0.5).astype(int) + 1
    axes = [(np.arange(first[k], last[k] + 1) + 0.5) * h for k in range(3)]
    pts = np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, 3).astype(np.float32)

    def mesh(name):
        v = np.load(d + f"/{name}_vertices.npy").astype(np.float32)
        f = np.load(d + f"/{name}_faces.npy").astype(np.uint32)
        return o3d.t.geometry.TriangleMesh(o3d.core.Tensor(v), o3d.core.Tensor(f))

    def iou3d_o3d():
        occ = []
        for name in ("pred", "gt"):
            scene = o3d.t.geometry.RaycastingScene()
            scene.add_triangles(mesh(name))
            occ.append(scene.compute_occupancy(o3d.core.Tensor(pts)).numpy() > 0.5)
        return (occ[0] & occ[1]).sum() / (occ[0] | occ[1]).sum()

    # Sanity check: some Open3D builds (Debian 12's 0.16 on this VM) report zero ray
    # intersections, so every point is "outside"; timing them would be meaningless.
    probe = o3d.t.geometry.RaycastingScene()
    probe.add_triangles(o3d.t.geometry.TriangleMesh.from_legacy(o3d.geometry.TriangleMesh.create_sphere(1.0)))
    if probe.compute_occupancy(o3d.core.Tensor(np.zeros((1, 3), np.float32))).numpy()[0] > 0.5:
        out["iou3d_open3d_ms"] = median_ms(iou3d_o3d, reps=3)
        out["iou3d_open3d_value"] = float(iou3d_o3d())
    else:
        out["iou3d_open3d_broken"] = "RaycastingScene.compute_occupancy says a sphere's centre is outside"
    out["iou3d_points"] = int(len(pts))
except ImportError:
    pass

from skimage.metrics import peak_signal_noise_ratio, structural_similarity

A = np.load(d + "/img_a.npy")
B = np.load(d + "/img_b.npy")


def images():
    peak_signal_noise_ratio(A, B, data_range=255)
    structural_similarity(A, B, channel_axis=2, gaussian_weights=True, sigma=1.5,
                          use_sample_covariance=False, data_range=255)


out["psnr_ssim_skimage_ms"] = median_ms(images, name="psnr_ssim_skimage_cpu_ms")
out["python_threads_note"] = "scipy workers=1 and workers=-1 (all cores); Open3D and skimage as they run by default"
out["iou3d_cpp_value"] = float(np.load(d + "/iou3d.npy")[0])
out.update(CPU)
print(json.dumps(out, indent=1))
