"""Makes the FBX test files from the bundled glTF models, and the ASCII one.

Run again with Blender as a Python module (bpy 5.0.1):
    /tmp/bpy/bin/python tests/data/make/fbx.py
from the repository root. Blender imports each glTF and exports binary FBX
7.4 with its animation baked at every frame and nothing simplified away
(bake_anim_step=1, bake_anim_simplify_factor=0), Z up and centimetres, so
that the reader's unit and axis conversion is exercised. Blender writes no
ASCII FBX, so the ASCII file (an animated box, two takes) is written here by
hand, as FBX 7.3 ASCII.
"""

import os
import sys

import bpy

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", "..", ".."))
DATA = os.path.join(ROOT, "tests", "data")


def fresh(gltf):
    """An empty Blender with `gltf` imported, textures and UVs dropped (the
    sculptor reads positions only) and the importer's bone-shape spheres gone."""
    bpy.ops.wm.read_factory_settings(use_empty=True)
    bpy.ops.import_scene.gltf(filepath=os.path.join(DATA, gltf))
    for o in list(bpy.data.objects):
        if o.name.startswith("Icosphere"):
            bpy.data.objects.remove(o)
    for m in bpy.data.meshes:
        while m.uv_layers:
            m.uv_layers.remove(m.uv_layers[0])
        m.materials.clear()


def export(rel, all_actions, **extra):
    """Binary FBX 7.4 of the scene, Z up, keys at every frame."""
    path = os.path.join(DATA, rel)
    bpy.ops.export_scene.fbx(
        filepath=path,
        object_types={"ARMATURE", "MESH", "EMPTY"},
        add_leaf_bones=False,
        path_mode="STRIP",
        embed_textures=False,
        use_tspace=False,
        axis_up="Z",
        axis_forward="-Y",
        bake_anim=True,
        bake_anim_step=1,
        bake_anim_simplify_factor=0,
        bake_anim_use_all_actions=all_actions,
        bake_anim_use_nla_strips=False,
        bake_anim_force_startend_keying=True,
        **extra,
    )
    print(rel, os.path.getsize(path), "bytes")


def one_take(gltf, rel, take):
    """The model's one animation as one take named `take`, over the glTF's
    own key range (the importer puts time t at frame 24 t)."""
    fresh(gltf)
    scene = bpy.context.scene
    scene.name = take
    first, last = None, None
    for a in bpy.data.actions:
        lo, hi = a.frame_range
        first = lo if first is None else min(first, lo)
        last = hi if last is None else max(last, hi)
    scene.frame_start, scene.frame_end = round(first), round(last)
    export(rel, all_actions=False)


def cesium_man():
    one_take("CesiumMan/CesiumMan.glb", "CesiumMan/CesiumMan.fbx", "Walk")


def morph_cube():
    one_take(
        "AnimatedMorphCube/AnimatedMorphCube.glb",
        "AnimatedMorphCube/AnimatedMorphCube.fbx",
        "Morph",
    )


def box_takes():
    """BoxAnimated: two objects, each with its own motion; Blender writes a
    take per object and action."""
    fresh("BoxAnimated/BoxAnimated.glb")
    export("BoxAnimated/BoxAnimated-takes.fbx", all_actions=True)


def ascii_box():
    """A unit box (2 cm edge, centimetres, Z up) moving 10 cm along X over
    one second, then back in a second take, as FBX 7.3 ASCII."""
    rel = "AsciiBox/AsciiBox.fbx"
    path = os.path.join(DATA, rel)
    os.makedirs(os.path.dirname(path), exist_ok=True)
    with open(path, "w", newline="\n") as f:
        f.write(ascii_fbx())
    print(rel, os.path.getsize(path), "bytes")


KTIME = 46186158000  # FBX ticks a second


def ascii_fbx():
    verts = [
        (-1, -1, -1), (1, -1, -1), (1, 1, -1), (-1, 1, -1),
        (-1, -1, 1), (1, -1, 1), (1, 1, 1), (-1, 1, 1),
    ]
    # Outward quads; FBX ends each polygon with a negated (-i - 1) index.
    quads = [
        (0, 3, 2, 1), (4, 5, 6, 7), (0, 1, 5, 4),
        (1, 2, 6, 5), (2, 3, 7, 6), (3, 0, 4, 7),
    ]
    v = ",".join(f"{c}" for p in verts for c in p)
    idx = ",".join(
        ",".join(str(i) for i in q[:-1]) + f",{-q[-1] - 1}" for q in quads
    )
    takes = [("Go", [(0, 0.0), (1, 10.0)]), ("Back", [(0, 10.0), (1, 0.0)])]
    objects = [
        f'''	Geometry: 1000, "Geometry::BoxMesh", "Mesh" {{
		Vertices: *{3 * len(verts)} {{
			a: {v}
		}}
		PolygonVertexIndex: *{4 * len(quads)} {{
			a: {idx}
		}}
		GeometryVersion: 124
	}}
	Model: 2000, "Model::Box", "Mesh" {{
		Version: 232
		Properties70:  {{
			P: "Lcl Translation", "Lcl Translation", "", "A",0,0,0
		}}
		Shading: T
		Culling: "CullingOff"
	}}''']
    connections = ['	C: "OO",2000,0', '	C: "OO",1000,2000']
    for k, (name, keys) in enumerate(takes):
        stack, layer, node, curve = 3000 + 10 * k, 3001 + 10 * k, 3002 + 10 * k, 3003 + 10 * k
        times = ",".join(str(round(t * KTIME)) for t, _ in keys)
        values = ",".join(str(x) for _, x in keys)
        stop = round(keys[-1][0] * KTIME)
        objects.append(f'''	AnimationStack: {stack}, "AnimStack::{name}", "" {{
		Properties70:  {{
			P: "LocalStart", "KTime", "Time", "",0
			P: "LocalStop", "KTime", "Time", "",{stop}
			P: "ReferenceStart", "KTime", "Time", "",0
			P: "ReferenceStop", "KTime", "Time", "",{stop}
		}}
	}}
	AnimationLayer: {layer}, "AnimLayer::BaseLayer", "" {{
	}}
	AnimationCurveNode: {node}, "AnimCurveNode::T", "" {{
		Properties70:  {{
			P: "d|X", "Number", "", "A",{keys[0][1]}
			P: "d|Y", "Number", "", "A",0
			P: "d|Z", "Number", "", "A",0
		}}
	}}
	AnimationCurve: {curve}, "AnimCurve::", "" {{
		Default: {keys[0][1]}
		KeyVer: 4009
		KeyTime: *{len(keys)} {{
			a: {times}
		}}
		KeyValueFloat: *{len(keys)} {{
			a: {values}
		}}
		KeyAttrFlags: *1 {{
			a: 260
		}}
		KeyAttrDataFloat: *4 {{
			a: 0,0,0,0
		}}
		KeyAttrRefCount: *1 {{
			a: {len(keys)}
		}}
	}}''')
        connections += [
            f'	C: "OO",{layer},{stack}',
            f'	C: "OO",{node},{layer}',
            f'	C: "OP",{node},2000, "Lcl Translation"',
            f'	C: "OP",{curve},{node}, "d|X"',
        ]
    body = "\n".join(objects)
    conns = "\n".join(connections)
    return f'''; FBX 7.3.0 project file
; Written by tests/data/make/fbx.py for futurist's tests
; ----------------------------------------------------

FBXHeaderExtension:  {{
	FBXHeaderVersion: 1003
	FBXVersion: 7300
	Creator: "futurist tests/data/make/fbx.py"
}}
GlobalSettings:  {{
	Version: 1000
	Properties70:  {{
		P: "UpAxis", "int", "Integer", "",2
		P: "UpAxisSign", "int", "Integer", "",1
		P: "FrontAxis", "int", "Integer", "",1
		P: "FrontAxisSign", "int", "Integer", "",-1
		P: "CoordAxis", "int", "Integer", "",0
		P: "CoordAxisSign", "int", "Integer", "",1
		P: "UnitScaleFactor", "double", "Number", "",1
		P: "TimeMode", "enum", "", "",11
	}}
}}

Objects:  {{
{body}
}}

Connections:  {{
{conns}
}}
'''


if __name__ == "__main__":
    which = sys.argv[1:] or ["cesium", "morph", "box", "ascii"]
    for w in which:
        {"cesium": cesium_man, "morph": morph_cube, "box": box_takes, "ascii": ascii_box}[w]()
