#!/usr/bin/python3
"""Where the trajectory error of a prediction comes from, per sequence (docs/reconstruction.md,
"Trajectory: where the error comes from"). For a development set only: it reads the GT joints
and meshes per frame, which no choice on the reported eval set may look at.

For every sequence of PRED (a `paw4d-recon run` directory in the dataset's world, i.e. GT
cameras) and the dataset's ground truth:
  - traj: the sim3-aligned RMSE (evo -as, as `paw4d-eval`) of four point choices: the predicted
    root joint vs GT joint 0 (what the evaluator scores from joints.npy / trajectory.npy), the
    predicted mesh's surface centroid vs the GT mesh's, and the two cross pairs; the Umeyama scale;
  - the raw world error of the root e_t = pred_t - gt_t (no alignment) split along the camera's
    line of sight to the GT point (signed mean and RMS) and across it (RMS);
  - e_t in the GT body frame (x forward = horizontal root->neck direction, z = world up): its
    mean (a constant rig/definition offset) and what the sim3 RMSE would be without it;
  - the sim3 residual split into a slow part (centred moving average over 7 frames: drift) and
    the rest (jitter), RMS of each;
  - the root-to-centroid offset of each side in the GT body frame (how far the predicted root
    sits from where the GT rig puts its root relative to the surface);
  - the bob gain: the regression slope of the aligned predicted root's vertical high-pass
    (minus a centred 9-frame moving average) on the GT root's (1 = the gait's up-and-down motion is
    reproduced, 0 = the prediction moves level), and the same for the surface centroids;
  - the heading error (mean over frames of the yaw difference of the root->neck direction, from
    joints.npy in the SMAL-35 layout; about 180 = the body is fitted head<->tail reversed).

Usage:
  scripts/trajectory_breakdown.py --gt DEV/dataset --pred PRED [--pred PRED2 ...] [--json out.json]
"""
import argparse
import glob
import json
import os
import struct

import numpy as np


def read_ply(path):
    """Vertices (float32 x, y, z first) and triangle faces of a binary little-endian PLY."""
    with open(path, "rb") as f:
        data = f.read()
    end = data.index(b"end_header\n") + len(b"end_header\n")
    header = data[:end].decode("ascii").splitlines()
    if "format binary_little_endian 1.0" not in header:
        raise SystemExit(f"{path}: not a binary little-endian PLY; write meshes with paw4d")
    nv = nf = 0
    vprops = []
    element = None
    for line in header:
        tok = line.split()
        if tok[:1] == ["element"]:
            element = tok[1]
            if element == "vertex":
                nv = int(tok[2])
            elif element == "face":
                nf = int(tok[2])
        elif tok[:1] == ["property"] and element == "vertex":
            vprops.append(tok[1])
    sizes = {"float": 4, "uchar": 1, "double": 8, "int": 4}
    stride = sum(sizes[p] for p in vprops)
    vbytes = np.frombuffer(data, dtype=np.uint8, count=nv * stride, offset=end).reshape(nv, stride)
    verts = vbytes[:, :12].copy().view("<f4").reshape(nv, 3).astype(np.float64)
    faces = np.frombuffer(data, dtype=np.uint8, count=nf * 13, offset=end + nv * stride).reshape(nf, 13)
    if not np.all(faces[:, 0] == 3):
        raise SystemExit(f"{path}: faces are not all triangles")
    return verts, faces[:, 1:].copy().view("<i4").reshape(nf, 3)


def surface_centroid(v, f):
    """Area-weighted centroid of a triangle surface (the evaluator's SurfaceCentroid)."""
    a, b, c = v[f[:, 0]], v[f[:, 1]], v[f[:, 2]]
    area = 0.5 * np.linalg.norm(np.cross(b - a, c - a), axis=1)
    return (area[:, None] * (a + b + c) / 3).sum(0) / area.sum()


def umeyama_sim3(src, dst):
    """s, R, t minimising sum |s R src + t - dst|^2 (Umeyama 1991, evo's align with scale)."""
    mu_s, mu_d = src.mean(0), dst.mean(0)
    xs, xd = src - mu_s, dst - mu_d
    cov = xd.T @ xs / len(src)
    u, d, vt = np.linalg.svd(cov)
    sign = np.eye(3)
    if np.linalg.det(u) * np.linalg.det(vt) < 0:
        sign[2, 2] = -1
    rot = u @ sign @ vt
    var_s = (xs ** 2).sum() / len(src)
    s = np.trace(np.diag(d) @ sign) / var_s if var_s > 0 else 1.0
    return s, rot, mu_d - s * rot @ mu_s


def sim3_residual(pred, gt):
    s, rot, t = umeyama_sim3(pred, gt)
    return (s * (rot @ pred.T).T + t) - gt, s


def rms(x):
    x = np.asarray(x)
    return float(np.sqrt((x ** 2).sum(-1).mean())) if x.ndim > 1 else float(np.sqrt((x ** 2).mean()))


def body_frames(gt_joints):
    """(T, 3, 3) columns x forward (horizontal root->neck), y left, z up, from the GT joints."""
    fwd = gt_joints[:, 15] - gt_joints[:, 0]
    fwd[:, 2] = 0
    fwd /= np.linalg.norm(fwd, axis=1, keepdims=True)
    up = np.tile([0.0, 0.0, 1.0], (len(fwd), 1))
    left = np.cross(up, fwd)
    return np.stack([fwd, left, up], axis=2)


def moving_average(x, window=7):
    """Centred moving average along axis 0, the window shrunk at the ends."""
    half = window // 2
    return np.stack([x[max(0, t - half):t + half + 1].mean(0) for t in range(len(x))])


def high_pass(x, window=9):
    return x - moving_average(x, window)


def heading_error_deg(pred_joints, gt_joints):
    """Mean over frames of |yaw(pred root->neck) - yaw(GT root->neck)|, degrees in [0, 180]."""
    def yaw(j):
        d = j[:, 15] - j[:, 0]
        return np.arctan2(d[:, 1], d[:, 0])
    diff = np.angle(np.exp(1j * (yaw(pred_joints.astype(np.float64)) - yaw(gt_joints))))
    return float(np.degrees(np.abs(diff)).mean())


def camera_centres(path):
    frames = json.load(open(path))["frames"]
    return np.array([np.array(f["world_from_camera"])[:3, 3] for f in frames])


def analyse_sequence(gt_dir, pred_dir):
    gt_j = np.load(os.path.join(gt_dir, "joints.npy")).astype(np.float64)
    traj_file = os.path.join(pred_dir, "trajectory.npy")
    pred_root = (np.load(traj_file) if os.path.exists(traj_file)
                 else np.load(os.path.join(pred_dir, "joints.npy"))[:, 0]).astype(np.float64)
    n = len(gt_j)
    gt_c = np.array([surface_centroid(*read_ply(os.path.join(gt_dir, "mesh", f"{t:06d}.ply"))) for t in range(n)])
    pred_c = np.array([surface_centroid(*read_ply(os.path.join(pred_dir, "mesh", f"{t:06d}.ply"))) for t in range(n)])
    gt_root = gt_j[:, 0]
    cams = camera_centres(os.path.join(gt_dir, "cameras.json"))
    frames = body_frames(gt_j)

    out = {}
    for name, p, g in (("root", pred_root, gt_root), ("centroid", pred_c, gt_c),
                       ("root_vs_gt_centroid", pred_root, gt_c), ("centroid_vs_gt_root", pred_c, gt_root)):
        res, s = sim3_residual(p, g)
        out["traj_" + name] = rms(res)
        out["scale_" + name] = s
    out["gt_path_m"] = float(np.linalg.norm(np.diff(gt_root, axis=0), axis=1).sum())
    out["gt_spread_m"] = rms(gt_root - gt_root.mean(0))

    err = pred_root - gt_root                                    # raw world error of the root, metres
    los = gt_root - cams
    los /= np.linalg.norm(los, axis=1, keepdims=True)
    along = (err * los).sum(1)
    across = err - along[:, None] * los
    out["raw_rms"] = rms(err)
    out["los_mean"] = float(along.mean())                        # + = the prediction is too far away
    out["los_rms"] = rms(along)
    out["across_rms"] = rms(across)

    err_body = np.einsum("tji,tj->ti", frames, err)              # B_t^T e_t
    offset = err_body.mean(0)
    out["body_offset"] = offset.tolist()
    corrected = pred_root - np.einsum("tij,j->ti", frames, offset)
    out["traj_root_without_body_offset"] = rms(sim3_residual(corrected, gt_root)[0])

    res, _ = sim3_residual(pred_root, gt_root)
    slow = moving_average(res)
    out["drift_rms"] = rms(slow)
    out["jitter_rms"] = rms(res - slow)
    res_cam = res - np.einsum("ti,ti->t", res, los)[:, None] * los
    out["sim3_across_rms"] = rms(res_cam)
    out["sim3_los_rms"] = rms(np.einsum("ti,ti->t", res, los))

    for name, p, g in (("root", pred_root, gt_root), ("centroid", pred_c, gt_c)):
        res, _ = sim3_residual(p, g)
        a, b = high_pass(res + g)[:, 2], high_pass(g)[:, 2]
        out["bob_gain_" + name] = float(a @ b / (b @ b)) if b @ b > 0 else float("nan")
    pred_j = np.load(os.path.join(pred_dir, "joints.npy")) if os.path.exists(os.path.join(pred_dir, "joints.npy")) else None
    out["heading_error_deg"] = heading_error_deg(pred_j, gt_j) if pred_j is not None and pred_j.shape[1:] == (35, 3) else float("nan")

    out["gt_root_minus_centroid_body"] = np.einsum("tji,tj->ti", frames, gt_root - gt_c).mean(0).tolist()
    out["pred_root_minus_centroid_body"] = np.einsum("tji,tj->ti", frames, pred_root - pred_c).mean(0).tolist()
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--gt", required=True, help="dataset folder (sequences with joints.npy, mesh/, cameras.json)")
    ap.add_argument("--pred", required=True, action="append", help="prediction folder(s); sequences are merged")
    ap.add_argument("--json", help="write the per-sequence numbers here")
    args = ap.parse_args()
    rows = {}
    for pred in args.pred:
        for d in sorted(glob.glob(os.path.join(pred, "*", "fit_log.json"))):
            seq = os.path.basename(os.path.dirname(d))
            rows[seq] = analyse_sequence(os.path.join(args.gt, seq), os.path.dirname(d))
    if not rows:
        raise SystemExit(f"no sequence with fit_log.json under {args.pred}; pass paw4d-recon run outputs")
    cols = [("traj_root", "root"), ("traj_centroid", "centroid"), ("traj_root_vs_gt_centroid", "root/GTcen"),
            ("traj_root_without_body_offset", "root-offset"), ("scale_root", "s"), ("los_mean", "LOS mean"),
            ("los_rms", "LOS rms"), ("across_rms", "across rms"), ("sim3_los_rms", "sim3 LOS"),
            ("sim3_across_rms", "sim3 across"), ("drift_rms", "drift"), ("jitter_rms", "jitter"),
            ("bob_gain_root", "bob root"), ("bob_gain_centroid", "bob cen."), ("heading_error_deg", "heading err."),
            ("gt_spread_m", "GT spread")]
    print("| sequence | " + " | ".join(c[1] for c in cols) + " | body offset (fwd, left, up) |")
    print("|---|" + "---:|" * len(cols) + "---|")
    for seq, r in rows.items():
        print(f"| {seq} | " + " | ".join(f"{r[c]:.4f}" for c, _ in cols) + " | "
              + ", ".join(f"{x:+.3f}" for x in r["body_offset"]) + " |")
    means = {c: float(np.nanmean([r[c] for r in rows.values()])) for c, _ in cols}
    print(f"| **mean of {len(rows)}** | " + " | ".join(f"{means[c]:.4f}" for c, _ in cols) + " | |")
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"sequences": rows, "means": means}, f, indent=1)


if __name__ == "__main__":
    main()
