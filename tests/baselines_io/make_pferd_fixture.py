"""Writes a tiny PFERD folder in PFERD's own layout and conventions into argv[1], and
hsmal.npz (a tiny synthetic hSMAL-like model: 36 joints, 108 pose values, SMAL-format npz) and
expected.npz next to it.

  ID_3/CAM_DATA/Camera_Miqus_Video_20715.npz        R, T (3,), K, D (5,): X_cam = R·X + T, OpenCV distortion
  ID_3/MODEL_DATA/20201129_ID_3_0004_hsmal.npz      betas, poses (T,108), trans (T,3), missing_frame (240 Hz)
  ID_3/MODEL_DATA/20201129_ID_3_0005_hsmal.npz      the same trial length, missing_frame = [8] (video frame 2)
  ID_3/MODEL_DATA/20201129_ID_3_0006_hsmal.npz      one video frame too many (subsampling mismatch)
  ID_3/VIDEO_DATA/<trial>/<trial>_Miqus_65_20715.avi   MJPG, 192×108 at 60 fps, 6 frames
  ID_3/SEGMENT_DATA/<trial>_Miqus_65_20715_seg.mp4     silhouette video (mp4v)
  ID_3/KP2D_DATA/<trial>/<trial>_Miqus_65_20715_2Dkp.npz  kp2d (NaN = missing), mocap3d, labels (strings),
                                                          videoFps, videoFrameNum

The videos show the model's silhouette projected with the *distorted* camera (cv2.projectPoints)
and a white 3×3 dot on vertex 0; expected.npz holds the posed vertices per video frame (numpy LBS,
tests/model/numpy_lbs.py) and the pixel where vertex 0 lands in the undistorted pinhole image.
"""
import json
import os
import sys

import cv2
import numpy as np

here = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(here, "..", "model"))
import numpy_lbs  # noqa: E402

out = sys.argv[1]
rng = np.random.default_rng(240)
W, H, FPS, N = 192, 108, 60.0, 6
INTERVAL = int(240 / FPS)
MOCAP_T = INTERVAL * N - 2  # ceil(T / 4) = N, as poses[::4] gives

# --- a tiny hSMAL-like model: an ellipsoid body, 36 joints in a binary tree ----------------------
nu, nv = 16, 8
verts = [(0.0, 0.0, 0.45)]
for i in range(1, nv):
    th = np.pi * i / nv
    for j in range(nu):
        ph = 2 * np.pi * j / nu
        verts.append((1.0 * np.sin(th) * np.cos(ph), 0.3 * np.sin(th) * np.sin(ph), 0.45 * np.cos(th)))
verts.append((0.0, 0.0, -0.45))
v_template = np.array(verts) + np.array([0.0, 0.0, 1.2])
V = len(v_template)
faces = []
for j in range(nu):
    faces.append([0, 1 + j, 1 + (j + 1) % nu])
for i in range(nv - 2):
    for j in range(nu):
        a, b = 1 + i * nu + j, 1 + i * nu + (j + 1) % nu
        c, d = a + nu, b + nu
        faces += [[a, c, b], [b, c, d]]
last = 1 + (nv - 2) * nu
for j in range(nu):
    faces.append([V - 1, last + (j + 1) % nu, last + j])
faces = np.array(faces, dtype=np.int32)
J, B = 36, 10
parents = [-1] + [(k - 1) // 2 for k in range(1, J)]
reg = np.zeros((J, V))
for k in range(J):
    idx = rng.choice(V, 6, replace=False)
    reg[k, idx] = 1.0 / 6
rest_joints = reg.dot(v_template)
d2 = ((v_template[:, None, :] - rest_joints[None]) ** 2).sum(-1)
weights = np.exp(-d2 / 0.05)
weights /= weights.sum(1, keepdims=True)
shapedirs = rng.normal(size=(V, 3, B)) * 0.01
posedirs = rng.normal(size=(V, 3, 9 * (J - 1))) * 0.001
kintree = np.array([[2**32 - 1] + parents[1:], list(range(J))], dtype=np.int64)
info = {"format": "paw4d.model", "format_version": "1.0.0", "units": "metres", "source": "tiny hSMAL-like test model"}
np.savez(os.path.join(out, "hsmal.npz"), v_template=v_template, f=faces, shapedirs=shapedirs, posedirs=posedirs,
         J_regressor=reg, weights=weights, kintree_table=kintree,
         info=np.frombuffer(json.dumps(info).encode(), dtype=np.uint8))

# --- the camera: 6 m in front of the horse (world -y), looking along +y, OpenCV axes -----------
K = np.array([[150.0, 0, 95.5], [0, 150.0, 53.5], [0, 0, 1]])
R = np.array([[1.0, 0, 0], [0, 0, -1], [0, 1, 0]])  # camera x = world x, y = -z (down), z = +y
yaw = np.deg2rad(4.0)
R = R.dot(np.array([[np.cos(yaw), -np.sin(yaw), 0], [np.sin(yaw), np.cos(yaw), 0], [0, 0, 1]]))
T = -R.dot(np.array([0.2, -6.0, 1.3]))
D = np.array([-0.21, 0.06, 0.0012, -0.0009, 0.004])
root = os.path.join(out, "pferd")
ID = os.path.join(root, "ID_3")
for sub in ("CAM_DATA", "MODEL_DATA", "VIDEO_DATA", "SEGMENT_DATA", "KP2D_DATA"):
    os.makedirs(os.path.join(ID, sub), exist_ok=True)
np.savez(os.path.join(ID, "CAM_DATA", "Camera_Miqus_Video_20715.npz"), R=R, T=T, K=K, D=D)


def motion(num_mocap):
    betas = rng.normal(size=B) * 0.5
    poses = np.zeros((num_mocap, 3 * J))
    t = np.arange(num_mocap) / 240.0
    for k in range(1, J):
        poses[:, 3 * k + 1] = 0.15 * np.sin(2 * np.pi * 1.5 * t + k)
    poses[:, 2] = 0.05 * t  # slow turn of the global orientation about z
    trans = np.stack([0.3 * t, 0.0 * t, 0.0 * t], axis=1)
    return betas, poses, trans


def pinhole(points):
    cam = points.dot(R.T) + T
    return cam[:, :2] / cam[:, 2:3] * [K[0, 0], K[1, 1]] + [K[0, 2], K[1, 2]]


CAMCODE = "Miqus_65_20715"
expected = {}
for trial, num_mocap, missing in (("20201129_ID_3_0004", MOCAP_T, []), ("20201129_ID_3_0005", MOCAP_T, [2 * INTERVAL]),
                                  ("20201129_ID_3_0006", MOCAP_T + INTERVAL, [])):
    betas, poses, trans = motion(num_mocap)
    np.savez(os.path.join(ID, "MODEL_DATA", trial + "_hsmal.npz"), betas=betas, poses=poses, trans=trans,
             missing_frame=np.array(missing, dtype=np.int64))
    name = trial + "_" + CAMCODE
    os.makedirs(os.path.join(ID, "VIDEO_DATA", trial), exist_ok=True)
    os.makedirs(os.path.join(ID, "KP2D_DATA", trial), exist_ok=True)
    rgb = cv2.VideoWriter(os.path.join(ID, "VIDEO_DATA", trial, name + ".avi"), cv2.VideoWriter_fourcc(*"MJPG"), FPS,
                          (W, H))
    seg = cv2.VideoWriter(os.path.join(ID, "SEGMENT_DATA", name + "_seg.mp4"), cv2.VideoWriter_fourcc(*"mp4v"), FPS,
                          (W, H))
    assert rgb.isOpened() and seg.isOpened(), "OpenCV cannot write MJPG .avi / mp4v .mp4"
    posed_all, dots = [], []
    for i in range(N):
        posed, _ = numpy_lbs.lbs(v_template, shapedirs, posedirs, reg, weights, parents, betas,
                                 poses[i * INTERVAL], trans[i * INTERVAL])
        posed_all.append(posed)
        rvec, _ = cv2.Rodrigues(R)
        distorted, _ = cv2.projectPoints(posed, rvec, T, K, D)
        distorted = distorted.reshape(-1, 2)
        sil = np.zeros((H, W), np.uint8)
        for f in faces:
            cv2.fillConvexPoly(sil, np.round(distorted[f] * 16).astype(np.int32), 255, lineType=cv2.LINE_8, shift=4)
        frame = np.full((H, W, 3), 60, np.uint8)
        frame[sil > 0] = (40, 80, 120)
        u, v = np.round(distorted[0]).astype(int)
        frame[v - 1:v + 2, u - 1:u + 2] = 255
        rgb.write(frame)
        seg.write(cv2.cvtColor(sil, cv2.COLOR_GRAY2BGR))
        dots.append(pinhole(posed[:1])[0])
    rgb.release()
    seg.release()
    labels = np.array(["C_Poll_1", "L_Temple_3", "R_Temple_3", "C_Tail_1_16", "LF_Hoof_Front_71"])
    kp2d = rng.uniform(0, W, size=(N, len(labels), 2))
    kp2d[1, 2] = np.nan
    np.savez(os.path.join(ID, "KP2D_DATA", trial, name + "_2Dkp.npz"), kp2d=kp2d, mocap3d=rng.normal(size=(N, 5, 3)),
             labels=labels, videoFps=np.array(FPS), videoFrameNum=np.array(N))
    expected[trial + "_vertices"] = np.array(posed_all)
    expected[trial + "_dot"] = np.array(dots)
np.savez(os.path.join(out, "expected.npz"), R=R, T=T, K=K, D=D, **expected)
