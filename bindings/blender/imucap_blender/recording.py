"""Import of an imucap recording: its re-solve through the C ABI (imucap_replay_*, bindings/python/imucap.py, the
solve `imucap replay` and `imucap export` run), sampled at the scene's frame rate and written as keyframes.

Key k (scene frame frame_start + k) shows the body at session time t_first + k / fps: each segment slerped and the
root lerped between the two solved frames around that time (as the BVH export resamples). An armature with the
node names is bound to; without one, one is built from the first frame (each joint's offset from its parent's joint
in the parent's segment frame, which is what the T-pose body frame holds at rest).
"""

import ctypes
import os
import struct

from mathutils import Quaternion, Vector

from . import rig

# imucap_segment: q_world_segment (4 f), q_world_sensor (4 f), joint_m (3 f), end_m (3 f), flags u16, health u8,
# channel i8: 60 bytes.
_SEGMENT = "4f16x3f3fHBb"
SEGMENT_HAS_END = 1 << 7


def _binding(library_path):
    if library_path:
        os.environ["IMUCAP_LIBRARY"] = library_path
    from . import imucap
    return imucap


def _segments(imucap, frame):
    count = imucap.NODE_COUNT
    layout = struct.Struct("<" + _SEGMENT * count)
    raw = ctypes.string_at(ctypes.addressof(frame) + imucap.Frame.segments.offset, layout.size)
    values = layout.unpack(raw)
    per = len(values) // count
    quats, joints, ends, flags = [], [], [], []
    for i in range(count):
        v = values[i * per:(i + 1) * per]
        quats.append(tuple(v[0:4]))
        joints.append(tuple(v[4:7]))
        ends.append(tuple(v[7:10]))
        flags.append(v[10])
    return quats, joints, ends, flags


def skeleton_from_frame(imucap, quats, joints, ends, flags):
    """[(name, parent, joint_offset_m, bone_m)] from one solved frame: offsets in the parent's segment frame; a bone
    runs to its free end (when the frame has one) or to its longest child's joint."""
    count = imucap.NODE_COUNT
    names = [imucap.node_name(i) for i in range(count)]
    parents = [imucap.node_parent(i) for i in range(count)]
    inverse = [Quaternion(q).normalized().inverted() for q in quats]
    offsets = []
    for i in range(count):
        p = parents[i]
        if p < 0:
            offsets.append(Vector(joints[i]))
        else:
            offsets.append(inverse[p] @ (Vector(joints[i]) - Vector(joints[p])))
    skeleton = []
    for i in range(count):
        children = [c for c in range(count) if parents[c] == i]
        if flags[i] & SEGMENT_HAS_END:
            bone = inverse[i] @ (Vector(ends[i]) - Vector(joints[i]))
        elif children:
            bone = max((offsets[c] for c in children), key=lambda v: v.length)
        else:
            bone = offsets[i].normalized() * 0.05
        skeleton.append((names[i], parents[i], tuple(offsets[i]), tuple(bone)))
    return skeleton


def import_recording(context, path, armature_name=rig.DEFAULT_NAME, library_path=""):
    """Keyframes of the recording's re-solve on the armature; returns (armature object, keys, solved frames,
    damage text or "")."""
    imucap = _binding(library_path)
    scene = context.scene
    fps = scene.render.fps / scene.render.fps_base
    start = scene.frame_start
    damage = ""
    keys = []  # (k, quats, root)
    solved = 0
    r = None
    with imucap.Replay(path) as replay:
        resampler = rig.Resampler(fps)
        try:
            for frame in replay:
                solved += 1
                quats, joints, ends, flags = _segments(imucap, frame)
                if r is None:
                    skeleton = skeleton_from_frame(imucap, quats, joints, ends, flags)
                    obj = context.scene.objects.get(armature_name)
                    if not rig.binds(obj, skeleton):
                        obj = rig.build_armature(context, skeleton, armature_name)
                    r = rig.Rig(obj, skeleton)
                keys += resampler.feed(frame.time_us * 1e-6, quats, frame.root_m.tuple())
        except imucap.ImucapError as e:
            if e.code != imucap.ERROR_CORRUPT:
                raise
            damage = e.detail or str(e)
    if r is None:
        raise ValueError("'%s' holds no frame to import" % path)
    frames = rig.keyframes(r, keys, start)
    name = os.path.splitext(os.path.basename(path))[0]
    rig.write_action(r.obj, name, frames, r)
    if frames:
        scene.frame_end = max(scene.frame_end, frames[-1][0])
    return r.obj, len(frames), solved, damage
