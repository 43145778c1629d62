"""The server's messages (docs/viewer.md, "WebSocket messages"): the snapshot (binary, version 1) and the JSON
description. Only the fields the add-on uses are decoded; offsets as in apps/imucap/web/snapshot_codec.hpp."""

import json
import struct

MAGIC = 0x4E534D49  # "IMSN"
VERSION = 1
HEADER_BYTES = 920
SEGMENT_BYTES = 44

CALIBRATION_STEPS = ("gyro", "mag", "tpose", "npose")
CALIBRATION_PHASES = ("idle", "running", "done", "failed")

SEGMENT_PRESENT, SEGMENT_DRIVEN, SEGMENT_ALIGNED = 1, 2, 4


class ProtocolError(Exception):
    pass


def _text(raw):
    return raw.split(b"\0", 1)[0].decode("utf-8", "replace")


class Snapshot:
    """One decoded snapshot: frame_index, t_s, root (x, y, z world ENU, m), per segment q_world_segment
    (w, x, y, z), joint and flags, the calibration and recording blocks."""

    __slots__ = ("raw", "node_count", "frame_index", "t_s", "root", "quats", "joints", "flags", "calibration",
                 "recording")

    def __init__(self, data):
        if len(data) < HEADER_BYTES:
            raise ProtocolError("a snapshot of %d bytes (at least %d)" % (len(data), HEADER_BYTES))
        magic, version, nodes, objects = struct.unpack_from("<IHHH", data, 0)
        if magic != MAGIC or version != VERSION:
            raise ProtocolError("not a version-1 snapshot (magic 0x%08X, version %d)" % (magic, version))
        if len(data) != HEADER_BYTES + SEGMENT_BYTES * nodes + 36 * objects:
            raise ProtocolError("a snapshot of %d bytes for %d nodes and %d objects" % (len(data), nodes, objects))
        self.raw = bytes(data)
        self.node_count = nodes
        self.frame_index, self.t_s = struct.unpack_from("<dd", data, 16)
        self.root = struct.unpack_from("<3f", data, 32)
        step, phase, aligned = struct.unpack_from("<BBB", data, 136)
        progress = struct.unpack_from("<f", data, 140)[0]
        self.calibration = {
            "step": CALIBRATION_STEPS[step] if step < 4 else str(step),
            "phase": CALIBRATION_PHASES[phase] if phase < 4 else str(phase),
            "aligned": bool(aligned), "progress": progress, "message": _text(data[144:304])}
        active = data[304]
        frames = struct.unpack_from("<d", data, 312)[0]
        self.recording = {"active": bool(active), "frames": int(frames), "path": _text(data[328:584])}
        self.quats, self.joints, self.flags = [], [], []
        for i in range(nodes):
            base = HEADER_BYTES + SEGMENT_BYTES * i
            self.quats.append(struct.unpack_from("<4f", data, base))
            self.joints.append(struct.unpack_from("<3f", data, base + 16))
            self.flags.append(struct.unpack_from("<H", data, base + 40)[0])


def parse_text(text):
    """A text message as a dict (description, reply); ProtocolError when it is not a JSON object."""
    try:
        message = json.loads(text)
    except ValueError as e:
        raise ProtocolError("a text message that is not JSON: %s" % e) from None
    if not isinstance(message, dict):
        raise ProtocolError("a text message that is not a JSON object")
    return message


def skeleton_from_description(description):
    """[(name, parent index, joint_offset_m, bone_m)] in node order, from the description's nodes."""
    nodes = description.get("nodes")
    if not isinstance(nodes, list) or not nodes:
        raise ProtocolError("the description has no nodes")
    out = []
    for i, node in enumerate(nodes):
        if node.get("index") != i:
            raise ProtocolError("the description's node %d says index %r" % (i, node.get("index")))
        parent = int(node.get("parent", -1))
        if parent >= i:
            raise ProtocolError("node %d (%s) has parent %d (parents come first)" % (i, node.get("name"), parent))
        out.append((str(node["name"]), parent, tuple(float(v) for v in node["joint_offset_m"]),
                    tuple(float(v) for v in node.get("bone_m", (0.0, 0.0, 0.0)))))
    return out
