"""Run by Blender (`blender -b --factory-startup --python render_rig.py -- FILE IMAGE FRAME`): import a GLB
or FBX as a user would, render frame FRAME with Cycles on the CPU (no GPU or display needed), and print,
after "BONES", each bone's name and its head's pixel position in the image, for the labels drawn over it."""

import json
import math
import sys

import bpy
import numpy
from bpy_extras.object_utils import world_to_camera_view

numpy.bool = bool  # Debian's Blender 3.4 glTF importer on numpy 1.24
source, image, frame = sys.argv[sys.argv.index("--") + 1 :]
bpy.ops.wm.read_factory_settings(use_empty=True)
scene = bpy.context.scene
scene.render.fps = 20
if source.endswith(".glb"):
    bpy.ops.import_scene.gltf(filepath=source)
else:
    bpy.ops.import_scene.fbx(filepath=source, anim_offset=0.0)
(armature,) = [item for item in bpy.data.objects if item.type == "ARMATURE"]
scene.frame_set(int(frame))
pelvis = armature.matrix_world @ armature.pose.bones[1 if len(armature.pose.bones) > 24 else 0].head
bpy.ops.object.camera_add(
    location=(pelvis.x + 3.0, pelvis.y - 3.0, 1.4), rotation=(math.radians(82), 0, math.radians(45))
)
scene.camera = bpy.context.object
scene.collection.objects.link(bpy.data.objects.new("sun", bpy.data.lights.new("sun", "SUN")))
scene.world = bpy.data.worlds.new("world")
scene.world.color = (0.85, 0.85, 0.85)
scene.render.engine = "CYCLES"
scene.cycles.device, scene.cycles.samples, scene.cycles.use_denoising = "CPU", 16, False
scene.render.resolution_x, scene.render.resolution_y = 640, 480
scene.render.filepath = image
bpy.ops.render.render(write_still=True)
pixels = {}
for bone in armature.pose.bones:
    x, y, _ = world_to_camera_view(scene, scene.camera, armature.matrix_world @ bone.head)
    pixels[bone.name] = (x * 640, (1 - y) * 480)
print("BONES" + json.dumps(pixels))
