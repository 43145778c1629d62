"""Inside headless Blender (blender_test.py --mode live): the add-on against a running `imucap demo`.

Blender's event loop does not run in background mode, so bpy.app.timers never fire here: the check calls the
add-on's timer function (imucap_blender.tick) itself, as the timer does, between short sleeps.
"""

import os
import struct
import sys
import time

import bpy

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import blender_common as common  # noqa: E402

args = common.arguments([("--port", int)])
addon = common.install(args.zip)
scene = bpy.context.scene
scene.imucap_host = "127.0.0.1"
scene.imucap_port = args.port
began = time.monotonic()


def step():
    """One timer step; the applied snapshot when it was a new one, else None."""
    link = addon.current_link()
    before = link.applied_count
    addon.tick()
    time.sleep(1.0 / 120.0)
    return link.applied if link.applied_count != before else None


def run_until(what, condition, timeout_s):
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        link = addon.current_link()
        if link is None:
            common.check(what, False, "the link ended: %s" % addon.status())
            return None
        applied = step()
        if applied is not None and condition(applied):
            return applied
    common.check(what, False, "not within %d s; %s" % (timeout_s, addon.status()))
    return None


result = bpy.ops.imucap.connect()
common.check("connects to imucap demo", result == {"FINISHED"} and addon.current_link() is not None, addon.status())
if addon.current_link() is None:
    common.finish()
first = run_until("the first snapshot is applied", lambda s: True, 30)
link = addon.current_link()
armature = bpy.data.objects.get("imucap")
names = [node["name"] for node in link.description()["nodes"]]
common.check("an armature with the 47 nodes' bones is created",
             armature is not None and armature.type == "ARMATURE" and len(armature.data.bones) == 47,
             "%d bones" % (len(armature.data.bones) if armature else 0))

# The demo calibrates itself (gyro, magnetometer, T-pose): wait for the T-pose step to be done and aligned.
calibrated = run_until("the demo's calibration finishes (T-pose step done, aligned)",
                       lambda s: s.calibration["step"] == "tpose" and s.calibration["phase"] == "done"
                       and s.calibration["aligned"], 150)
if calibrated is not None:
    common.check("calibrated", True, "after %.1f s, session time %.1f s" % (time.monotonic() - began,
                                                                           calibrated.t_s))

# Bones against snapshots: for 60 snapshots in a row, every segment's rotation read back from Blender's evaluated
# pose equals the snapshot's q_world_segment.
worst = (0.0, "")
worst_head = 0.0
compared = 0
while compared < 60 and addon.current_link() is not None:
    applied = step()
    if applied is None:
        continue
    bpy.context.view_layer.update()
    nodes, quats, joints, _ = common.snapshot_segments(applied.raw)
    for i in range(nodes):
        pb = armature.pose.bones[names[i]]
        a = common.angle_deg(tuple(common.world_rotation(pb)), quats[i])
        if a > worst[0]:
            worst = (a, pb.name)
        worst_head = max(worst_head, (pb.head - common.Vector(joints[i])).length)
    compared += 1
common.check("60 snapshots compared", compared == 60, "%d" % compared)
common.check("every bone's rotation matches the snapshot within 0.5 deg", worst[0] < 0.5,
             "largest %.4f deg (%s)" % worst)
common.check("every bone's head is at the snapshot's joint within 1 mm", worst_head < 1e-3,
             "largest %.3f mm" % (worst_head * 1e3))

# Record to keyframes for 2 s of session time at 30 fps, from frame 10.
scene.render.fps, scene.render.fps_base = 30, 1.0
scene.frame_set(10)
bpy.ops.imucap.record_start()
log = []
start_t = None
while addon.current_link() is not None:
    applied = step()
    if applied is None:
        continue
    log.append(applied.raw)
    start_t = applied.t_s if start_t is None else start_t
    if applied.t_s - start_t >= 2.0:
        break
result = bpy.ops.imucap.record_stop()
action = armature.animation_data.action if armature.animation_data else None
common.check("stopping the recording writes an action", result == {"FINISHED"} and action is not None)
if action is not None:
    common.check("every bone has rotation curves and the pelvis location curves", len(action.fcurves) == 47 * 4 + 3,
                 "%d curves" % len(action.fcurves))
    keyed = sorted({int(round(k.co[0])) for fc in action.fcurves for k in fc.keyframe_points})
    want = common.Track([(struct.unpack_from("<d", raw, 24)[0], None, None) for raw in log]).key_count(30)
    common.check("one keyframe per scene frame at 30 fps over the 2 s", keyed == list(range(10, 10 + want))
                 and want >= 60, "frames %d..%d (%d), want %d" % (keyed[0], keyed[-1], len(keyed), want))
    # Each key shows the snapshots resampled at its frame's session time.
    rows = []
    for raw in log:
        nodes, quats, joints, t_s = common.snapshot_segments(raw)
        rows.append((t_s, quats, struct.unpack_from("<3f", raw, 32)))
    track = common.Track(rows)
    worst_key, worst_root = common.compare_keys(armature, names, track, 30, 10, keyed)
    common.check("the keyframes hold the snapshots resampled at their frames within 0.5 deg", worst_key[0] < 0.5,
                 "largest %.4f deg (%s, frame %d) over %d frames" % (worst_key + (len(keyed),)))
    common.check("the keyed pelvis follows the snapshots' root within 1 mm", worst_root < 1e-3,
                 "largest %.3f mm" % (worst_root * 1e3))
    armature.animation_data.action = None

# The picture for docs/blender.md: the newest pose, rendered.
while step() is None:
    pass
bpy.context.view_layer.update()
picture = os.path.join(args.out, "blender_live.png")
common.render(picture, armature, __import__("imucap_blender.figure", fromlist=["figure"]))
common.check("the live pose renders", os.path.exists(picture) and os.path.getsize(picture) > 10000, picture)

bpy.ops.imucap.disconnect()
common.check("disconnects", addon.current_link() is None and not link._thread.is_alive())
print("live check took %.1f s" % (time.monotonic() - began))
common.finish()
