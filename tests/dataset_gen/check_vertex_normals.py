"""Checks the vertex normals render_job.py gives Cycles (tests/dataset_gen/render_test.cc); run
inside Blender:

    blender -b --factory-startup -noaudio --python-exit-code 2 -P check_vertex_normals.py -- OUT.json

Two meshes, large enough that Blender splits its normal computation over several threads:
  - a triangulated sphere of radius 1 (about 40 000 triangles): render_job.vertex_normals must
    agree with the sphere's analytic normal (the vertex position) and with Blender's own normals;
  - a quad grid on the paraboloid z = 0.1 (x^2 + y^2) (25 600 quads, like the procedural
    terrain): analytic normal (-0.2 x, -0.2 y, 1) / norm.
For each mesh the coordinates are set again and the normals recomputed REPEATS times; the loop
normals Cycles shades with (Mesh.calc_normals_split) are hashed each time. With
render_job.set_vertex_normals every recomputation must give the same bits; Blender's own
normals (the mesh without custom normals) are hashed too, for the record: Blender 3.4 sums them
with atomic float adds from several threads, so their last bits may change between
recomputations.

OUT.json: {"sphere": {...}, "grid": {...}} with, per mesh, distinct_custom (number of distinct
loop-normal hashes with set_vertex_normals), distinct_blender (the same for Blender's own
normals), max_deg_analytic (largest angle between vertex_normals and the analytic normal),
max_deg_blender (largest angle between vertex_normals and Blender's vertex normals)."""
import hashlib
import json
import os
import sys

import bpy
import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "blender_scripts"))
import render_job  # noqa: E402  (the generator's own Blender script)

REPEATS = 12


def sphere(n_lat=100, n_lon=200):
    """Vertices on the unit sphere (poles included) and their triangles, outward winding."""
    lat = np.linspace(0.0, np.pi, n_lat + 1)[1:-1]
    lon = np.linspace(0.0, 2.0 * np.pi, n_lon, endpoint=False)
    la, lo = np.meshgrid(lat, lon, indexing="ij")
    ring = np.stack([np.sin(la) * np.cos(lo), np.sin(la) * np.sin(lo), np.cos(la)], axis=-1).reshape(-1, 3)
    verts = np.concatenate([[[0.0, 0.0, 1.0]], ring, [[0.0, 0.0, -1.0]]])
    south = len(verts) - 1
    idx = lambda i, j: 1 + i * n_lon + (j % n_lon)  # noqa: E731
    tris = []
    for j in range(n_lon):
        tris.append((0, idx(0, j), idx(0, j + 1)))
        tris.append((south, idx(n_lat - 2, j + 1), idx(n_lat - 2, j)))
        for i in range(n_lat - 2):
            tris.append((idx(i, j), idx(i + 1, j), idx(i + 1, j + 1)))
            tris.append((idx(i, j), idx(i + 1, j + 1), idx(i, j + 1)))
    return verts.astype(np.float32), np.array(tris, dtype=np.int32)


def paraboloid_grid(n=161, half=4.0):
    s = np.linspace(-half, half, n)
    gx, gy = np.meshgrid(s, s, indexing="xy")
    verts = np.stack([gx.ravel(), gy.ravel(), 0.1 * (gx * gx + gy * gy).ravel()], axis=1).astype(np.float32)
    i, j = np.meshgrid(np.arange(n - 1), np.arange(n - 1), indexing="xy")
    a = (j * n + i).ravel()
    quads = np.stack([a, a + 1, a + n + 1, a + n], axis=1).astype(np.int32)
    normals = np.stack([-0.2 * verts[:, 0], -0.2 * verts[:, 1], np.ones(len(verts))], axis=1)
    return verts, quads, normals / np.linalg.norm(normals, axis=1, keepdims=True)


def polygon_mesh(name, verts, polygons):
    me = bpy.data.meshes.new(name)
    k = polygons.shape[1]
    me.vertices.add(len(verts))
    me.vertices.foreach_set("co", verts.ravel())
    me.loops.add(polygons.size)
    me.loops.foreach_set("vertex_index", polygons.ravel())
    me.polygons.add(len(polygons))
    me.polygons.foreach_set("loop_start", np.arange(0, polygons.size, k, dtype=np.int32))
    me.polygons.foreach_set("loop_total", np.full(len(polygons), k, dtype=np.int32))
    me.polygons.foreach_set("use_smooth", np.ones(len(polygons), dtype=bool))
    me.update(calc_edges=True)
    return me


def loop_normal_hash(me):
    me.calc_normals_split()
    n = np.empty(len(me.loops) * 3, dtype=np.float32)
    me.loops.foreach_get("normal", n)
    return hashlib.sha256(n.tobytes()).hexdigest()


def blender_vertex_normals(me):
    n = np.empty(len(me.vertices) * 3, dtype=np.float32)
    me.vertex_normals.foreach_get("vector", n)
    return n.reshape(-1, 3)


def max_angle_deg(a, b):
    cos = np.einsum("ij,ij->i", a.astype(np.float64), b.astype(np.float64))
    cos /= np.linalg.norm(a, axis=1) * np.linalg.norm(b, axis=1)
    return float(np.degrees(np.arccos(np.clip(cos, -1.0, 1.0))).max())


def check(name, verts, polygons, analytic):
    plain = polygon_mesh(name + "_blender", verts, polygons)
    custom = polygon_mesh(name + "_custom", verts, polygons)
    blender_hashes, custom_hashes = set(), set()
    for _ in range(REPEATS):
        for me in (plain, custom):
            me.vertices.foreach_set("co", verts.ravel())
            me.update()
        render_job.set_vertex_normals(custom, verts.ravel(), polygons)
        blender_hashes.add(loop_normal_hash(plain))
        custom_hashes.add(loop_normal_hash(custom))
    mine = render_job.vertex_normals(verts.ravel(), polygons)
    return {"vertices": len(verts), "polygons": len(polygons),
            "distinct_custom": len(custom_hashes), "distinct_blender": len(blender_hashes),
            "max_deg_analytic": max_angle_deg(mine, analytic),
            "max_deg_blender": max_angle_deg(mine, blender_vertex_normals(plain))}


def main():
    out_file = sys.argv[sys.argv.index("--") + 1]
    for obj in list(bpy.data.objects):
        bpy.data.objects.remove(obj, do_unlink=True)
    sv, st = sphere()
    gv, gq, gn = paraboloid_grid()
    result = {"sphere": check("sphere", sv, st, sv), "grid": check("grid", gv, gq, gn)}
    with open(out_file, "w") as f:
        json.dump(result, f, indent=2)


main()
