"""Renders one PAW4D job inside Blender (>= 3.4, Cycles CPU).

Run by `paw4d-gen render` as
    blender -b --factory-startup -noaudio --python-exit-code 2 -P render_job.py -- JOB.json

All geometry comes from C++ (dataset_gen/render.cc): the per-frame animal vertices in world
coordinates (metres, Z up, ground z = 0) as raw little-endian float32, the triangles as int32,
the rest-pose texture coordinates, and per frame the camera's Blender `matrix_world` (computed by
core/camera.h BlenderMatrixWorldFromOpenCv) and lens (BlenderLensFromIntrinsics). This script only
builds the scene (HDRI world, matched sun, terrain, fur-like material), renders, and writes
through compositor File Output nodes (byte-identical across reruns):
    OUT/rgb/000000.png   8-bit RGB
    OUT/exr/000000.exr   OPEN_EXR_MULTILAYER float32 with Depth.V (planar camera z, background
                         1e10) and IndexOB.V (animal pass_index = 1, terrain 0)
The job file format is documented in docs/generator.md ("Blender job file").
"""
import resource
import time

SCRIPT_START = time.time()  # wall clock when Blender (started, its Python up) runs this script
# CPU seconds (all threads, user + system) Blender spent starting up. CPU times are reported next
# to wall times because they do not grow with other processes' load on a shared machine.
_usage = resource.getrusage(resource.RUSAGE_SELF)
SCRIPT_START_CPU = _usage.ru_utime + _usage.ru_stime

import json
import math
import os
import sys

import bpy
import numpy as np
from mathutils import Matrix, Vector

JOB_FORMAT = "paw4d.blender_job"
JOB_MAJOR = 1


def fail(message):
    # --python-exit-code 2 turns the exception into exit code 2; the C++ side shows this line.
    raise RuntimeError("paw4d render_job.py: " + message)


def set_input(node, names, value):
    """Sets the first input of `node` whose name is in `names` (names differ across versions)."""
    for name in names:
        if name in node.inputs:
            node.inputs[name].default_value = value
            return True
    return False


def read_f32(base, name, count, what):
    path = os.path.join(base, name)
    data = np.fromfile(path, dtype="<f4")
    if data.size != count:
        fail(f"{path}: {what}: expected {count} float32 values, found {data.size}")
    return data


def clear_scene():
    for obj in list(bpy.data.objects):
        bpy.data.objects.remove(obj, do_unlink=True)
    for coll in (bpy.data.meshes, bpy.data.materials, bpy.data.lights, bpy.data.cameras, bpy.data.worlds):
        for block in list(coll):
            coll.remove(block)


def build_animal(job, base):
    nv, nf, nt = job["num_vertices"], job["num_faces"], job["num_frames"]
    verts = read_f32(base, job["vertices_file"], nt * nv * 3, "vertices (frames x vertices x 3)")
    faces = np.fromfile(os.path.join(base, job["faces_file"]), dtype="<i4")
    if faces.size != nf * 3:
        fail(f"{job['faces_file']}: expected {nf * 3} int32 indices, found {faces.size}")
    rest = read_f32(base, job["rest_file"], nv * 3, "rest coordinates")
    part = read_f32(base, job["part_file"], nv * 3, "part attributes")

    me = triangle_mesh("animal", verts[: nv * 3], faces, smooth=True)
    set_vertex_normals(me, verts[: nv * 3], faces.reshape(-1, 3))
    a = me.attributes.new("paw4d_rest", "FLOAT_VECTOR", "POINT")
    a.data.foreach_set("vector", rest)
    a = me.attributes.new("paw4d_part", "FLOAT_VECTOR", "POINT")
    a.data.foreach_set("vector", part)

    obj = bpy.data.objects.new("animal", me)
    obj.pass_index = 1  # object-index pass: the mask
    bpy.context.scene.collection.objects.link(obj)
    appearance = job.get("appearance", {})
    if appearance:
        obj.data.materials.append(appearance_material(appearance, base, me, nv))
    else:
        obj.data.materials.append(fur_material(job["material"]))
    return obj, me, verts, faces.reshape(-1, 3)


def vertex_normals(verts, polygons):
    """Unit vertex normals of a mesh with polygons of one size k: (F, k) int vertex indices into
    the flat float32 (x, y, z, ...) `verts`. Each polygon's normal (Newell's sum of edge cross
    products) is added to its corners' vertices weighted by the corner angle, the weighting
    Blender's own vertex normals use. Summed in float64 by numpy in a fixed order on one thread,
    so the same positions give the same float32 bits on every run (Blender 3.4 sums the same
    terms with atomic float adds from several threads: last bits differ run to run)."""
    v = verts.reshape(-1, 3).astype(np.float64)
    corners = [v[polygons[:, i]] for i in range(polygons.shape[1])]
    face_n = np.zeros((len(polygons), 3))
    for i, p in enumerate(corners):
        face_n += np.cross(p, corners[(i + 1) % len(corners)])
    face_n /= np.maximum(np.linalg.norm(face_n, axis=1, keepdims=True), 1e-300)
    angles = np.empty(polygons.shape)
    for i, p in enumerate(corners):
        to_next, to_prev = corners[(i + 1) % len(corners)] - p, corners[i - 1] - p
        lengths = np.linalg.norm(to_next, axis=1) * np.linalg.norm(to_prev, axis=1)
        cos_angle = np.einsum("ij,ij->i", to_next, to_prev) / np.maximum(lengths, 1e-300)
        angles[:, i] = np.arccos(np.clip(cos_angle, -1.0, 1.0))
    # Per vertex, the sum over its corners in (polygon, corner) order: bincount adds sequentially.
    corner_vertex = polygons.ravel()
    n = np.stack([np.bincount(corner_vertex, (angles * face_n[:, c : c + 1]).ravel(), minlength=len(v)) for c in range(3)],
                 axis=1)
    length = np.linalg.norm(n, axis=1, keepdims=True)
    n = np.where(length > 0, n / np.maximum(length, 1e-300), np.array([0.0, 0.0, 1.0]))
    return n.astype(np.float32)


def set_vertex_normals(me, verts, polygons):
    """Makes Cycles shade `me` with vertex_normals(verts, polygons) instead of the normals Blender
    would compute: custom split normals with auto smooth at 180 degrees, i.e. one smooth normal
    per vertex. Without this, RGB pixels differ by a level now and then between two renders of
    the same job (docs/formats/dataset.md "Determinism"). Call after every change of `verts`."""
    me.use_auto_smooth = True
    me.auto_smooth_angle = math.pi
    me.normals_split_custom_set_from_vertices(vertex_normals(verts, polygons))


def triangle_mesh(name, verts, faces, smooth=False):
    """A mesh from flat float32 vertices (x, y, z, ...) and int32 triangle indices, with
    foreach_set (no per-element Python). No me.validate(): it may drop degenerate faces, and the
    animal's topology must match the GT meshes."""
    nv, nf = verts.size // 3, faces.size // 3
    me = bpy.data.meshes.new(name)
    me.vertices.add(nv)
    me.vertices.foreach_set("co", verts)
    me.loops.add(nf * 3)
    me.loops.foreach_set("vertex_index", faces)
    me.polygons.add(nf)
    me.polygons.foreach_set("loop_start", np.arange(0, nf * 3, 3, dtype=np.int32))
    me.polygons.foreach_set("loop_total", np.full(nf, 3, dtype=np.int32))
    if smooth:
        me.polygons.foreach_set("use_smooth", np.ones(nf, dtype=bool))
    me.update(calc_edges=True)
    return me


def principled_material(name):
    """A node material holding only a Principled BSDF wired to the output."""
    mat = bpy.data.materials.new(name)
    mat.use_nodes = True
    nodes, links = mat.node_tree.nodes, mat.node_tree.links
    nodes.clear()
    out = nodes.new("ShaderNodeOutputMaterial")
    bsdf = nodes.new("ShaderNodeBsdfPrincipled")
    links.new(bsdf.outputs["BSDF"], out.inputs["Surface"])
    return mat, nodes, links, bsdf


def appearance_material(appearance, base, me, nv):
    """External appearance: the variant's texture image through per-vertex UVs transferred by C++
    (nearest surface point on the textured rest mesh), or per-vertex linear RGB colours."""
    mat, nodes, links, bsdf = principled_material("appearance")
    if appearance["kind"] == "textured_mesh":
        uv = read_f32(base, appearance["uv_file"], nv * 2, "per-vertex UVs").reshape(nv, 2)
        loops = np.empty(len(me.loops), dtype=np.int32)
        me.loops.foreach_get("vertex_index", loops)
        layer = me.uv_layers.new(name="paw4d_uv")
        layer.data.foreach_set("uv", uv[loops].ravel())
        # Absolute, or relative to the job file (a texture C++ took out of a GLB).
        image = bpy.data.images.load(os.path.join(base, appearance["image"]), check_existing=True)
        tex = nodes.new("ShaderNodeTexImage")
        tex.image = image
        tex.interpolation = "Linear"
        uv_node = nodes.new("ShaderNodeUVMap")
        uv_node.uv_map = "paw4d_uv"
        links.new(uv_node.outputs["UV"], tex.inputs["Vector"])
        links.new(tex.outputs["Color"], bsdf.inputs["Base Color"])
    elif appearance["kind"] == "vertex_colors":
        rgb = read_f32(base, appearance["colors_file"], nv * 3, "per-vertex colours").reshape(nv, 3)
        rgba = np.concatenate([rgb, np.ones((nv, 1), dtype=np.float32)], axis=1)
        attr = me.attributes.new("paw4d_color", "FLOAT_COLOR", "POINT")
        attr.data.foreach_set("color", rgba.ravel())
        node = nodes.new("ShaderNodeAttribute")
        node.attribute_name = "paw4d_color"
        links.new(node.outputs["Color"], bsdf.inputs["Base Color"])
    else:
        fail(f"unknown appearance kind {appearance['kind']!r}")
    set_input(bsdf, ["Roughness"], 0.8)
    set_input(bsdf, ["Specular", "Specular IOR Level"], 0.25)
    return mat


def fur_material(params):
    """Fur-like procedural material on rest-pose coordinates (moves with the animal).

    Colours: back/base, lighter belly (rest normal pointing down), patches (noise on rest
    coordinates, thresholded), darker extremities (low legs/paws, and far points: snout, ears,
    tail tip), fine strand-like value noise and a bump."""
    mat = bpy.data.materials.new("fur")
    mat.use_nodes = True
    nt = mat.node_tree
    nodes, links = nt.nodes, nt.links
    nodes.clear()
    out = nodes.new("ShaderNodeOutputMaterial")
    bsdf = nodes.new("ShaderNodeBsdfPrincipled")
    links.new(bsdf.outputs["BSDF"], out.inputs["Surface"])

    rest = nodes.new("ShaderNodeAttribute")
    rest.attribute_name = "paw4d_rest"
    part = nodes.new("ShaderNodeAttribute")
    part.attribute_name = "paw4d_part"
    sep = nodes.new("ShaderNodeSeparateXYZ")
    links.new(part.outputs["Vector"], sep.inputs[0])  # x: extremity, y: rest normal z, z: height

    def rgb(value):
        return (value[0], value[1], value[2], 1.0)

    def map_range(socket, a, b):
        m = nodes.new("ShaderNodeMapRange")
        m.clamp = True
        m.inputs["From Min"].default_value = a
        m.inputs["From Max"].default_value = b
        m.inputs["To Min"].default_value = 0.0
        m.inputs["To Max"].default_value = 1.0
        links.new(socket, m.inputs["Value"])
        return m.outputs["Result"]

    def mix(fac_socket, color_a, color_b, blend="MIX"):
        m = nodes.new("ShaderNodeMixRGB")
        m.blend_type = blend
        if isinstance(fac_socket, float):
            m.inputs["Fac"].default_value = fac_socket
        else:
            links.new(fac_socket, m.inputs["Fac"])
        for i, c in ((1, color_a), (2, color_b)):
            if isinstance(c, tuple):
                m.inputs[i].default_value = c
            else:
                links.new(c, m.inputs[i])
        return m.outputs["Color"]

    # Belly / back contrast.
    belly = map_range(sep.outputs["Y"], -0.15, -0.65)
    color = mix(belly, rgb(params["base"]), rgb(params["belly"]))
    # Patches.
    noise = nodes.new("ShaderNodeTexNoise")
    noise.inputs["Scale"].default_value = params["patch_scale"]
    noise.inputs["Detail"].default_value = 3.0
    noise.noise_dimensions = "4D"  # W selects a different patch layout per variant
    noise.inputs["W"].default_value = params["patch_offset"]
    links.new(rest.outputs["Vector"], noise.inputs["Vector"])
    patch = map_range(noise.outputs["Fac"], 0.56, 0.62)
    patch_amount = nodes.new("ShaderNodeMath")
    patch_amount.operation = "MULTIPLY"
    links.new(patch, patch_amount.inputs[0])
    patch_amount.inputs[1].default_value = params["patch_amount"]
    color = mix(patch_amount.outputs["Value"], color, rgb(params["patch"]))
    # Darker extremities: lower legs and paws, and far points (snout, ears, tail tip).
    legs = map_range(sep.outputs["Z"], params["dark_height"], params["dark_height"] * 0.4)
    tips = map_range(sep.outputs["X"], 0.78, 0.97)
    dark = nodes.new("ShaderNodeMath")
    dark.operation = "MAXIMUM"
    links.new(legs, dark.inputs[0])
    links.new(tips, dark.inputs[1])
    dark_amount = nodes.new("ShaderNodeMath")
    dark_amount.operation = "MULTIPLY"
    links.new(dark.outputs["Value"], dark_amount.inputs[0])
    dark_amount.inputs[1].default_value = params["dark_amount"]
    color = mix(dark_amount.outputs["Value"], color, rgb(params["dark"]))
    # Fur strands: fine noise stretched along the body height (rest z), multiplied in.
    mapping = nodes.new("ShaderNodeMapping")
    mapping.inputs["Scale"].default_value = (1.0, 1.0, 0.25)
    links.new(rest.outputs["Vector"], mapping.inputs["Vector"])
    strands = nodes.new("ShaderNodeTexNoise")
    strands.inputs["Scale"].default_value = params["fur_scale"]
    strands.inputs["Detail"].default_value = 2.0
    links.new(mapping.outputs["Vector"], strands.inputs["Vector"])
    strand_value = nodes.new("ShaderNodeMapRange")
    strand_value.inputs["From Min"].default_value = 0.3
    strand_value.inputs["From Max"].default_value = 0.7
    strand_value.inputs["To Min"].default_value = 0.8
    strand_value.inputs["To Max"].default_value = 1.15
    links.new(strands.outputs["Fac"], strand_value.inputs["Value"])
    gray = nodes.new("ShaderNodeCombineXYZ")
    for i in range(3):
        links.new(strand_value.outputs["Result"], gray.inputs[i])
    color = mix(1.0, color, gray.outputs["Vector"], blend="MULTIPLY")
    links.new(color, bsdf.inputs["Base Color"])
    bump = nodes.new("ShaderNodeBump")
    bump.inputs["Strength"].default_value = 0.25
    links.new(strands.outputs["Fac"], bump.inputs["Height"])
    links.new(bump.outputs["Normal"], bsdf.inputs["Normal"])
    set_input(bsdf, ["Roughness"], params["roughness"])
    set_input(bsdf, ["Specular", "Specular IOR Level"], 0.25)
    set_input(bsdf, ["Sheen", "Sheen Weight"], 0.6)
    set_input(bsdf, ["Sheen Tint"], 0.5)
    return mat


def hdri_sun_direction(image, rotation_z):
    """Direction (world, unit) and colour of the brightest HDRI region: the sun to match."""
    w, h = image.size
    px = np.empty(w * h * 4, dtype=np.float32)
    image.pixels.foreach_get(px)
    px = px.reshape(h, w, 4)[:, :, :3]
    lum = px @ np.array([0.2126, 0.7152, 0.0722], dtype=np.float32)
    # Upper hemisphere only (rows are bottom to top in Blender's pixel buffer).
    lum[: h // 2, :] = 0.0
    idx = int(np.argmax(lum))
    row, col = divmod(idx, w)
    u = (col + 0.5) / w
    v = (row + 0.5) / h
    phi = (u - 0.5) * 2.0 * math.pi  # Blender equirectangular: u = atan2(y, -x) / 2pi + 0.5
    elev = (v - 0.5) * math.pi
    d_tex = Vector((-math.cos(phi) * math.cos(elev), math.sin(phi) * math.cos(elev), math.sin(elev)))
    # The Mapping node rotates the lookup vector by Rz(rotation_z): d_tex = Rz d_world.
    d_world = Matrix.Rotation(-rotation_z, 3, "Z") @ d_tex
    peak = px[row, col]
    color = peak / max(float(peak.max()), 1e-6)
    return d_world.normalized(), tuple(float(c) for c in color), float(lum[row, col]), float(np.median(lum[h // 2 :]))


def build_world(job):
    wj = job["world"]
    path = os.path.join(bpy.utils.system_resource("DATAFILES"), "studiolights", "world", wj["hdri"])
    if "hdri_path" in wj:  # a user HDRI (plan --hdri-dir), checked by paw4d-gen plan
        path = wj["hdri_path"]
        if not os.path.isfile(path):
            fail(f"HDRI {path} not found (the plan's --hdri-dir)")
    elif not os.path.isfile(path):
        fail(f"HDRI {path} not found (Blender's shipped studiolights/world); pick one of "
             + ", ".join(sorted(os.listdir(os.path.dirname(path)))) if os.path.isdir(os.path.dirname(path)) else path)
    world = bpy.data.worlds.new("paw4d_world")
    bpy.context.scene.world = world
    world.use_nodes = True
    nodes, links = world.node_tree.nodes, world.node_tree.links
    nodes.clear()
    coord = nodes.new("ShaderNodeTexCoord")
    mapping = nodes.new("ShaderNodeMapping")
    mapping.inputs["Rotation"].default_value = (0.0, 0.0, wj["rotation_rad"])
    env = nodes.new("ShaderNodeTexEnvironment")
    env.image = bpy.data.images.load(path, check_existing=True)
    bg = nodes.new("ShaderNodeBackground")
    bg.inputs["Strength"].default_value = wj["strength"]
    out = nodes.new("ShaderNodeOutputWorld")
    links.new(coord.outputs["Generated"], mapping.inputs["Vector"])
    links.new(mapping.outputs["Vector"], env.inputs["Vector"])
    links.new(env.outputs["Color"], bg.inputs["Color"])
    links.new(bg.outputs["Background"], out.inputs["Surface"])

    # Sun matched to the HDRI: direction and colour of its brightest upper-hemisphere region.
    direction, color, peak, median = hdri_sun_direction(env.image, wj["rotation_rad"])
    if direction.z < math.sin(math.radians(8.0)):  # sun below/at the horizon: lift it a little
        direction.z = math.sin(math.radians(8.0))
        direction.normalize()
    sun = bpy.data.lights.new("sun", "SUN")
    # Strength scales with how dominant the HDRI's peak is (clear sky vs overcast).
    dominance = min(1.0, math.log10(max(peak / max(median, 1e-6), 1.0)) / 2.0)
    sun.energy = job["sun"]["strength"] * (0.35 + 0.65 * dominance)
    sun.color = color
    sun.angle = math.radians(job["sun"]["angle_deg"])
    sun_obj = bpy.data.objects.new("sun", sun)
    sun_obj.rotation_mode = "QUATERNION"
    sun_obj.rotation_quaternion = direction.to_track_quat("Z", "Y")
    bpy.context.scene.collection.objects.link(sun_obj)
    return {"sun_direction": list(direction), "sun_energy": sun.energy, "sun_color": list(color)}


def value_noise(x, y, seed, octaves=4):
    """Smooth value noise (fbm) in numpy, deterministic in `seed`."""
    rng = np.random.default_rng(seed)
    table = rng.random((256, 256)).astype(np.float64)
    total = np.zeros_like(x)
    amp, freq, norm = 1.0, 1.0, 0.0
    for _ in range(octaves):
        xs, ys = x * freq, y * freq
        x0, y0 = np.floor(xs).astype(np.int64), np.floor(ys).astype(np.int64)
        fx, fy = xs - x0, ys - y0
        fx, fy = fx * fx * (3 - 2 * fx), fy * fy * (3 - 2 * fy)
        def t(i, j):
            return table[(x0 + i) & 255, (y0 + j) & 255]
        v = (t(0, 0) * (1 - fx) + t(1, 0) * fx) * (1 - fy) + (t(0, 1) * (1 - fx) + t(1, 1) * fx) * fy
        total += amp * (v * 2.0 - 1.0)
        norm += amp
        amp *= 0.5
        freq *= 2.0
    return total / norm


def build_user_terrain(job, base):
    """A user terrain mesh (plan --terrain), written by C++ as raw arrays; world frame."""
    tj = job["terrain"]
    nv, nf = tj["mesh_num_vertices"], tj["mesh_num_faces"]
    verts = read_f32(base, tj["mesh_vertices_file"], nv * 3, "terrain vertices")
    faces = np.fromfile(os.path.join(base, tj["mesh_faces_file"]), dtype="<i4")
    if faces.size != nf * 3:
        fail(f"{tj['mesh_faces_file']}: expected {nf * 3} int32 indices, found {faces.size}")
    me = triangle_mesh("terrain", verts, faces)
    obj = bpy.data.objects.new("terrain", me)
    obj.pass_index = 0
    bpy.context.scene.collection.objects.link(obj)
    obj.data.materials.append(grass_material(tj))


def build_terrain(job, base):
    tj = job["terrain"]
    if "mesh_vertices_file" in tj:
        build_user_terrain(job, base)
        return
    n = tj["grid"]
    s = np.linspace(-1.0, 1.0, n)
    # Quadratic spacing: dense near the animal, sparse towards the far edge (lower hemisphere).
    coords = np.sign(s) * (s * s) * tj["half_size"]
    gx, gy = np.meshgrid(coords, coords, indexing="xy")
    cx, cy = tj["flat_center"]
    r = np.hypot(gx - cx, gy - cy)
    t = np.clip((r - tj["flat_radius"]) / tj["ramp"], 0.0, 1.0)
    ramp = t * t * (3 - 2 * t)  # exactly 0 inside the flat zone: the animal's feet stay on z = 0
    hills = value_noise(gx / tj["feature_size"], gy / tj["feature_size"], tj["seed"])
    gz = tj["relief_amplitude"] * ramp * (hills + 0.35) * np.clip(r / (tj["flat_radius"] + tj["ramp"]), 0, 4)
    gz = np.where(ramp > 0, gz, 0.0)
    verts = np.stack([gx.ravel(), gy.ravel(), gz.ravel()], axis=1).astype(np.float32)
    i, j = np.meshgrid(np.arange(n - 1), np.arange(n - 1), indexing="xy")
    a = (j * n + i).ravel()
    quads = np.stack([a, a + 1, a + n + 1, a + n], axis=1).astype(np.int32)
    me = bpy.data.meshes.new("terrain")
    me.vertices.add(len(verts))
    me.vertices.foreach_set("co", verts.ravel())
    me.loops.add(quads.size)
    me.loops.foreach_set("vertex_index", quads.ravel())
    me.polygons.add(len(quads))
    me.polygons.foreach_set("loop_start", np.arange(0, quads.size, 4, dtype=np.int32))
    me.polygons.foreach_set("loop_total", np.full(len(quads), 4, dtype=np.int32))
    me.polygons.foreach_set("use_smooth", np.ones(len(quads), dtype=bool))
    me.update(calc_edges=True)
    set_vertex_normals(me, verts.ravel(), quads)
    obj = bpy.data.objects.new("terrain", me)
    obj.pass_index = 0
    bpy.context.scene.collection.objects.link(obj)
    obj.data.materials.append(grass_material(tj))


def grass_material(tj):
    mat, nodes, links, bsdf = principled_material("grass")
    coord = nodes.new("ShaderNodeTexCoord")
    # Large-scale colour variation between two greens, then dry/soil patches.
    big = nodes.new("ShaderNodeTexNoise")
    big.inputs["Scale"].default_value = 0.15
    big.inputs["Detail"].default_value = 4.0
    links.new(coord.outputs["Object"], big.inputs["Vector"])
    ramp = nodes.new("ShaderNodeValToRGB")
    cr = ramp.color_ramp
    cr.elements[0].position = 0.35
    cr.elements[0].color = tuple(tj["grass_dark"]) + (1.0,)
    cr.elements[1].position = 0.65
    cr.elements[1].color = tuple(tj["grass_light"]) + (1.0,)
    links.new(big.outputs["Fac"], ramp.inputs["Fac"])
    dry = nodes.new("ShaderNodeTexNoise")
    dry.inputs["Scale"].default_value = 0.6
    dry.inputs["Detail"].default_value = 6.0
    links.new(coord.outputs["Object"], dry.inputs["Vector"])
    dry_mask = nodes.new("ShaderNodeMapRange")
    dry_mask.clamp = True
    dry_mask.inputs["From Min"].default_value = 0.62
    dry_mask.inputs["From Max"].default_value = 0.72
    links.new(dry.outputs["Fac"], dry_mask.inputs["Value"])
    mix = nodes.new("ShaderNodeMixRGB")
    links.new(dry_mask.outputs["Result"], mix.inputs["Fac"])
    links.new(ramp.outputs["Color"], mix.inputs[1])
    mix.inputs[2].default_value = tuple(tj["soil"]) + (1.0,)
    # Blades: very fine noise modulating value and a bump.
    blades = nodes.new("ShaderNodeTexNoise")
    blades.inputs["Scale"].default_value = 120.0
    blades.inputs["Detail"].default_value = 2.0
    links.new(coord.outputs["Object"], blades.inputs["Vector"])
    shade = nodes.new("ShaderNodeMixRGB")
    shade.blend_type = "MULTIPLY"
    shade.inputs["Fac"].default_value = 0.5
    links.new(mix.outputs["Color"], shade.inputs[1])
    links.new(blades.outputs["Fac"], shade.inputs[2])
    links.new(shade.outputs["Color"], bsdf.inputs["Base Color"])
    bump = nodes.new("ShaderNodeBump")
    bump.inputs["Strength"].default_value = 0.6
    links.new(blades.outputs["Fac"], bump.inputs["Height"])
    links.new(bump.outputs["Normal"], bsdf.inputs["Normal"])
    set_input(bsdf, ["Roughness"], 0.92)
    set_input(bsdf, ["Specular", "Specular IOR Level"], 0.15)
    return mat


def setup_device(scene, device):
    """Cycles on the CPU, or on every GPU of `device` (CUDA, OPTIX, HIP) that this Blender sees."""
    if device == "CPU":
        scene.cycles.device = "CPU"
        return
    prefs = bpy.context.preferences.addons["cycles"].preferences
    try:
        prefs.compute_device_type = device
    except TypeError:
        fail(f"this Blender build has no {device} support (Debian's renders on CPU only); use --device CPU")
    if hasattr(prefs, "refresh_devices"):
        prefs.refresh_devices()
    else:
        prefs.get_devices()
    gpus = [d for d in prefs.devices if d.type == device]
    if not gpus:
        fail(f"no {device} device found by Blender ({[d.name + ':' + d.type for d in prefs.devices]}); use --device CPU")
    for d in prefs.devices:
        d.use = d.type == device
    scene.cycles.device = "GPU"


def setup_render(job, out_dir):
    scene = bpy.context.scene
    r = job["render"]
    scene.render.engine = "CYCLES"
    setup_device(scene, r.get("device", "CPU"))
    scene.cycles.samples = r["samples"]
    scene.cycles.use_adaptive_sampling = True
    scene.cycles.adaptive_threshold = r["adaptive_threshold"]
    scene.cycles.seed = r["seed"]
    scene.cycles.use_animated_seed = False
    scene.cycles.use_denoising = False  # Debian's build has no OpenImageDenoise
    if hasattr(scene.cycles, "use_preview_denoising"):
        scene.cycles.use_preview_denoising = False
    scene.cycles.max_bounces = r["max_bounces"]
    scene.cycles.diffuse_bounces = min(2, r["max_bounces"])
    scene.cycles.glossy_bounces = min(2, r["max_bounces"])
    scene.cycles.transmission_bounces = min(2, r["max_bounces"])
    scene.cycles.transparent_max_bounces = 4
    scene.cycles.volume_bounces = 0
    scene.cycles.caustics_reflective = False
    scene.cycles.caustics_refractive = False
    scene.render.use_motion_blur = False
    scene.render.film_transparent = False
    scene.render.resolution_x = job["width"]
    scene.render.resolution_y = job["height"]
    scene.render.resolution_percentage = 100
    scene.render.pixel_aspect_x = 1.0
    scene.render.pixel_aspect_y = 1.0
    # Keep Cycles' scene (BVH of the terrain, shaders, HDRI) across the frames of the job; only
    # the animal's vertices and the camera change. PAW4D_BENCH_NO_PERSISTENT_DATA=1 switches it off
    # for bench/gen_throughput.sh's before/after comparison only.
    scene.render.use_persistent_data = os.environ.get("PAW4D_BENCH_NO_PERSISTENT_DATA", "0") != "1"
    if r.get("threads", 0) > 0:
        scene.render.threads_mode = "FIXED"
        scene.render.threads = r["threads"]
    scene.view_settings.view_transform = r.get("view_transform", "Filmic")
    scene.frame_start = 0
    scene.frame_end = job["num_frames"] - 1

    vl = scene.view_layers[0]
    vl.use_pass_z = True
    vl.use_pass_object_index = True

    scene.use_nodes = True
    tree = scene.node_tree
    tree.nodes.clear()
    rl = tree.nodes.new("CompositorNodeRLayers")
    comp = tree.nodes.new("CompositorNodeComposite")
    tree.links.new(rl.outputs["Image"], comp.inputs["Image"])

    rgb = tree.nodes.new("CompositorNodeOutputFile")
    rgb.base_path = out_dir
    rgb.format.file_format = "PNG"
    rgb.format.color_mode = "RGB"
    rgb.format.color_depth = "8"
    rgb.format.compression = 15
    rgb.file_slots[0].path = "rgb/######"
    tree.links.new(rl.outputs["Image"], rgb.inputs[0])

    exr = tree.nodes.new("CompositorNodeOutputFile")
    exr.base_path = os.path.join(out_dir, "exr", "######")
    exr.format.file_format = "OPEN_EXR_MULTILAYER"
    exr.format.color_depth = "32"
    exr.format.exr_codec = "ZIP"
    exr.layer_slots.clear()
    exr.layer_slots.new("Depth")
    exr.layer_slots.new("IndexOB")
    tree.links.new(rl.outputs["Depth"], exr.inputs["Depth"])
    tree.links.new(rl.outputs["IndexOB"], exr.inputs["IndexOB"])


def main():
    argv = sys.argv[sys.argv.index("--") + 1 :] if "--" in sys.argv else []
    if len(argv) != 1:
        fail("usage: blender -b --factory-startup -P render_job.py -- JOB.json")
    job_path = os.path.abspath(argv[0])
    with open(job_path) as f:
        job = json.load(f)
    if job.get("format") != JOB_FORMAT or int(str(job.get("format_version", "0")).split(".")[0]) != JOB_MAJOR:
        fail(f"{job_path}: not a {JOB_FORMAT} {JOB_MAJOR}.x file (rerun paw4d-gen render from the same build)")
    base = os.path.dirname(job_path)
    out_dir = os.path.join(base, job["output_dir"])

    t0, c0 = time.time(), time.process_time()
    clear_scene()
    scene = bpy.context.scene
    animal, me, verts, faces = build_animal(job, base)
    sun_info = build_world(job)
    build_terrain(job, base)
    cam_data = bpy.data.cameras.new("camera")
    cam_data.sensor_fit = "HORIZONTAL"
    cam_data.shift_x = 0.0
    cam_data.shift_y = 0.0
    cam_data.clip_start = job["clip_start"]
    cam_data.clip_end = job["clip_end"]
    cam = bpy.data.objects.new("camera", cam_data)
    scene.collection.objects.link(cam)
    scene.camera = cam
    setup_render(job, out_dir)
    t_setup, c_setup = time.time() - t0, time.process_time() - c0

    nv = job["num_vertices"]
    render_s = 0.0
    update_s = 0.0  # per-frame scene changes (frame, animal vertices, camera) outside render()
    frame_render_s, frame_render_cpu_s = [], []
    for f in range(job["num_frames"]):
        t = time.time()
        scene.frame_set(f)
        me.vertices.foreach_set("co", verts[f * nv * 3 : (f + 1) * nv * 3])
        me.update()
        set_vertex_normals(me, verts[f * nv * 3 : (f + 1) * nv * 3], faces)
        c = job["cameras"][f]
        cam.matrix_world = Matrix([c["matrix_world"][4 * i : 4 * i + 4] for i in range(4)])
        cam_data.sensor_width = c["sensor_width_mm"]
        cam_data.lens = c["lens_mm"]
        update_s += time.time() - t
        t, c = time.time(), time.process_time()
        bpy.ops.render.render(write_still=False)  # Cycles, then the compositor's File Output writes
        frame_render_s.append(time.time() - t)
        frame_render_cpu_s.append(time.process_time() - c)
        render_s += frame_render_s[-1]
    info = {"blender_version": bpy.app.version_string, "script_start_epoch_s": SCRIPT_START, "setup_s": t_setup,
            "render_s": render_s, "frame_render_s": frame_render_s, "frame_update_s": update_s,
            "startup_cpu_s": SCRIPT_START_CPU, "setup_cpu_s": c_setup, "frame_render_cpu_s": frame_render_cpu_s,
            "device": bpy.context.scene.cycles.device,
            "persistent_data": scene.render.use_persistent_data}
    info.update(sun_info)
    with open(os.path.join(base, "blender_info.json"), "w") as f:
        json.dump(info, f, indent=2)


if __name__ == "__main__":  # Blender's -P runs it as __main__; tests import triangle_mesh
    main()
