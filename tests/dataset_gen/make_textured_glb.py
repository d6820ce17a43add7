"""Writes a textured GLB the way a user's tool chain does: Blender's own glTF 2.0 exporter
(io_scene_gltf2, shipped with Blender) with its default settings (+Y up, texture embedded in the
binary chunk), from a mesh given in Blender's Z-up world. Test fixture for the external
appearance tests (tests/dataset_gen/render_test.cc); run inside Blender:

    blender -b --factory-startup -noaudio --python-exit-code 2 -P make_textured_glb.py -- \
        VERTICES.f32 FACES.i32 UV.f32 TEXTURE.png OUT.glb

VERTICES: V x 3 float32 (metres, Z up), FACES: F x 3 int32, UV: V x 2 float32 per vertex in
Blender's convention (origin at the image's bottom-left), TEXTURE: the base colour image.
The exporter converts Z-up to glTF's Y-up ((x, y, z) -> (x, z, -y)) and flips v (glTF's UV
origin is the image's top-left); reading the GLB back must undo both."""
import os
import sys

import bpy
import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "blender_scripts"))
from render_job import triangle_mesh  # noqa: E402  (the generator's own mesh builder)


def main():
    verts_file, faces_file, uv_file, texture_file, out_file = sys.argv[sys.argv.index("--") + 1 :]
    verts = np.fromfile(verts_file, dtype="<f4")
    faces = np.fromfile(faces_file, dtype="<i4")
    nv = verts.size // 3
    uv = np.fromfile(uv_file, dtype="<f4").reshape(nv, 2)
    for obj in list(bpy.data.objects):
        bpy.data.objects.remove(obj, do_unlink=True)

    me = triangle_mesh("textured", verts, faces)
    layer = me.uv_layers.new(name="UVMap")
    layer.data.foreach_set("uv", uv[faces].ravel())

    mat = bpy.data.materials.new("textured")
    mat.use_nodes = True
    nodes, links = mat.node_tree.nodes, mat.node_tree.links
    bsdf = nodes["Principled BSDF"]
    tex = nodes.new("ShaderNodeTexImage")
    tex.image = bpy.data.images.load(os.path.abspath(texture_file))
    links.new(tex.outputs["Color"], bsdf.inputs["Base Color"])
    me.materials.append(mat)

    obj = bpy.data.objects.new("textured", me)
    bpy.context.scene.collection.objects.link(obj)
    bpy.ops.export_scene.gltf(filepath=os.path.abspath(out_file), export_format="GLB")
    if not os.path.isfile(out_file):
        raise RuntimeError(f"{out_file}: the glTF exporter wrote nothing")


main()
