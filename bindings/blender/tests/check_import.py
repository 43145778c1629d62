"""Inside headless Blender (blender_test.py --mode import): a recording imported through the add-on (the C ABI's
re-solve) against the same recording's `imucap export --csv` (the command line's re-solve)."""

import csv
import os
import sys
import time

import bpy

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import blender_common as common  # noqa: E402

args = common.arguments([("--recording", str), ("--csv", str)])
began = time.monotonic()
addon = common.install(args.zip)
scene = bpy.context.scene
FPS = 30
scene.render.fps, scene.render.fps_base = FPS, 1.0
scene.frame_start = 1

rows = []
with open(args.csv, newline="") as f:
    reader = csv.reader(f)
    header = next(reader)
    column = {name: i for i, name in enumerate(header)}
    names = [h[:-3] for h in header if h.endswith("_qw")]
    for row in reader:
        rows.append((float(row[column["t_s"]]),
                     [tuple(float(row[column[n + s]]) for s in ("_qw", "_qx", "_qy", "_qz")) for n in names],
                     tuple(float(row[column[c]]) for c in ("root_x_m", "root_y_m", "root_z_m"))))
common.check("the CSV has 47 segments and frames", len(names) == 47 and len(rows) > 300,
             "%d segments, %d rows" % (len(names), len(rows)))

result = bpy.ops.imucap.import_recording(filepath=args.recording)
armature = bpy.data.objects.get("imucap")
common.check("the import finishes", result == {"FINISHED"} and armature is not None)
action = armature.animation_data.action
common.check("the import's action is named after the recording", action.name == "take", action.name)
common.check("every bone has rotation curves and the pelvis location curves", len(action.fcurves) == 47 * 4 + 3,
             "%d curves" % len(action.fcurves))
keyed = sorted({int(round(k.co[0])) for fc in action.fcurves for k in fc.keyframe_points})
track = common.Track(rows)
count = track.key_count(FPS)
common.check("one keyframe per scene frame at the scene's 30 fps", keyed == list(range(1, 1 + count)),
             "frames %d..%d (%d), the recording's %.3f s want %d" % (keyed[0], keyed[-1], len(keyed),
                                                                   rows[-1][0] - rows[0][0], count))
common.check("the scene's end covers the keys", scene.frame_end >= keyed[-1], "%d" % scene.frame_end)
worst, worst_root = common.compare_keys(armature, names, track, FPS, 1, keyed)
common.check("every keyframe's bone rotations match the re-solve within 0.5 deg", worst[0] < 0.5,
             "largest %.4f deg (%s, frame %d) over %d frames x 47 segments" % (worst + (len(keyed),)))
common.check("the pelvis follows the re-solve's root within 1 mm", worst_root < 1e-3,
             "largest %.3f mm" % (worst_root * 1e3))
# The fingers move in the recording (the idle motion's gesture showcase): the check above covered moving fingers.
finger = names.index("left_index_middle")
turn = max(common.angle_deg(rows[0][1][finger], r[1][finger]) for r in rows)
common.check("the recording's fingers move", turn > 5.0, "left index middle phalanx turns %.1f deg" % turn)

# A second import binds to the armature that is there (no second armature).
result = bpy.ops.imucap.import_recording(filepath=args.recording)
common.check("a second import binds to the existing armature",
             result == {"FINISHED"} and len([o for o in bpy.data.objects if o.type == "ARMATURE"]) == 1)
# From a script, an operator's error report comes back as RuntimeError with its text.
try:
    result = bpy.ops.imucap.import_recording(filepath=os.path.join(os.path.dirname(args.recording), "missing.imucap"))
    refusal = "finished: %r" % result
except RuntimeError as e:
    refusal = str(e)
common.check("a missing recording is refused, naming it", "missing.imucap" in refusal and "not found" in refusal,
             refusal.strip())
print("import check took %.1f s" % (time.monotonic() - began))
common.finish()
