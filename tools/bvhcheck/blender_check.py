"""Imports a BVH file with Blender's own importer (headless) and checks the result; optionally renders one frame.

Run by scripts/check_bvh:
    blender -b --factory-startup --python-exit-code 1 --python blender_check.py -- FILE.bvh [--render OUT.png]
        [--frame N]

Checks: the importer finishes without an error or a warning, the armature has one bone per BVH joint, the scene's
frame range holds every frame, and the posed body stands upright (head above hips above feet). With --partial (a
skeleton with parts left out, e.g. legs), the upright check uses the bones that are there: the head, else the
shoulders, above the hips, and the hips above the feet when there are feet. With --render, every
bone becomes a capsule (the head a sphere) at the chosen frame and the workbench engine renders the body from the
front, three quarters to its left, to a PNG.
"""

import builtins
import math
import re
import sys

import bpy
from mathutils import Vector


def arguments():
    argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
    out = {"file": None, "render": None, "frame": None, "partial": False}
    i = 0
    while i < len(argv):
        if argv[i] == "--partial":
            out["partial"] = True
            i += 1
        elif argv[i] == "--render":
            out["render"] = argv[i + 1]
            i += 2
        elif argv[i] == "--frame":
            out["frame"] = int(argv[i + 1])
            i += 2
        else:
            out["file"] = argv[i]
            i += 1
    if not out["file"]:
        print("blender_check: usage: -- FILE.bvh [--render OUT.png] [--frame N]", file=sys.stderr)
        sys.exit(2)
    return out


def fail(message):
    print(f"blender_check: FAIL: {message}", file=sys.stderr)
    sys.exit(1)


def import_bvh(path):
    # Debian's Blender 3.4 runs Python 3.11, which refuses the importer's open(..., 'rU'): drop the 'U'.
    real_open = builtins.open

    def open_without_u(file, mode="r", *args, **kwargs):
        if isinstance(mode, str) and "U" in mode:
            mode = mode.replace("U", "")
        return real_open(file, mode, *args, **kwargs)

    builtins.open = open_without_u
    try:
        result = bpy.ops.import_anim.bvh(filepath=path, update_scene_fps=True, update_scene_duration=True)
    finally:
        builtins.open = real_open
    return result


def main():
    args = arguments()
    path = args["file"]
    with open(path, encoding="utf-8") as f:
        text = f.read()
    joints = len(re.findall(r"^\s*(ROOT|JOINT)\s", text, re.M))
    frames = int(re.search(r"^Frames:\s*(\d+)", text, re.M).group(1))

    for obj in list(bpy.data.objects):
        bpy.data.objects.remove(obj, do_unlink=True)
    result = import_bvh(path)
    if "FINISHED" not in result:
        fail(f"the importer returned {result}")
    arm = next((o for o in bpy.context.scene.objects if o.type == "ARMATURE"), None)
    if arm is None:
        fail("no armature after the import")
    bones = len(arm.data.bones)
    if bones != joints:
        fail(f"{bones} bones, the file has {joints} joints")
    scene = bpy.context.scene
    span = scene.frame_end - scene.frame_start + 1
    if span < frames:
        fail(f"the scene holds frames {scene.frame_start}..{scene.frame_end}, the file has {frames}")

    def world(name, tail=False):
        pb = arm.pose.bones.get(name)
        if pb is None:
            fail(f"no bone {name}")
        return arm.matrix_world @ (pb.tail if tail else pb.head)

    absent = [n for n in ("Head", "LeftFoot", "RightFoot", "LeftArm", "RightArm") if arm.pose.bones.get(n) is None]
    if absent and not args["partial"]:
        fail(f"no bone {absent[0]} (a skeleton with parts left out needs --partial)")
    for frame in (scene.frame_start, (scene.frame_start + scene.frame_end) // 2, scene.frame_end):
        scene.frame_set(frame)
        if not absent:
            hips, head = world("Hips"), world("Head", tail=True)
            feet = min(world("LeftFoot").z, world("RightFoot").z)
            stature = head.z - feet
            if not (head.z - hips.z > 0.25 * stature and hips.z - feet > 0.3 * stature):
                fail(f"frame {frame}: not upright (head {head.z:.2f}, hips {hips.z:.2f}, feet {feet:.2f})")
        else:
            partial_upright(arm, frame, world)

    shape = "upright" if not absent else "upright where present (no " + ", ".join(absent) + ")"
    print(f"Blender {bpy.app.version_string}: imported {path}: {bones} bones, frames "
          f"{scene.frame_start}..{scene.frame_end} at {scene.render.fps / scene.render.fps_base:.3f} fps, {shape}")
    if args["render"]:
        render(arm, args["render"], args["frame"] if args["frame"] is not None else scene.frame_start)


def partial_upright(arm, frame, world):
    """A skeleton with parts left out stands upright on what it has: the head (else the higher shoulder) well above
    the hips, at least half its rest height above them, and the hips above the feet when it has feet."""
    bones = arm.pose.bones
    mw = arm.matrix_world

    def rest_z(name, tail=False):
        bone = arm.data.bones[name]
        return (mw @ (bone.tail_local if tail else bone.head_local)).z

    top_names = ["Head"] if bones.get("Head") is not None else [n for n in ("LeftArm", "RightArm") if bones.get(n)]
    hips = world("Hips")
    if top_names:
        top = max(world(n, tail=(n == "Head")).z for n in top_names)
        rest = max(rest_z(n, tail=(n == "Head")) for n in top_names) - rest_z("Hips")
        if not top - hips.z > 0.5 * rest:
            fail(f"frame {frame}: not upright ({'/'.join(top_names)} {top:.2f}, hips {hips.z:.2f}, rest height "
                 f"{rest:.2f} above the hips)")
    feet = [world(n).z for n in ("LeftFoot", "RightFoot") if bones.get(n) is not None]
    if feet:
        rest_leg = rest_z("Hips") - min(rest_z(n) for n in ("LeftFoot", "RightFoot") if bones.get(n) is not None)
        if not hips.z - min(feet) > 0.5 * rest_leg:
            fail(f"frame {frame}: the hips ({hips.z:.2f}) are not well above the feet ({min(feet):.2f})")


def capsule(a, b, radius, color):
    direction = b - a
    length = direction.length
    if length < 1e-6:
        return
    bpy.ops.mesh.primitive_cylinder_add(radius=radius, depth=length, location=(a + b) / 2, vertices=16)
    cyl = bpy.context.active_object
    cyl.rotation_mode = "QUATERNION"
    cyl.rotation_quaternion = direction.to_track_quat("Z", "Y")
    cyl.color = color
    for end in (a, b):
        bpy.ops.mesh.primitive_uv_sphere_add(radius=radius, location=end, segments=16, ring_count=8)
        bpy.context.active_object.color = color


def render(arm, out_path, frame):
    scene = bpy.context.scene
    scene.frame_set(frame)
    mw = arm.matrix_world
    points = []
    scale = max(arm.dimensions) if max(arm.dimensions) > 0 else 1.0
    for pb in arm.pose.bones:
        a, b = mw @ pb.head, mw @ pb.tail
        points += [a, b]
        name = pb.name
        finger = "Hand" in name and any(f in name for f in ("Thumb", "Index", "Middle", "Ring", "Pinky"))
        side = (0.85, 0.35, 0.3, 1) if name.startswith("Left") else (0.3, 0.5, 0.9, 1) if name.startswith("Right") \
            else (0.85, 0.85, 0.8, 1)
        radius = scale * (0.006 if finger else 0.022)
        if name == "Head":
            bpy.ops.mesh.primitive_uv_sphere_add(radius=scale * 0.055, location=(a + b) / 2 + (b - a) * 0.1)
            bpy.context.active_object.color = side
        capsule(a, b, radius, side)
    lo = Vector((min(p.x for p in points), min(p.y for p in points), min(p.z for p in points)))
    hi = Vector((max(p.x for p in points), max(p.y for p in points), max(p.z for p in points)))
    centre = (lo + hi) / 2
    height = hi.z - lo.z
    # The body's forward direction: its left (LeftArm - RightArm) crossed with up.
    pair = ("LeftArm", "RightArm") if arm.pose.bones.get("LeftArm") and arm.pose.bones.get("RightArm") else \
        ("LeftUpLeg", "RightUpLeg")
    left = (mw @ arm.pose.bones[pair[0]].head) - (mw @ arm.pose.bones[pair[1]].head)
    forward = left.cross(Vector((0, 0, 1)))
    forward.z = 0
    forward.normalize()
    left_dir = Vector((left.x, left.y, 0)).normalized()
    view = (forward * math.cos(math.radians(30)) + left_dir * math.sin(math.radians(30))).normalized()
    distance = height * 2.2
    cam_data = bpy.data.cameras.new("check_camera")
    cam_data.lens = 50
    cam = bpy.data.objects.new("check_camera", cam_data)
    scene.collection.objects.link(cam)
    cam.location = centre + view * distance + Vector((0, 0, height * 0.1))
    cam.rotation_mode = "QUATERNION"
    cam.rotation_quaternion = (centre - cam.location).to_track_quat("-Z", "Y")
    scene.camera = cam
    # A floor at the lowest point.
    bpy.ops.mesh.primitive_plane_add(size=height * 3, location=(centre.x, centre.y, lo.z - scale * 0.01))
    bpy.context.active_object.color = (0.55, 0.55, 0.5, 1)
    scene.render.engine = "BLENDER_WORKBENCH"
    scene.display.shading.color_type = "OBJECT"
    scene.display.shading.light = "STUDIO"
    scene.display.shading.show_shadows = True
    scene.render.resolution_x = 720
    scene.render.resolution_y = 900
    scene.render.resolution_percentage = 100
    scene.render.image_settings.file_format = "PNG"
    scene.render.filepath = out_path
    bpy.ops.render.render(write_still=True)
    print(f"rendered frame {frame} to {out_path}")


main()
