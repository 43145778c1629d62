"""The live link: a reader thread on the WebSocket (websocket.py) and the timer that applies the newest snapshot to
the armature on Blender's main thread (bpy.app.timers; Blender's data may only be touched there).

The reader keeps the newest snapshot only (a slow Blender skips snapshots, it never falls behind), the description
and the command replies. tick() is the timer's function: it builds or binds the armature once the description is
there, applies a new snapshot, and while recording resamples the snapshots to one pose per scene frame (written as
keyframes when the recording stops).
"""

import itertools
import json
import socket
import threading
import time

import bpy

from . import protocol, rig, websocket

TICK_S = 1.0 / 60.0


class Link:
    def __init__(self, host, port, armature_name=rig.DEFAULT_NAME):
        self.host, self.port = host, port
        self.armature_name = armature_name
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._ids = itertools.count(1)
        self._latest = None         # newest snapshot bytes, under _lock
        self._description = None    # under _lock
        self._replies = {}          # id -> reply, under _lock
        self.received = 0           # snapshots received (reader thread)
        self.error = ""             # why the link ended ("" while it runs or after a clean stop)
        self.connected = False
        self.skeleton = None
        self.rig = None
        self.applied = None         # the last applied protocol.Snapshot
        self.applied_count = 0
        self.recording = None       # while recording: {"start", "resampler", "keys": [(k, quats, root)]}
        self.ws = websocket.WebSocket(host, port)
        self.connected = True
        self.ws.settimeout(0.25)
        self._thread = threading.Thread(target=self._read, name="imucap-websocket", daemon=True)
        self._thread.start()

    # ---------------------------------------------------------------------------------------------- thread

    def _read(self):
        try:
            while not self._stop.is_set():
                try:
                    opcode, payload = self.ws.recv()
                except socket.timeout:
                    continue
                if opcode == websocket.OP_BINARY:
                    with self._lock:
                        self._latest = payload
                    self.received += 1
                    continue
                message = protocol.parse_text(payload)
                with self._lock:
                    if message.get("type") == "description":
                        self._description = message
                    elif message.get("type") == "reply":
                        self._replies[message.get("id")] = message
        except websocket.Closed as e:
            if not self._stop.is_set():
                self.error = "the server closed the connection (%d%s)" % (e.code, ": " + e.reason if e.reason else "")
        except (OSError, websocket.WebSocketError, protocol.ProtocolError, ValueError) as e:
            if not self._stop.is_set():
                self.error = str(e) or e.__class__.__name__
        finally:
            self.connected = False

    # ---------------------------------------------------------------------------------------------- main thread

    def close(self):
        self._stop.set()
        self.ws.close()
        self._thread.join(timeout=5.0)
        self.connected = False

    def send_command(self, command, **fields):
        """Sends a command (docs/viewer.md); returns its id. The reply comes with reply(id)."""
        ident = next(self._ids)
        message = {"command": command, "id": ident}
        message.update(fields)
        self.ws.send_text(json.dumps(message))
        return ident

    def reply(self, ident):
        with self._lock:
            return self._replies.pop(ident, None)

    def description(self):
        with self._lock:
            return self._description

    def take_latest(self):
        with self._lock:
            data, self._latest = self._latest, None
        return data

    def ensure_rig(self, context):
        """Builds (or binds to) the armature once the description has come; the Rig, or None before."""
        if self.rig is not None and self.rig.obj.name in bpy.data.objects:
            return self.rig
        description = self.description()
        if description is None:
            return None
        self.skeleton = protocol.skeleton_from_description(description)
        obj = bpy.data.objects.get(self.armature_name)
        if not rig.binds(obj, self.skeleton):
            obj = rig.build_armature(context, self.skeleton, self.armature_name)
        self.rig = rig.Rig(obj, self.skeleton)
        return self.rig

    def tick(self, context):
        """One timer step: True when a new snapshot was applied."""
        r = self.ensure_rig(context)
        if r is None:
            return False
        data = self.take_latest()
        if data is None:
            return False
        snapshot = protocol.Snapshot(data)
        if snapshot.node_count != len(r.names):
            raise protocol.ProtocolError("a snapshot of %d nodes for an armature of %d" % (snapshot.node_count,
                                                                                          len(r.names)))
        r.apply(snapshot.quats, snapshot.root)
        self.applied = snapshot
        self.applied_count += 1
        rec = self.recording
        if rec is not None:
            rec["keys"] += rec["resampler"].feed(snapshot.t_s, snapshot.quats, snapshot.root)
        return True

    def start_recording(self, scene):
        """Keys from the next snapshot on, the first at the current frame, one per scene frame (session time)."""
        fps = scene.render.fps / scene.render.fps_base
        self.recording = {"start": scene.frame_current, "resampler": rig.Resampler(fps), "keys": []}

    def stop_recording(self, scene):
        """Writes the collected poses as keyframes (a new action); returns (action, keyframe count)."""
        rec, self.recording = self.recording, None
        if rec is None or self.rig is None:
            return None, 0
        frames = rig.keyframes(self.rig, rec["keys"], rec["start"])
        action = rig.write_action(self.rig.obj, "imucap_live", frames, self.rig)
        if frames:
            scene.frame_end = max(scene.frame_end, frames[-1][0])
        return action, len(frames)


def wait_reply(link, ident, timeout_s=10.0):
    """The reply to command `ident` (for scripts; the panel shows replies as they come)."""
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        reply = link.reply(ident)
        if reply is not None:
            return reply
        time.sleep(0.01)
    return None
