# Imports a glTF file that `imucap export --gltf` wrote into Blender (headless) and reports what Blender made of it.
#
#   blender -b --factory-startup --python-exit-code 1 --python gltf_blender_import.py -- FILE.glb OUT.json FPS F1,F2,..
#
# The scene's frame rate is set to FPS first, so that Blender's importer puts glTF frame k (t = k / FPS) on
# Blender frame k. OUT.json holds: the armatures, every bone (name, parent, the imucap_driven extra), the action's
# frame range and keyframe count, and at each frame F the world rotation of every bone relative to its rest
# (quaternion w, x, y, z) and the Hips' head, both turned back into glTF axes (Y up): the importer turns glTF's
# Y-up into Blender's Z-up and gives bones axes of its own, and neither changes these.
import json
import sys

import bpy
from mathutils import Matrix, Quaternion

argv = sys.argv[sys.argv.index("--") + 1:]
path, out, fps, frames = argv[0], argv[1], int(argv[2]), [int(f) for f in argv[3].split(",")]

for obj in list(bpy.data.objects):
    bpy.data.objects.remove(obj, do_unlink=True)
scene = bpy.context.scene
scene.render.fps = fps
scene.render.fps_base = 1.0
bpy.ops.import_scene.gltf(filepath=path)

armatures = [o for o in bpy.data.objects if o.type == "ARMATURE"]
report = {"armatures": len(armatures), "bones": [], "frames": {}}
if armatures:
    arm = armatures[0]
    for bone in arm.data.bones:
        pose_bone = arm.pose.bones[bone.name]
        driven = pose_bone.get("imucap_driven")
        if driven is None:
            driven = bone.get("imucap_driven")
        report["bones"].append({"name": bone.name, "parent": bone.parent.name if bone.parent else None,
                                "driven": None if driven is None else bool(driven)})
    action = arm.animation_data.action if arm.animation_data else None
    if action is None and arm.animation_data:
        for track in arm.animation_data.nla_tracks:
            for strip in track.strips:
                action = action or strip.action
        arm.animation_data.action = action
    if action is not None:
        report["action"] = action.name
        report["frame_range"] = [action.frame_range[0], action.frame_range[1]]
        report["keyframes"] = max(len(c.keyframe_points) for c in action.fcurves)
    # glTF axes -> Blender axes: +90 deg about X (glTF +Y up is Blender +Z, glTF +Z is Blender -Y).
    a = Quaternion((1.0, 0.0, 0.0), 1.5707963267948966)
    a_inv = a.inverted()
    rest = {b.name: (arm.matrix_world @ b.matrix_local).to_quaternion() for b in arm.data.bones}
    for f in frames:
        scene.frame_set(f)
        rotations = {}
        for pose_bone in arm.pose.bones:
            world = (arm.matrix_world @ pose_bone.matrix).to_quaternion()
            q = a_inv @ (world @ rest[pose_bone.name].inverted()) @ a
            rotations[pose_bone.name] = [q.w, q.x, q.y, q.z]
        head = a_inv @ (arm.matrix_world @ arm.pose.bones["Hips"].head)
        report["frames"][str(f)] = {"rotations": rotations, "hips_head": [head.x, head.y, head.z]}

with open(out, "w") as f:
    json.dump(report, f)
