"""A tiny synthetic PAW4D dataset and predictions written with paw4d's own writers (the Python
twin of tests/eval/fixture.h): two sequences of 6 frames, 224 x 168 pixels (MS-SSIM needs both sides above 160), an elongated
icosphere moving along x, cameras looking at it, RGB/mask/depth rendered with the toolkit's
rasteriser, SMAL-sized joints."""
import hashlib
import json
import os

import numpy as np

import paw4d

WIDTH, HEIGHT, FRAMES, FPS = 224, 168, 6, 24.0
SEQUENCES = [("foxA_walk_follow", "fox", "follow", "eval"), ("dogB_run_orbit", "dog", "orbit", "ablation")]


def icosphere(radius: float, subdivisions: int):
    """Closed, outward-oriented icosphere: (vertices (V, 3) float64, faces (F, 3) int32)."""
    p = (1 + 5 ** 0.5) / 2
    v = [[-1, p, 0], [1, p, 0], [-1, -p, 0], [1, -p, 0], [0, -1, p], [0, 1, p], [0, -1, -p], [0, 1, -p],
         [p, 0, -1], [p, 0, 1], [-p, 0, -1], [-p, 0, 1]]
    f = [[0, 11, 5], [0, 5, 1], [0, 1, 7], [0, 7, 10], [0, 10, 11], [1, 5, 9], [5, 11, 4], [11, 10, 2],
         [10, 7, 6], [7, 1, 8], [3, 9, 4], [3, 4, 2], [3, 2, 6], [3, 6, 8], [3, 8, 9], [4, 9, 5], [2, 4, 11],
         [6, 2, 10], [8, 6, 7], [9, 8, 1]]
    vertices = [np.array(x, float) / np.linalg.norm(x) for x in v]
    for _ in range(subdivisions):
        midpoint = {}

        def middle(a, b):
            key = (min(a, b), max(a, b))
            if key not in midpoint:
                m = vertices[a] + vertices[b]
                vertices.append(m / np.linalg.norm(m))
                midpoint[key] = len(vertices) - 1
            return midpoint[key]

        f = [g for a, b, c in f for g in ([a, middle(a, b), middle(c, a)], [b, middle(b, c), middle(a, b)],
                                            [c, middle(c, a), middle(b, c)],
                                            [middle(a, b), middle(b, c), middle(c, a)])]
    return np.array(vertices) * radius, np.array(f, np.int32)


def gt_mesh(t: int):
    v, f = icosphere(0.25, 2)
    v = v.copy()
    v[:, 0] = v[:, 0] * 1.8 + 0.05 * t + 0.002 * t * t
    v[:, 1] += 0.004 * t * t  # a curved, not collinear, track (well-conditioned world alignment)
    v[:, 2] += 0.3 + 0.01 * t
    return v, f


def look_at(eye, target):
    """world_from_camera (4, 4) of an OpenCV camera at `eye` looking at `target`, image up ~ +Z."""
    eye, target = np.asarray(eye, float), np.asarray(target, float)
    z = target - eye
    z /= np.linalg.norm(z)
    x = np.cross(z, [0, 0, 1.0])
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    m = np.eye(4)
    m[:3, 0], m[:3, 1], m[:3, 2], m[:3, 3] = x, y, z, eye
    return m


def gt_camera(t: int):
    K = np.array([[210.0, 0, (WIDTH - 1) / 2], [0, 210.0, (HEIGHT - 1) / 2], [0, 0, 1]])
    return K, look_at([0.3 + 0.06 * t, -2.5 + 0.004 * t * t, 1.2 + 0.02 * t], [0.1, 0, 0.3])  # moves on a curve


def vertex_colours(v):
    """Per-vertex RGB in [0, 1] (depends on position, so renders have structure)."""
    return np.stack([(60 + 150 * (v[:, 2] > 0.3)) / 255, np.full(len(v), 90 / 255),
                     (200 - 100 * (v[:, 1] > 0)) / 255], axis=1)


def render(t: int, v, f):
    """(rgb (H, W, 3) uint8, mask (H, W) uint8 0/255, depth (H, W) float32) of a mesh over a noise background."""
    K, w = gt_camera(t)
    depth, face_id = paw4d.rasterize(K, w, WIDTH, HEIGHT, v, f)
    rng = np.random.default_rng(100 + t)
    rgb = rng.integers(0, 256, (HEIGHT, WIDTH, 3), dtype=np.uint8)
    hit = face_id >= 0
    colours = (vertex_colours(v)[f[face_id[hit]]].mean(axis=1) * 255).round().astype(np.uint8)
    rgb[hit] = colours
    return rgb, (hit * 255).astype(np.uint8), depth


PAWS = (10, 14, 20, 24)  # SMAL 35-joint paws (the evaluator's paw-sliding joints)


def gt_joints(v):
    """35 joints of a mesh: the root at the centroid, the paws on its lowest point and moving at a
    tenth of the body's speed (planted by the paw-sliding definition in the first frames), the
    others on vertices."""
    j = v[(np.arange(35) * 7) % len(v)] * 0.8
    c = v.mean(axis=0)
    j[0] = c
    for k, paw in enumerate(PAWS):
        j[paw] = [0.1 * c[0] + 0.2 * (k % 2) - 0.1, 0.1 * c[1] + 0.2 * (k // 2) - 0.1, v[:, 2].min()]
    return j


def sha256_file(path: str) -> str:
    with open(path, "rb") as fh:
        return hashlib.sha256(fh.read()).hexdigest()


def file_hashes(directory: str) -> dict:
    """meta.json's "files": relative path (sorted) -> SHA-256 of every file under `directory` but meta.json."""
    out = {}
    for base, _, names in os.walk(directory):
        for n in names:
            rel = os.path.relpath(os.path.join(base, n), directory).replace(os.sep, "/")
            if rel != "meta.json":
                out[rel] = sha256_file(os.path.join(base, n))
    return dict(sorted(out.items()))


def write_dataset(root: str) -> str:
    os.makedirs(root, exist_ok=True)
    entries = []
    files = {}
    for name, species, mode, split in SEQUENCES:
        directory = os.path.join(root, name)
        for sub in ("rgb", "mask", "depth", "mesh"):
            os.makedirs(os.path.join(directory, sub), exist_ok=True)
        Ks, ws, joints = [], [], []
        for t in range(FRAMES):
            v, f = gt_mesh(t)
            K, w = gt_camera(t)
            Ks.append(K)
            ws.append(w)
            rgb, mask, depth = render(t, v, f)
            paw4d.write_mesh(os.path.join(directory, "mesh", f"{t:06d}.ply"), v, f)
            paw4d.write_png(os.path.join(directory, "rgb", f"{t:06d}.png"), rgb)
            paw4d.write_png(os.path.join(directory, "mask", f"{t:06d}.png"), mask)
            paw4d.write_depth(os.path.join(directory, "depth", f"{t:06d}.exr"), depth)
            joints.append(gt_joints(v))
        paw4d.write_cameras(os.path.join(directory, "cameras.json"), np.array(Ks), np.array(ws), WIDTH, HEIGHT)
        np.save(os.path.join(directory, "joints.npy"), np.array(joints, np.float32))
        # The generator's meta.json: the common fields, then "files" (SHA-256 of every other file).
        meta = {"format": "paw4d.sequence", "format_version": paw4d.format_versions["dataset"], "name": name,
                "species": species, "camera_mode": mode, "split": split, "fps": FPS, "num_frames": FRAMES,
                "width": WIDTH, "height": HEIGHT, "files": file_hashes(directory)}
        with open(os.path.join(directory, "meta.json"), "w") as fh:
            json.dump(meta, fh, indent=2)
        files[name + "/meta.json"] = sha256_file(os.path.join(directory, "meta.json"))
        entries.append({"name": name, "species": species, "camera_mode": mode, "split": split,
                        "num_frames": FRAMES, "fps": FPS})
    manifest = json.loads(paw4d._paw4d._make_manifest("paw4d.dataset", paw4d.format_versions["dataset"],
                                                       "paw4d-gen", "{}"))
    manifest.update({"num_sequences": len(entries), "num_frames": FRAMES * len(entries), "sequences": entries,
                     "files": files})
    with open(os.path.join(root, "manifest.json"), "w") as fh:
        json.dump(manifest, fh, indent=2)
    return root


def write_prediction(path: str, gt: str, scale: float = 1.05, offset=(0.01, -0.02, 0.005)) -> str:
    """A world-frame prediction with renders, joints and a trajectory, written by PredictionWriter:
    the GT mesh scaled about its centroid and shifted, so every metric is non-trivial."""
    with paw4d.PredictionWriter(path, method="PyTest", mesh_frame="world", appearance="renders",
                                uses_gt_cameras=True, vertex_correspondence="gt", joint_layout="smal35",
                                gt=gt) as writer:
        for name, *_ in SEQUENCES:
            joints, trajectory = [], []
            for t in range(FRAMES):
                v, f = gt_mesh(t)
                c = v.mean(axis=0)
                v = (v - c) * scale + c + np.asarray(offset) * (1 + 0.3 * t)
                rgb, mask, _ = render(t, v, f)
                writer.add_mesh(name, t, v, f)
                writer.add_render(name, t, np.dstack([rgb, mask]))
                joints.append(gt_joints(v))
                trajectory.append(v.mean(axis=0))
            writer.set_joints(name, np.array(joints))
            writer.set_trajectory(name, np.array(trajectory))
    return path


def write_camera_prediction(path: str, gt: str, size: float = 0.5, gt_poses: bool = True, **writer_args) -> str:
    """A camera-frame, scale-free prediction with its own cameras: the GT mesh in each frame's
    OpenCV camera coordinates at `size` times its size, as a monocular method outputs it; its
    cameras.json holds the GT intrinsics and the GT poses (`gt_poses`) or identities."""
    writer_args = {"method": "PyTestCamera", **writer_args}
    with paw4d.PredictionWriter(path, mesh_frame="camera", appearance="none", gt=gt, **writer_args) as w:
        for name, *_ in SEQUENCES:
            Ks, ws = [], []
            for t in range(FRAMES):
                v, f = gt_mesh(t)
                K, world_from_camera = gt_camera(t)
                camera_from_world = np.linalg.inv(world_from_camera)
                w.add_mesh(name, t, size * (v @ camera_from_world[:3, :3].T + camera_from_world[:3, 3]), f)
                Ks.append(K)
                ws.append(world_from_camera if gt_poses else np.eye(4))
            w.set_cameras(name, np.array(Ks), np.array(ws), WIDTH, HEIGHT)
    return path


def rotation(axis, angle: float):
    """(3, 3) rotation about `axis` by `angle` radians (Rodrigues)."""
    k = np.asarray(axis, float) / np.linalg.norm(axis)
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * K @ K


# The Sim(3) from the GT world into the "own world" of write_own_world_prediction (as MegaSaM-like
# cameras: arbitrary origin, rotation and scale 3).
OWN_WORLD = (3.0, rotation([0.3, -0.5, 0.8], 1.1), np.array([4.0, -2.0, 0.7]))


def write_own_world_prediction(path: str, gt: str, places_in_world=None, frames_moving: bool = True) -> str:
    """A world-frame prediction in its own world, as ORMA on estimated priors writes it (the demo's
    "ORMA (simulated priors)" row): the slightly wrong mesh of write_prediction with vertex colours,
    joints, trajectory and its own cameras, everything moved by OWN_WORLD; it says it used no GT
    cameras, masks or depth."""
    s, R, t = OWN_WORLD
    with paw4d.PredictionWriter(path, method="PyTestOwnWorld", mesh_frame="world", appearance="vertex_colors",
                                uses_gt_cameras=False, uses_gt_masks=False, uses_gt_depth=False,
                                places_in_world=places_in_world, joint_layout="smal35", gt=gt) as writer:
        for name, *_ in SEQUENCES:
            joints, trajectory, Ks, ws = [], [], [], []
            for frame in range(FRAMES):
                v, f = gt_mesh(frame)
                c = v.mean(axis=0)
                v = (v - c) * 1.04 + c + np.array([0.012, 0.004, -0.006]) * (1 + 0.5 * frame)
                writer.add_mesh(name, frame, s * v @ R.T + t, f, vertex_colours(v))
                joints.append(s * gt_joints(v) @ R.T + t)
                trajectory.append(s * v.mean(axis=0) @ R.T + t)
                K, world_from_camera = gt_camera(frame if frames_moving else 0)
                moved = np.eye(4)
                moved[:3, :3] = R @ world_from_camera[:3, :3]
                moved[:3, 3] = s * R @ world_from_camera[:3, 3] + t
                Ks.append(K)
                ws.append(moved)
            writer.set_joints(name, np.array(joints))
            writer.set_trajectory(name, np.array(trajectory))
            writer.set_cameras(name, np.array(Ks), np.array(ws), WIDTH, HEIGHT)
    return path


def write_single_image_prediction(path: str, gt: str) -> str:
    """A camera-frame prediction of a single-image method (AniMer-like): own intrinsics, identity
    poses, places_in_world false (no trajectory or world metrics), appearance baked from frame 0."""
    return write_camera_prediction(path, gt, size=0.8, gt_poses=False, method="PyTestSingleImage",
                                   places_in_world=False)
