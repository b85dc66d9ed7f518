"""Peer pipeline in Blender (bpy): temporal motion snapshot done the way a Blender user would.

N copies of the evaluated (skinned/morphed/animated) meshes at equal times over the first action's
frame range, joined into one mesh, voxel-remeshed (Blender's OpenVDB remesher) at voxel =
longest side / RES, exported as STL. Prints one line: PEER key=value ...

usage: python3 benches/peers/blender.py INPUT.glb N RES OUT.stl
install (Blender as a Python module, ~300 MB):
    python3 -m venv /tmp/peer && /tmp/peer/bin/pip install bpy==5.0.1
benches/performance.sh runs it (PYTHON=/tmp/peer/bin/python3) as a whole process beside futurist's
own jobs, alternated with them, and puts it in docs/performance.md's table.
The STL it writes is in Blender's units (metres).
"""
import sys, time
import bpy, bmesh

path, n, res, out = sys.argv[1], int(sys.argv[2]), float(sys.argv[3]), sys.argv[4]
t0 = time.time()
bpy.ops.wm.read_factory_settings(use_empty=True)
bpy.ops.import_scene.gltf(filepath=path)
sc = bpy.context.scene
# the importer adds an icosphere as the armatures' bone display shape: it is not part of the model
shapes = {pb.custom_shape for o in sc.objects if o.type == 'ARMATURE' for pb in o.pose.bones if pb.custom_shape}
meshes = [o for o in sc.objects if o.type == 'MESH' and o not in shapes]
acts = list(bpy.data.actions)
f0, f1 = (acts[0].frame_range if acts else (sc.frame_start, sc.frame_end))
bm = bmesh.new()
for k in range(n):
    f = f0 + (f1 - f0) * k / max(n - 1, 1)
    sc.frame_set(int(f), subframe=f - int(f))
    dg = bpy.context.evaluated_depsgraph_get()
    for o in meshes:
        ev = o.evaluated_get(dg)
        m = ev.to_mesh()
        m.transform(ev.matrix_world)
        bm.from_mesh(m)
        ev.to_mesh_clear()
me = bpy.data.meshes.new("snap")
bm.to_mesh(me)
bm.free()
tris_in = sum(len(p.vertices) - 2 for p in me.polygons)
ob = bpy.data.objects.new("snap", me)
sc.collection.objects.link(ob)
for o in list(sc.objects):
    if o is not ob:
        bpy.data.objects.remove(o, do_unlink=True)
bpy.context.view_layer.update()
size = max(ob.dimensions)
t1 = time.time()
mod = ob.modifiers.new("r", "REMESH")
mod.mode = 'VOXEL'
mod.voxel_size = size / res
bpy.context.view_layer.objects.active = ob
ob.select_set(True)
bpy.ops.object.modifier_apply(modifier="r")
t2 = time.time()
bpy.ops.wm.stl_export(filepath=out, export_selected_objects=True)
t3 = time.time()
print(f"PEER tool=blender-{bpy.app.version_string} copies={n} tris_in={tris_in} voxel={size/res:.6f} "
      f"sample_s={t1-t0:.3f} remesh_s={t2-t1:.3f} export_s={t3-t2:.3f} total_s={t3-t0:.3f} polys_out={len(ob.data.polygons)}")
