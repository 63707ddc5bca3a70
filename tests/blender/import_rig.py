"""Run by Blender (`blender -b --factory-startup --python import_rig.py -- FILE`): import a GLB, FBX or
BVH and print, as one JSON line after "RIG", the armature's bones, their parents and their heads in the
world at frames 1 and 10 (of a 20 fps scene). Two shims for Debian's Blender 3.4 on Python 3.11 and
numpy 1.24: its BVH importer opens files in mode "rU", and its glTF importer uses `np.bool`."""

import builtins
import json
import sys

import bpy
import numpy

numpy.bool = bool
_open = builtins.open
builtins.open = lambda file, mode="r", *args, **kwargs: _open(file, mode.replace("U", ""), *args, **kwargs)

path = sys.argv[sys.argv.index("--") + 1]
bpy.ops.wm.read_factory_settings(use_empty=True)
bpy.context.scene.render.fps = 20  # the clips' rate: frame n is the clip's frame n (glTF and FBX alike)
if path.endswith(".glb"):
    bpy.ops.import_scene.gltf(filepath=path)
elif path.endswith(".fbx"):
    bpy.ops.import_scene.fbx(filepath=path, anim_offset=0.0)
else:
    bpy.ops.import_anim.bvh(filepath=path)
(armature,) = [item for item in bpy.data.objects if item.type == "ARMATURE"]
heads = {}
for frame in (1, 10):
    bpy.context.scene.frame_set(frame)
    heads[frame] = {bone.name: list(armature.matrix_world @ bone.head) for bone in armature.pose.bones}
bones = armature.data.bones
print("RIG" + json.dumps({"parents": {b.name: b.parent.name if b.parent else None for b in bones}, "heads": heads}))
