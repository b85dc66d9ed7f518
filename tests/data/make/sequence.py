"""Makes the mesh-sequence test data with Blender as a Python module (bpy 5.0.1).

    /tmp/bpy/bin/python tests/data/make/sequence.py

Writes, from a clean scene (no source model, so no licence beyond the repository's):
- tests/data/SequenceWave/wave_####.obj: frames 1-24 of an icosphere (3 subdivisions,
  162 vertices) moving along +X at 0.5 m/s while a travelling wave ripples its surface
  (a shape key per frame would be the same: each frame is the evaluated mesh). Every
  frame has the same vertices and triangles: the frames correspond.
- tests/data/SequenceRemesh/remesh_####.ply: frames 1-12 of the same sphere moving the
  same way, with a Decimate modifier whose ratio changes from frame to frame (1, 1, 1,
  0.8, 0.8, 0.6, 0.6, 0.6, 0.5, 1, 1, 0.7): runs of corresponding frames broken where
  the ratio changes, as a remeshing simulation cache is.
Both are exported with +Y up (Blender's OBJ default; PLY told so), triangulated,
without normals, UVs or materials.
"""

import math
import os
import shutil

import bpy

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..")


def clean():
    bpy.ops.wm.read_factory_settings(use_empty=True)
    bpy.context.scene.render.fps = 24


def sphere():
    bpy.ops.mesh.primitive_ico_sphere_add(subdivisions=3, radius=0.25)
    return bpy.context.active_object


def wave(obj, frame):
    """Moves `obj` to its place at `frame` and ripples its rest vertices."""
    t = frame / 24.0
    obj.location = (0.5 * t, 0.3, 0.0)
    rest = obj["rest"]
    for v, (x, y, z) in zip(obj.data.vertices, rest):
        r = 1.0 + 0.12 * math.sin(6.0 * x / 0.25 + 2.0 * math.pi * t * 1.5)
        v.co = (x * r, y * r, z * r)
    obj.data.update()


def export(path, fmt):
    kw = dict(filepath=path, export_selected_objects=True, forward_axis="NEGATIVE_Z", up_axis="Y")
    if fmt == "obj":
        bpy.ops.wm.obj_export(
            export_normals=False, export_uv=False, export_materials=False,
            export_triangulated_mesh=True, apply_modifiers=True, **kw)
    else:
        bpy.ops.wm.ply_export(
            export_normals=False, export_uv=False, export_colors="NONE",
            export_triangulated_mesh=True, apply_modifiers=True, ascii_format=False, **kw)


def sequence(folder, stem, fmt, frames, ratios=None):
    out = os.path.join(ROOT, folder)
    shutil.rmtree(out, ignore_errors=True)
    os.makedirs(out)
    clean()
    obj = sphere()
    obj["rest"] = [tuple(v.co) for v in obj.data.vertices]
    if ratios:
        dec = obj.modifiers.new("decimate", "DECIMATE")
    for f in range(1, frames + 1):
        bpy.context.scene.frame_set(f)
        wave(obj, f)
        if ratios:
            dec.ratio = ratios[f - 1]
        obj.select_set(True)
        export(os.path.join(out, f"{stem}_{f:04d}.{fmt}"), fmt)


sequence("SequenceWave", "wave", "obj", 24)
sequence("SequenceRemesh", "remesh", "ply", 12, [1, 1, 1, 0.8, 0.8, 0.6, 0.6, 0.6, 0.5, 1, 1, 0.7])
