#!/usr/bin/env python3
"""paw4d from Python vs the Python stack a user would otherwise write, on the same arrays.

  PYTHONPATH=build/python /usr/bin/python3 bench/python_bench.py [--repeats N]

- chamfer: paw4d.chamfer (both directions, accuracy/completeness/Chamfer/squared/3 F-scores) vs
  scipy cKDTree (build both trees, query both ways, the same outputs from the distances), at 1
  thread (paw4d.set_num_threads(1), workers=1) and all cores (0 / workers=-1).
- ssim: paw4d.ssim vs skimage structural_similarity(gaussian_weights=True, sigma=1.5,
  use_sample_covariance=False, data_range=255, channel_axis=2) on one uint8 RGB frame pair.
- binding overhead: the time of a call whose C++ work is negligible (1x1 masks, 1-point sets,
  a 3-point Umeyama) next to a pure-Python function call of the same arity.
Prints the machine, the load, the best of N runs (wall seconds) and the ratios, all measured in
this one run (the machine is shared: compare ratios, not absolute times).
"""
import argparse
import os
import time

import numpy as np
from scipy.spatial import cKDTree
from skimage.metrics import structural_similarity

import paw4d

THRESHOLDS = (0.01, 0.02, 0.05)


def best_of(repeats, fn):
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return min(times)


def per_call(calls, fn):
    """Best of 5 batches of `calls` calls, seconds per call."""
    return best_of(5, lambda: [fn() for _ in range(calls)]) / calls


def scipy_chamfer(p, g, workers):
    d_pg = cKDTree(g).query(p, workers=workers)[0]
    d_gp = cKDTree(p).query(g, workers=workers)[0]
    out = {"accuracy": d_pg.mean(), "completeness": d_gp.mean()}
    out["chamfer"] = (out["accuracy"] + out["completeness"]) / 2
    out["chamfer_sq"] = (d_pg ** 2).mean() + (d_gp ** 2).mean()
    for t in THRESHOLDS:
        precision, recall = (d_pg < t).mean(), (d_gp < t).mean()
        out[t] = 2 * precision * recall / (precision + recall) if precision + recall else 0.0
    return out


def surface_points(n, seed):
    """Samples of an animal-sized body (elongated icosphere-like ellipsoid, 1.2 m long)."""
    rng = np.random.default_rng(seed)
    x = rng.normal(size=(n, 3))
    x /= np.linalg.norm(x, axis=1, keepdims=True)
    return x * [0.6, 0.2, 0.25] + [0, 0, 0.4]


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=7)
    args = parser.parse_args()
    cpu = next((l.split(":", 1)[1].strip() for l in open("/proc/cpuinfo") if l.startswith("model name")), "?")
    print(f"machine: {os.cpu_count()} cores, {cpu}, load {os.getloadavg()}, paw4d {paw4d.__version__} "
          f"({paw4d.git_hash})")

    for n in (10_000, 100_000):
        p, g = surface_points(n, 1), surface_points(n, 2) * 1.02 + 0.01
        for threads, workers in ((1, 1), (0, -1)):
            paw4d.set_num_threads(threads)
            ours = best_of(args.repeats, lambda: paw4d.chamfer(p, g, THRESHOLDS))
            theirs = best_of(args.repeats, lambda: scipy_chamfer(p, g, workers))
            label = "1 thread" if threads == 1 else f"all cores (threads {paw4d.get_num_threads()})"
            print(f"chamfer {n:>7,}/{n:,} points, {label:<24}: paw4d {ours * 1e3:8.2f} ms  "
                  f"scipy cKDTree {theirs * 1e3:8.2f} ms  ratio scipy/paw4d {theirs / ours:5.2f}")
        paw4d.set_num_threads(0)
        r, s = paw4d.chamfer(p, g, THRESHOLDS), scipy_chamfer(p, g, 1)
        assert abs(r["chamfer"] - s["chamfer"]) <= 1e-12 * s["chamfer"], "chamfer disagrees with scipy"

    rng = np.random.default_rng(3)
    for h, w in ((512, 512), (1080, 1920)):
        a = rng.integers(0, 256, (h, w, 3), dtype=np.uint8)
        b = np.clip(a.astype(np.int16) + rng.integers(-20, 21, a.shape), 0, 255).astype(np.uint8)
        paw4d.set_num_threads(1)
        ours = best_of(args.repeats, lambda: paw4d.ssim(b, a))
        paw4d.set_num_threads(0)
        theirs = best_of(args.repeats, lambda: structural_similarity(
            a, b, channel_axis=2, gaussian_weights=True, sigma=1.5, use_sample_covariance=False, data_range=255))
        print(f"ssim {w}x{h} RGB uint8, 1 thread: paw4d {ours * 1e3:8.2f} ms  skimage {theirs * 1e3:8.2f} ms  "
              f"ratio skimage/paw4d {theirs / ours:5.2f}")

    def python_noop(x, y):
        return None
    m1 = np.ones((1, 1), bool)
    p1 = np.zeros((1, 3))
    p3 = np.eye(3)
    calls = 20_000
    noop = per_call(calls, lambda: python_noop(m1, m1))
    for name, fn in (("iou(1x1 masks)", lambda: paw4d.iou(m1, m1)),
                     ("chamfer(1 point, 1 point)", lambda: paw4d.chamfer(p1, p1)),
                     ("umeyama(3 points, se3)", lambda: paw4d.umeyama(p3, p3, "se3")),
                     ("get_num_threads()", paw4d.get_num_threads)):
        t = per_call(calls, fn)
        print(f"per call {name:<28}: {t * 1e6:7.2f} us  (pure-Python call of two arguments {noop * 1e6:.2f} us)")


if __name__ == "__main__":
    main()
