"""Shared by the checks that run inside headless Blender: arguments, installing the add-on from its zip, and reading
a bone's world rotation back in imucap's frame, written here apart from the add-on's own conversion."""

import argparse
import math
import struct
import sys
import time

import bpy
from mathutils import Quaternion, Vector

# The rest pose's turn from the T-pose body frame onto the armature's axes (docs/blender.md): -90 deg about Z.
BODY_TO_ARMATURE = Quaternion((0.0, 0.0, 1.0), -math.pi / 2)

failures = []
_began = time.monotonic()


def check(name, ok, detail=""):
    print("%s %s%s [%.1f s]" % ("ok  " if ok else "FAIL", name, (": " + detail) if detail else "",
                                time.monotonic() - _began), flush=True)
    if not ok:
        failures.append(name)


def finish():
    if failures:
        print("%d check(s) failed: %s" % (len(failures), ", ".join(failures)), flush=True)
        sys.exit(1)
    print("all checks passed", flush=True)


def arguments(extra):
    argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
    parser = argparse.ArgumentParser()
    parser.add_argument("--zip", required=True)
    parser.add_argument("--out", required=True)
    for name, kind in extra:
        parser.add_argument(name, type=kind, required=True)
    return parser.parse_args(argv)


def install(zip_path):
    """Installs and enables the add-on from the zip as a user would (Edit > Preferences > Add-ons > Install), in an
    empty scene (the factory start-up's cube, camera and light removed)."""
    for obj in list(bpy.data.objects):
        bpy.data.objects.remove(obj)
    bpy.ops.preferences.addon_install(filepath=zip_path, overwrite=True)
    bpy.ops.preferences.addon_enable(module="imucap_blender")
    import imucap_blender
    check("the add-on installs from the zip and is enabled",
          "imucap_blender" in bpy.context.preferences.addons and hasattr(bpy.ops.imucap, "connect"))
    return imucap_blender


def world_rotation(pose_bone):
    """The segment's q_world_segment as Blender shows it: the posed bone's axes (armature space, which the add-on
    takes as imucap's world) times the inverse of its rest axes in the body frame."""
    posed = pose_bone.matrix.to_quaternion()
    rest = pose_bone.bone.matrix_local.to_quaternion()
    return posed @ rest.inverted() @ BODY_TO_ARMATURE


def angle_deg(a, b):
    dot = abs(a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3])
    return 2.0 * math.degrees(math.acos(min(1.0, dot / math.sqrt(sum(x * x for x in a) * sum(x * x for x in b)))))


def snapshot_segments(raw):
    """(node count, [q_world_segment], [joint], t_s) straight from a snapshot's bytes (docs/viewer.md)."""
    nodes = struct.unpack_from("<H", raw, 6)[0]
    t_s = struct.unpack_from("<d", raw, 24)[0]
    quats = [struct.unpack_from("<4f", raw, 920 + 44 * i) for i in range(nodes)]
    joints = [struct.unpack_from("<3f", raw, 920 + 44 * i + 16) for i in range(nodes)]
    return nodes, quats, joints, t_s


def render(path, armature, figure_module, width=720, height=720):
    """A Cycles (CPU) picture of the armature's figure, the camera in front of the pelvis."""
    scene = bpy.context.scene
    figure_module.add_figure(bpy.context, armature)
    bpy.context.view_layer.update()
    pelvis = armature.pose.bones["pelvis"]
    head = armature.matrix_world @ pelvis.head
    facing = (armature.matrix_world.to_quaternion() @ world_rotation(pelvis)) @ Vector(
        (1.0, 0.0, 0.0))
    facing.z = 0.0
    facing.normalize()
    camera_data = bpy.data.cameras.new("camera")
    camera_data.lens = 50
    camera = bpy.data.objects.new("camera", camera_data)
    scene.collection.objects.link(camera)
    side = facing.cross(Vector((0.0, 0.0, 1.0)))
    camera.location = head + facing * 3.6 + side * 1.4 + Vector((0.0, 0.0, 0.35))
    direction = head + Vector((0.0, 0.0, 0.1)) - camera.location
    camera.rotation_mode = "QUATERNION"
    camera.rotation_quaternion = direction.to_track_quat("-Z", "Y")
    scene.camera = camera
    light_data = bpy.data.lights.new("sun", "SUN")
    light_data.energy = 4.0
    light = bpy.data.objects.new("sun", light_data)
    light.rotation_euler = (0.6, 0.2, 0.8)
    scene.collection.objects.link(light)
    bpy.ops.mesh.primitive_plane_add(size=6.0, location=(head.x, head.y, 0.0))
    world = bpy.data.worlds.new("world")
    world.use_nodes = True
    world.node_tree.nodes["Background"].inputs[0].default_value = (0.05, 0.06, 0.08, 1.0)
    world.node_tree.nodes["Background"].inputs[1].default_value = 1.0
    scene.world = world
    scene.render.engine = "CYCLES"
    scene.cycles.device = "CPU"
    scene.render.threads_mode, scene.render.threads = "FIXED", 2  # ctest gives the live test two slots
    scene.cycles.samples = 24
    scene.cycles.use_denoising = False  # Debian's Blender has no OpenImageDenoise
    scene.render.resolution_x, scene.render.resolution_y = width, height
    scene.render.resolution_percentage = 100
    scene.render.image_settings.file_format = "PNG"
    scene.render.filepath = path
    bpy.ops.render.render(write_still=True)


class Track:
    """Solved frames [(t, [q_world_segment], root)] in time order, sampled at any time by slerp and lerp between the
    two frames around it (what the add-on's keys at the scene's frame rate must show)."""

    def __init__(self, rows):
        self.rows = rows

    def at(self, t):
        rows = self.rows
        lo, hi = 0, len(rows) - 1
        while hi - lo > 1:
            mid = (lo + hi) // 2
            if rows[mid][0] <= t:
                lo = mid
            else:
                hi = mid
        a, b = rows[lo], rows[hi]
        if t <= a[0] or hi == lo:
            return a[1], a[2]
        if t >= b[0]:
            return b[1], b[2]
        u = (t - a[0]) / (b[0] - a[0])
        quats = []
        for qa, qb in zip(a[1], b[1]):
            if sum(x * y for x, y in zip(qa, qb)) < 0:
                qb = tuple(-x for x in qb)
            quats.append(tuple(Quaternion(qa).slerp(Quaternion(qb), u)))
        return quats, tuple(x + (y - x) * u for x, y in zip(a[2], b[2]))

    def key_count(self, fps):
        return int(math.floor((self.rows[-1][0] - self.rows[0][0]) * fps + 1e-6)) + 1


def compare_keys(armature, names, track, fps, first_frame, keyed):
    """(largest angle, its segment, its frame; largest root distance) of the keyed frames against the track."""
    scene = bpy.context.scene
    by_name = {pb.name: pb for pb in armature.pose.bones}
    worst, worst_root = (0.0, "", 0), 0.0
    for f in keyed:
        scene.frame_set(f)
        quats, root = track.at(track.rows[0][0] + (f - first_frame) / fps)
        for i, name in enumerate(names):
            a = angle_deg(tuple(world_rotation(by_name[name])), quats[i])
            if a > worst[0]:
                worst = (a, name, f)
        worst_root = max(worst_root, (by_name[names[0]].head - Vector(root)).length)
    return worst, worst_root
