"""imucap for Blender: a live armature from `imucap serve` / `imucap demo`, recorded to keyframes, and the import
of imucap recordings (docs/blender.md)."""

bl_info = {
    "name": "imucap",
    "author": "imucap",
    "version": (0, 1, 0),
    "blender": (3, 4, 0),
    "location": "View3D > Sidebar > imucap; File > Import > imucap recording",
    "description": "Drive an armature live from an imucap session (fingers included), record it to keyframes, "
                   "and import imucap recordings",
    "category": "Animation",
}

import bpy
from bpy.props import EnumProperty, IntProperty, StringProperty
from bpy_extras.io_utils import ImportHelper

from . import figure, live, protocol, recording, rig, websocket

# The one live link of this Blender (None when not connected) and the last status line, kept by the add-on module:
# the operators, the panel and the timer all reach it here.
_state = {"link": None, "status": "not connected"}


def current_link():
    return _state["link"]


def status():
    return _state["status"]


def _set_status(text):
    _state["status"] = text


def tick():
    """The timer's function (bpy.app.timers): applies the newest snapshot; returns the next interval, or None to
    stop when the link is gone."""
    link = _state["link"]
    if link is None:
        return None
    try:
        link.tick(bpy.context)
    except (protocol.ProtocolError, ValueError, RuntimeError) as e:
        _set_status("error: %s" % e)
        _disconnect()
        return None
    if not link.connected:
        _set_status("disconnected: %s" % (link.error or "the connection ended"))
        _disconnect()
        return None
    s = link.applied
    if s is not None:
        c = s.calibration
        _set_status("frame %d, %.1f s; calibration %s %s%s%s" % (
            s.frame_index, s.t_s, c["step"], c["phase"], ", aligned" if c["aligned"] else "",
            "; recording keys" if link.recording is not None else ""))
    return live.TICK_S


def _disconnect():
    link = _state["link"]
    _state["link"] = None
    if link is not None:
        if link.recording is not None:
            link.stop_recording(bpy.context.scene)
        link.close()
    if bpy.app.timers.is_registered(tick):
        bpy.app.timers.unregister(tick)


def _preferences(context):
    addon = context.preferences.addons.get(__package__)
    return addon.preferences if addon else None


class ImucapPreferences(bpy.types.AddonPreferences):
    bl_idname = __package__

    library_path: StringProperty(
        name="libimucap.so", subtype="FILE_PATH",
        description="The imucap C library for importing recordings (empty: IMUCAP_LIBRARY, then the system's "
                    "library path)")

    def draw(self, context):
        self.layout.prop(self, "library_path")


class IMUCAP_OT_connect(bpy.types.Operator):
    bl_idname = "imucap.connect"
    bl_label = "Connect"
    bl_description = "Connect to a running imucap serve or imucap demo and drive the armature live"

    def execute(self, context):
        if _state["link"] is not None:
            _disconnect()
        scene = context.scene
        try:
            link = live.Link(scene.imucap_host, scene.imucap_port, scene.imucap_armature)
        except (OSError, websocket.WebSocketError) as e:
            _set_status("cannot connect: %s" % e)
            self.report({"ERROR"}, "imucap: cannot connect to %s:%d: %s" % (scene.imucap_host, scene.imucap_port, e))
            return {"CANCELLED"}
        _state["link"] = link
        _set_status("connected to %s:%d, waiting for the description" % (scene.imucap_host, scene.imucap_port))
        if not bpy.app.timers.is_registered(tick):
            bpy.app.timers.register(tick, first_interval=live.TICK_S)
        return {"FINISHED"}


class IMUCAP_OT_disconnect(bpy.types.Operator):
    bl_idname = "imucap.disconnect"
    bl_label = "Disconnect"

    def execute(self, context):
        _disconnect()
        _set_status("not connected")
        return {"FINISHED"}


class IMUCAP_OT_calibrate(bpy.types.Operator):
    bl_idname = "imucap.calibrate"
    bl_label = "Calibrate"
    bl_description = "Start a calibration step in the session"

    step: EnumProperty(items=[("gyro", "Gyro", "gyroscope bias, stand still"),
                              ("mag", "Mag", "magnetometer, turn every sensor"),
                              ("tpose", "T-pose", "alignment in the T-pose"),
                              ("npose", "N-pose", "alignment in the N-pose")])

    def execute(self, context):
        link = _state["link"]
        if link is None:
            self.report({"ERROR"}, "imucap: not connected")
            return {"CANCELLED"}
        link.send_command("calibrate", step=self.step)
        return {"FINISHED"}


class IMUCAP_OT_record_start(bpy.types.Operator):
    bl_idname = "imucap.record_start"
    bl_label = "Record keyframes"
    bl_description = "Collect the live pose once per scene frame from the current frame on"

    def execute(self, context):
        link = _state["link"]
        if link is None:
            self.report({"ERROR"}, "imucap: not connected")
            return {"CANCELLED"}
        link.start_recording(context.scene)
        return {"FINISHED"}


class IMUCAP_OT_record_stop(bpy.types.Operator):
    bl_idname = "imucap.record_stop"
    bl_label = "Stop recording"
    bl_description = "Write the collected poses as keyframes (a new action on the armature)"

    def execute(self, context):
        link = _state["link"]
        if link is None or link.recording is None:
            self.report({"ERROR"}, "imucap: not recording")
            return {"CANCELLED"}
        action, count = link.stop_recording(context.scene)
        self.report({"INFO"}, "imucap: %d keyframes in action '%s'" % (count, action.name if action else ""))
        return {"FINISHED"}


class IMUCAP_OT_import_recording(bpy.types.Operator, ImportHelper):
    bl_idname = "imucap.import_recording"
    bl_label = "Import imucap recording"
    bl_description = "Keyframes of a recording's re-solve (through the imucap C library), at the scene's frame rate"
    filename_ext = ".imucap"
    filter_glob: StringProperty(default="*.imucap", options={"HIDDEN"})

    def execute(self, context):
        prefs = _preferences(context)
        library = bpy.path.abspath(prefs.library_path) if prefs and prefs.library_path else ""
        try:
            obj, keys, solved, damage = recording.import_recording(context, self.filepath,
                                                                   context.scene.imucap_armature, library)
        except (OSError, ValueError) as e:
            self.report({"ERROR"}, "imucap: %s" % e)
            return {"CANCELLED"}
        except Exception as e:  # the binding's ImucapError (its module loads only with the library)
            self.report({"ERROR"}, "imucap: %s" % e)
            return {"CANCELLED"}
        if damage:
            self.report({"WARNING"}, "imucap: the recording is damaged, imported what was readable: %s" % damage)
        self.report({"INFO"}, "imucap: %d keyframes from %d solved frames on '%s'" % (keys, solved, obj.name))
        return {"FINISHED"}


class IMUCAP_OT_add_figure(bpy.types.Operator):
    bl_idname = "imucap.add_figure"
    bl_label = "Add figure"
    bl_description = "A simple mesh figure skinned to the armature (one box per bone), so that it renders"

    def execute(self, context):
        obj = context.scene.objects.get(context.scene.imucap_armature)
        if obj is None or obj.type != "ARMATURE":
            self.report({"ERROR"}, "imucap: no armature '%s'" % context.scene.imucap_armature)
            return {"CANCELLED"}
        figure.add_figure(context, obj)
        return {"FINISHED"}


class IMUCAP_PT_panel(bpy.types.Panel):
    bl_label = "imucap"
    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = "imucap"

    def draw(self, context):
        scene = context.scene
        layout = self.layout
        link = _state["link"]
        col = layout.column()
        col.prop(scene, "imucap_host")
        col.prop(scene, "imucap_port")
        col.prop(scene, "imucap_armature")
        if link is None:
            col.operator("imucap.connect")
        else:
            col.operator("imucap.disconnect")
            row = col.row(align=True)
            for step in ("gyro", "mag", "tpose"):
                row.operator("imucap.calibrate", text=step).step = step
            if link.recording is None:
                col.operator("imucap.record_start", icon="REC")
            else:
                col.operator("imucap.record_stop", icon="PAUSE")
        col.label(text=status())
        col.separator()
        col.operator("imucap.import_recording", icon="IMPORT")
        col.operator("imucap.add_figure")


def _menu_import(self, context):
    self.layout.operator(IMUCAP_OT_import_recording.bl_idname, text="imucap recording (.imucap)")


_classes = (ImucapPreferences, IMUCAP_OT_connect, IMUCAP_OT_disconnect, IMUCAP_OT_calibrate, IMUCAP_OT_record_start,
            IMUCAP_OT_record_stop, IMUCAP_OT_import_recording, IMUCAP_OT_add_figure, IMUCAP_PT_panel)


def register():
    for cls in _classes:
        bpy.utils.register_class(cls)
    bpy.types.Scene.imucap_host = StringProperty(name="Host", default="127.0.0.1",
                                                 description="Where imucap serve / demo runs")
    bpy.types.Scene.imucap_port = IntProperty(name="Port", default=8080, min=1, max=65535)
    bpy.types.Scene.imucap_armature = StringProperty(
        name="Armature", default=rig.DEFAULT_NAME,
        description="The armature to drive: bound to when it has a bone per imucap node, else created")
    bpy.types.TOPBAR_MT_file_import.append(_menu_import)


def unregister():
    _disconnect()
    bpy.types.TOPBAR_MT_file_import.remove(_menu_import)
    del bpy.types.Scene.imucap_host
    del bpy.types.Scene.imucap_port
    del bpy.types.Scene.imucap_armature
    for cls in reversed(_classes):
        bpy.utils.unregister_class(cls)
