"""Exports CesiumMan's skeleton and walk as BVH with Blender (tests/data/CesiumMan/CesiumMan.bvh).

Run from the repository root with Blender as a Python module (bpy 5.0.1):

    python3 -m venv /tmp/bpy && /tmp/bpy/bin/pip install bpy==5.0.1
    /tmp/bpy/bin/python tests/data/make/bvh.py

Blender's glTF importer turns glTF's +Y up into its own +Z up, and its BVH exporter writes bones in
armature space; the armature's rotation is turned back (-90 degrees about X) and applied to its
bones, so the BVH is +Y up in glTF's metres, as BVH files are. The export covers the action's own
frame range at the scene's frame rate, keys as Blender samples them at each frame, rotations as
Zrotation Xrotation Yrotation (an order that is not the identity's, so the reader's channel order is
tested on real data).
"""

import math
import os
import sys

import bpy
import addon_utils  # noqa: E402 (importable once bpy is)

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", "..", ".."))
SOURCE = os.path.join(ROOT, "tests", "data", "CesiumMan", "CesiumMan.glb")
TARGET = os.path.join(ROOT, "tests", "data", "CesiumMan", "CesiumMan.bvh")


def main():
    addon_utils.enable("io_anim_bvh")
    bpy.ops.wm.read_factory_settings(use_empty=True)
    bpy.ops.import_scene.gltf(filepath=SOURCE)
    armatures = [o for o in bpy.context.scene.objects if o.type == "ARMATURE"]
    if len(armatures) != 1:
        sys.exit(f"expected one armature in {SOURCE}, found {len(armatures)}")
    arm = armatures[0]
    for o in bpy.context.scene.objects:
        o.select_set(False)
    # Bake every parent's transform into the armature, then turn Blender's +Z up back into +Y up.
    arm.select_set(True)
    bpy.context.view_layer.objects.active = arm
    bpy.ops.object.parent_clear(type="CLEAR_KEEP_TRANSFORM")
    bpy.ops.object.transform_apply(location=True, rotation=True, scale=True)
    arm.rotation_mode = "XYZ"
    arm.rotation_euler = (-math.pi / 2, 0.0, 0.0)
    bpy.ops.object.transform_apply(location=False, rotation=True, scale=False)
    action = arm.animation_data.action
    start, end = (int(round(f)) for f in action.frame_range)
    bpy.ops.export_anim.bvh(
        filepath=TARGET,
        frame_start=start,
        frame_end=end,
        rotate_mode="ZXY",
        root_transform_only=False,
    )
    fps = bpy.context.scene.render.fps / bpy.context.scene.render.fps_base
    print(f"wrote {TARGET}: frames {start}..{end} at {fps} fps")


main()
