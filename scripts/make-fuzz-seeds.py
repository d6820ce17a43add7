#!/usr/bin/python3
"""Writes the seed inputs of the fuzz targets (fuzz/corpus/<target>/seed_*), small and valid,
in the layouts the real tools write: numpy.save / numpy.savez(_compressed) for .npy / .npz
(every dtype the readers take, float16, the 2.0 header numpy uses for huge headers), OpenCV for
PNG / EXR, DeformingThings4D's .anime byte layout, PLY / OBJ / OFF as exporters write them, and
the toolkit's JSON formats with the keys of docs/formats/. Plan seeds come from
`paw4d-gen plan` output when --plan is given (a real plan, minified).

  /usr/bin/python3 scripts/make-fuzz-seeds.py fuzz/corpus [--plan plan.json]

Only files named seed_* are (re)written; finding regressions (regress_*) are kept.
"""
import argparse
import io
import json
import os
import struct
import sys
import zipfile

os.environ.setdefault("OPENCV_IO_ENABLE_OPENEXR", "1")
import cv2  # noqa: E402
import numpy as np  # noqa: E402

TOOL = {"name": "paw4d-gen", "version": "0.1.0", "git": "abc1234"}


def npy_bytes(array):
    buf = io.BytesIO()
    np.save(buf, array, allow_pickle=False)
    return buf.getvalue()


def npz_bytes(arrays, compressed=True):
    buf = io.BytesIO()
    (np.savez_compressed if compressed else np.savez)(buf, **arrays)
    return buf.getvalue()


def json_bytes(value):
    return json.dumps(value, separators=(",", ":")).encode()


def manifest(fmt, version="1.0.0", **extra):
    m = {"format": fmt, "format_version": version, "tool": TOOL, "options": {}}
    m.update(extra)
    return m


def tetra():
    v = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], np.float64)
    f = np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]], np.int32)
    return v, f


def seeds_npy():
    out = {}
    rng = np.random.default_rng(1)
    for dt in ["<f2", "<f4", "<f8", "<i4", "<i8", "|u1", "|b1"]:
        a = (rng.random((3, 4)) * 10).astype(dt)
        out[f"seed_{dt[1:]}_3x4.npy"] = npy_bytes(a)
    out["seed_f2_depth_2x3x4.npy"] = npy_bytes(rng.random((2, 3, 4)).astype(np.float16))
    out["seed_f8_scalar.npy"] = npy_bytes(np.float64(2.5))
    out["seed_f4_empty.npy"] = npy_bytes(np.zeros((0, 3), np.float32))
    out["seed_f4_ndim8.npy"] = npy_bytes(np.zeros((1,) * 8, np.float32))
    v2 = io.BytesIO()
    np.lib.format.write_array(v2, np.arange(5, dtype=np.uint8), version=(2, 0))
    out["seed_u1_v2.npy"] = v2.getvalue()
    # numpy writes format 2.0 when the header does not fit 65535 bytes (huge structured dtypes);
    # its reader takes any space padding, so a plain header padded past 65535 bytes is the same
    # case for the length field (4 bytes) and numpy.load reads it.
    header = "{'descr': '<f4', 'fortran_order': False, 'shape': (2,), }"
    total = (12 + 65600 + 63) // 64 * 64  # magic..length + header, a multiple of 64
    header += " " * (total - 12 - len(header) - 1) + "\n"
    big = b"\x93NUMPY\x02\x00" + struct.pack("<I", len(header)) + header.encode()
    big += np.array([1.5, -2], "<f4").tobytes()
    assert np.load(io.BytesIO(big), max_header_size=100000).tolist() == [1.5, -2.0]
    out["seed_f4_v2_big_header.npy"] = big
    v3 = io.BytesIO()
    np.lib.format.write_array(v3, np.arange(6, dtype=np.int64).reshape(2, 3), version=(3, 0))
    out["seed_i8_v3.npy"] = v3.getvalue()
    return out


def seeds_npz():
    rng = np.random.default_rng(2)
    arrays = {"a": rng.random((2, 3)).astype(np.float32), "b": np.arange(4, dtype=np.int64),
              "h": rng.random((2, 2, 2)).astype(np.float16)}
    return {"seed_compressed.npz": npz_bytes(arrays, True), "seed_stored.npz": npz_bytes(arrays, False),
            "seed_empty.npz": npz_bytes({}, False)}


def seeds_anime():
    v, f = tetra()
    out = {}
    for nf in (1, 3):
        data = struct.pack("<3i", nf, len(v), len(f)) + v.astype("<f4").tobytes() + f.astype("<i4").tobytes()
        for i in range(1, nf):
            data += (np.full_like(v, 0.1 * i)).astype("<f4").tobytes()
        out[f"seed_tetra_{nf}frames.anime"] = data
    return out


def seeds_ply():
    v, f = tetra()
    ascii_ply = ("ply\nformat ascii 1.0\ncomment made by hand\nelement vertex 4\nproperty float x\n"
                 "property float y\nproperty float z\nproperty uchar red\nproperty uchar green\n"
                 "property uchar blue\nelement face 4\nproperty list uchar int vertex_indices\nend_header\n")
    for p in v:
        ascii_ply += f"{p[0]} {p[1]} {p[2]} 200 100 50\n"
    for t in f:
        ascii_ply += f"3 {t[0]} {t[1]} {t[2]}\n"
    header = ("ply\nformat binary_little_endian 1.0\nelement vertex 4\nproperty double x\nproperty double y\n"
              "property double z\nproperty float nx\nproperty float ny\nproperty float nz\n"
              "property float s\nproperty float t\nelement face 4\nproperty list uchar uint vertex_indices\n"
              "end_header\n").encode()
    body = b"".join(struct.pack("<3d3f2f", *p, 0, 0, 1, 0.5, 0.5) for p in v)
    body += b"".join(struct.pack("<B3I", 3, *t) for t in f)
    quad = ("ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\n"
            "element face 1\nproperty list uchar int vertex_index\nend_header\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n"
            "4 0 1 2 3\n")
    return {"seed_ascii_colors.ply": ascii_ply.encode(), "seed_binary_normals_uv.ply": header + body,
            "seed_ascii_quad.ply": quad.encode()}


def seeds_obj():
    v, f = tetra()
    plain = "".join(f"v {p[0]} {p[1]} {p[2]}\n" for p in v) + "".join(f"f {t[0]+1} {t[1]+1} {t[2]+1}\n" for t in f)
    full = ("# Blender OBJ\nmtllib a.mtl\no animal\n" + "".join(f"v {p[0]} {p[1]} {p[2]}\n" for p in v)
            + "vt 0 0\nvt 1 0\nvt 0 1\nvt 1 1\nvn 0 0 1\nusemtl skin\ns off\n"
            + "".join(f"f {t[0]+1}/{t[0]+1}/1 {t[1]+1}/{t[1]+1}/1 {t[2]+1}/{t[2]+1}/1\n" for t in f))
    negative = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf -4 -3 -2 -1\n"
    colors = "".join(f"v {p[0]} {p[1]} {p[2]} 0.5 0.2 0.1\n" for p in v) + "f 1//1 2//1 3//1\nvn 0 0 1\nf 1 2 4\n"
    return {"seed_plain.obj": plain.encode(), "seed_uv_normals.obj": full.encode(),
            "seed_negative_quad.obj": negative.encode(), "seed_vertex_colors.obj": colors.encode()}


def seeds_off():
    v, f = tetra()
    body = "".join(f"{p[0]} {p[1]} {p[2]}\n" for p in v)
    faces = "".join(f"3 {t[0]} {t[1]} {t[2]}\n" for t in f)
    coff = "COFF\n4 4 6\n" + "".join(f"{p[0]} {p[1]} {p[2]} 255 0 0 255\n" for p in v) + faces
    noff = "NOFF\n# comment\n4 4 0\n" + "".join(f"{p[0]} {p[1]} {p[2]} 0 0 1\n" for p in v) + faces
    return {"seed_plain.off": f"OFF\n4 4 6\n{body}{faces}".encode(), "seed_coff.off": coff.encode(),
            "seed_noff.off": noff.encode(), "seed_quad.off": b"OFF 4 1 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n4 0 1 2 3\n"}


def png(image):
    ok, data = cv2.imencode(".png", image)
    assert ok
    return data.tobytes()


def seeds_png():
    rng = np.random.default_rng(3)
    mask = np.zeros((6, 8), np.uint8)
    mask[2:5, 3:7] = 255
    return {"seed_mask.png": png(mask), "seed_rgb.png": png(rng.integers(0, 255, (5, 7, 3), dtype=np.uint8)),
            "seed_rgba.png": png(rng.integers(0, 255, (4, 4, 4), dtype=np.uint8)),
            "seed_gray16.png": png(rng.integers(0, 65535, (3, 5), dtype=np.uint16))}


def seeds_exr():
    out = {}
    depth = np.linspace(1, 3, 6 * 8, dtype=np.float32).reshape(6, 8)
    for name, image, flags in [("seed_depth_float.exr", depth, [cv2.IMWRITE_EXR_TYPE, cv2.IMWRITE_EXR_TYPE_FLOAT]),
                               ("seed_depth_half.exr", depth, [cv2.IMWRITE_EXR_TYPE, cv2.IMWRITE_EXR_TYPE_HALF]),
                               ("seed_rgb_float.exr", np.dstack([depth] * 3), [cv2.IMWRITE_EXR_TYPE,
                                                                               cv2.IMWRITE_EXR_TYPE_FLOAT])]:
        ok, data = cv2.imencode(".exr", image, flags)
        assert ok
        out[name] = data.tobytes()
    return out


def camera(width=64, height=48, z=3.0):
    return {"width": width, "height": height, "fx": 60.0, "fy": 60.0, "cx": (width - 1) / 2, "cy": (height - 1) / 2,
            "world_from_camera": [[0, 0, -1, z], [1, 0, 0, 0], [0, -1, 0, 0.5], [0, 0, 0, 1]]}


def seeds_cameras_json():
    cams = manifest("paw4d.cameras", convention="opencv: x right, y down, z forward; world Z up",
                    units="metres, pixels", frames=[camera(), camera(z=3.5)])
    return {"seed_two_frames.json": json_bytes(cams)}


def seeds_dataset_manifest():
    seqs = [{"name": "seq", "species": "fox", "camera_mode": "follow", "split": "eval", "num_frames": 2, "fps": 24.0},
            {"name": "dogB_run_orbit", "species": "dog", "camera_mode": "orbit", "split": "ablation",
             "num_frames": 6, "fps": 30}]
    return {"seed_dataset.json": json_bytes(manifest("paw4d.dataset", sequences=seqs))}


def seeds_prediction_manifest():
    base = manifest("paw4d.prediction", method="AniMer", method_version="1.0", mesh_frame="camera",
                    uses_gt_cameras=False, appearance="none")
    full = dict(base, mesh_frame="world", appearance="renders", scale_free=False, vertex_correspondence="gt",
                joint_layout="custom", joint_names=["root", "neck"], joint_map=[[0, 0], [5, 7]],
                trajectory_point="centroid", sequences=["seq"])
    return {"seed_camera_frame.json": json_bytes(base), "seed_custom_joints.json": json_bytes(full)}


def metric(name, label, direction, unit, group):
    return {"name": name, "label": label, "direction": direction, "unit": unit, "group": group}


def seeds_results_json():
    res = manifest("paw4d.results", tool={"name": "paw4d-eval", "version": "0.1.0", "git": "abc1234"},
                   protocol_version="1.0.0", method="AniMer",
                   dataset={"manifest_sha256": "ab" * 32, "path": "data"},
                   prediction={"manifest_sha256": "cd" * 32, "path": "pred"},
                   metrics=[metric("iou", "IoU", "higher", "", "2D Appearance"),
                            metric("chamfer", "Chamfer", "lower", "m", "3D Geometry")],
                   sequences=[{"name": "seq0", "species": "dog", "camera_mode": "follow", "num_frames": 10,
                               "coverage": 1.0, "metrics": {"iou": 0.8, "chamfer": 0.02}},
                              {"name": "seq1", "species": "fox", "camera_mode": "orbit", "num_frames": 12,
                               "coverage": 0.5, "metrics": {"iou": 0.6}}])
    return {"seed_results.json": json_bytes(res)}


def rle_string(counts):
    # pycocotools' rleToString: deltas from the count two back from the third on, 5-bit groups.
    out = []
    for i, c in enumerate(counts):
        x = c - counts[i - 2] if i > 2 else c
        more = True
        while more:
            ch = x & 0x1f
            x >>= 5
            more = (x != -1) if (ch & 0x10) else (x != 0)
            if more:
                ch |= 0x20
            out.append(chr(ch + 48))
    return "".join(out)


def seeds_coco_rle():
    counts = [5, 3, 10, 2, 28]  # 6x8 = 48 pixels, column-major, background first
    return {"seed_list.json": json_bytes({"size": [6, 8], "counts": counts}),
            "seed_compressed.json": json_bytes({"size": [6, 8], "counts": rle_string(counts)}),
            "seed_long_runs.json": json_bytes({"size": [40, 50], "counts": rle_string([700, 600, 100, 600])})}


def rotations(n, rng):
    out = []
    for _ in range(n):
        q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
        out.append(q * np.sign(np.linalg.det(q)))
    return np.array(out)


def seeds_animer_npz():
    rng = np.random.default_rng(4)
    split = {"global_orient": rotations(1, rng).astype(np.float32), "pose": rotations(34, rng).astype(np.float32),
             "betas": rng.normal(size=41).astype(np.float32), "pred_cam": np.array([0.9, 0.05, -0.1], np.float32),
             "box_center": np.array([32, 24], np.float32), "box_size": np.array([40], np.float32),
             "img_size": np.array([64, 48], np.float32)}
    joined = {"pose": rotations(35, rng), "betas": np.zeros(41), "pred_cam": np.array([1.1, 0, 0]),
              "box_center": np.array([30.0, 20.0]), "box_size": np.array(32.0)}
    return {"seed_split.npz": npz_bytes(split), "seed_joined.npz": npz_bytes(joined, False)}


def seeds_megasam_npz():
    rng = np.random.default_rng(5)
    T, h, w = 2, 4, 6
    c2w = np.tile(np.eye(4), (T, 1, 1))
    c2w[1, :3, 3] = [0.1, 0, 0]
    K = np.array([[5, 0, 3], [0, 5, 2], [0, 0, 1]], np.float32)
    arrays = {"images": rng.integers(0, 255, (T, h, w, 3), dtype=np.uint8),
              "depths": (1 + rng.random((T, h, w))).astype(np.float16), "intrinsic": K, "cam_c2w": c2w}
    f32 = dict(arrays, depths=arrays["depths"].astype(np.float32))
    del f32["images"]
    return {"seed_f16_images.npz": npz_bytes(arrays), "seed_f32.npz": npz_bytes(f32, False)}


def seeds_genzoo_npz():
    v, _ = tetra()
    s, tx, ty, S = 0.4, 0.02, -0.03, 64.0
    v2 = np.stack([(s * v[:, 0] + tx + 0.5) * S, (s * v[:, 1] + ty + 0.5) * S], axis=1)
    base = {"vertices_3d": v.astype(np.float32), "scale": np.array([s], np.float32),
            "tx": np.array([tx], np.float32), "ty": np.array([ty], np.float32), "pose": np.zeros((35, 3), np.float32),
            "beta": np.zeros(20, np.float32)}
    return {"seed_with_2d.npz": npz_bytes(dict(base, vertices_2d=v2.astype(np.float32))),
            "seed_without_2d.npz": npz_bytes(base, False)}


def tiny_model(J=3, V=6, B=2):
    rng = np.random.default_rng(6)
    v = rng.normal(size=(V, 3))
    f = np.array([[i, i + 1, i + 2] for i in range(V - 2)], np.int64)
    parents = np.array([[2 ** 32 - 1] + list(range(J - 1)), list(range(J))], np.uint32)
    weights = np.zeros((V, J))
    for i in range(V):
        weights[i, i % J] = 1.0
    reg = np.zeros((J, V))
    for k in range(J):
        reg[k, k] = 1.0
    info = {"format": "paw4d.model", "format_version": "1.0.0", "units": "metres", "source": "fuzz seed",
            "frame": "x forward, y left, z up"}
    text = lambda o: np.frombuffer(json.dumps(o).encode(), np.uint8)  # noqa: E731
    return {"v_template": v, "f": f, "shapedirs": rng.normal(size=(V, 3, B)) * 0.01,
            "posedirs": np.zeros((V, 3, 9 * (J - 1)), np.float32), "J_regressor": reg, "weights": weights,
            "kintree_table": parents.astype(np.int64), "joint_names": text([f"j{k}" for k in range(J)]),
            "shape_names": text([f"b{b}" for b in range(B)]), "preset_names": text(["dog"]),
            "presets": np.zeros((1, B)), "info": text(info)}


def seeds_model_npz():
    m = tiny_model()
    minimal = {k: m[k] for k in ("v_template", "f", "shapedirs", "J_regressor", "weights", "kintree_table")}
    return {"seed_full.npz": npz_bytes(m), "seed_minimal_stored.npz": npz_bytes(minimal, False)}


def seeds_shape_npz():
    # Read against fuzz/shape_npz_fuzz.cc's model: the importer tests' TinySmalModel (J=35,
    # V=70, B=41).
    V, J, B = 70, 35, 41
    rng = np.random.default_rng(7)
    return {"seed_shape.npz": npz_bytes({"betas": rng.normal(size=B), "offsets": rng.normal(size=(V, 3)) * 0.01,
                                         "scale": np.array([1.2]), "pose": np.zeros((J, 3)),
                                         "translation": np.zeros(3)})}


def seeds_plan_json(plan_path):
    if not plan_path:
        return {}
    with open(plan_path) as f:
        plan = json.load(f)
    return {"seed_plan.json": json_bytes(plan)}


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("corpus", help="fuzz/corpus folder")
    parser.add_argument("--plan", help="a plan.json written by paw4d-gen plan (seed of plan_json)")
    args = parser.parse_args()
    targets = {"npy": seeds_npy(), "npz": seeds_npz(), "anime": seeds_anime(), "mesh_ply": seeds_ply(),
               "mesh_obj": seeds_obj(), "mesh_off": seeds_off(), "png": seeds_png(), "exr": seeds_exr(),
               "cameras_json": seeds_cameras_json(), "dataset_manifest": seeds_dataset_manifest(),
               "prediction_manifest": seeds_prediction_manifest(), "results_json": seeds_results_json(),
               "coco_rle": seeds_coco_rle(), "animer_npz": seeds_animer_npz(), "megasam_npz": seeds_megasam_npz(),
               "genzoo_npz": seeds_genzoo_npz(), "model_npz": seeds_model_npz(), "shape_npz": seeds_shape_npz(),
               "plan_json": seeds_plan_json(args.plan)}
    for target, files in targets.items():
        folder = os.path.join(args.corpus, target)
        os.makedirs(folder, exist_ok=True)
        for name in os.listdir(folder):
            if name.startswith("seed_"):
                os.remove(os.path.join(folder, name))
        for name, data in files.items():
            with open(os.path.join(folder, name), "wb") as f:
                f.write(data)
        print(f"{target}: {len(files)} seeds", file=sys.stderr)


if __name__ == "__main__":
    main()
