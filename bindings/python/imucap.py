"""imucap: the Python binding of libimucap (api/c/include/imucap/imucap.h), with ctypes only.

    import imucap
    with imucap.Session() as session:
        session.connect_simulator(motion="builtin:idle")
        frame = imucap.Frame.new()
        if session.poll(frame):
            print(frame.segments[imucap.NODE_HEAD].q_world_segment)

    with imucap.Replay("take.imucap") as replay:    # the recording's re-solve, frame by frame
        for frame in replay:
            print(frame.time_us, frame.segments[imucap.NODE_HEAD].q_world_segment)

The Structures below copy the C layout field by field (check_abi() compares every size with the library's).
Negative status codes raise ImucapError. World frame: ENU (x east, y north, z up), metres; quaternions (w, x, y, z).
Thread rules are the C library's: poll() never waits; Session.close() must be the last call on a session.

The library is found through the IMUCAP_LIBRARY environment variable (a path), else the system's search path.
"""

import ctypes
import ctypes.util
import os

# ------------------------------------------------------------------------------------------------ constants

OK = 0
ERROR_INVALID_ARGUMENT = -1
ERROR_NOT_FOUND = -2
ERROR_TIMEOUT = -3
ERROR_IO = -4
ERROR_PROTOCOL = -5
ERROR_CORRUPT = -6
ERROR_UNSUPPORTED = -7
ERROR_BUSY = -8
ERROR_AMBIGUOUS = -9
ERROR_CANCELLED = -10
ERROR_STATE = -11
ERROR_ABI_MISMATCH = -12
ERROR_NO_MEMORY = -13
ERROR_INTERNAL = -14

NODE_COUNT = 47
MAX_OBJECTS = 64
MAX_HAND_CONTACTS = 16
LABEL_SIZE = 32
MESSAGE_SIZE = 160
PATH_SIZE = 256
LOG_TEXT_SIZE = 256

NODE_PELVIS, NODE_CHEST, NODE_HEAD = 0, 1, 2
NODE_LEFT_HAND, NODE_RIGHT_HAND = 15, 31
HAND_LEFT, HAND_RIGHT = 0, 1

SEGMENT_PRESENT, SEGMENT_DRIVEN, SEGMENT_ALIGNED = 1 << 0, 1 << 1, 1 << 2
SEGMENT_GYRO_CALIBRATED, SEGMENT_MAG_CALIBRATED, SEGMENT_MAG_DISTURBED = 1 << 3, 1 << 4, 1 << 5
SEGMENT_AT_REST, SEGMENT_HAS_END = 1 << 6, 1 << 7
SEGMENT_PLACED, SEGMENT_TRACKED = 1 << 8, 1 << 9
SEGMENT_STALE, SEGMENT_LOST = 1 << 10, 1 << 11

(CONFIGURATION_FULL, CONFIGURATION_UPPER, CONFIGURATION_LOWER, CONFIGURATION_HANDS, CONFIGURATION_LEFT_HAND,
 CONFIGURATION_RIGHT_HAND) = range(6)

OBJECT_GRABBABLE, OBJECT_HELD_LEFT, OBJECT_HELD_RIGHT, OBJECT_TOUCHED, OBJECT_FALLING = 1, 2, 4, 8, 16

(LINK_SEARCHING, LINK_CLAIMING, LINK_CONNECTED, LINK_STREAMING, LINK_RECONNECTING, LINK_STOPPED, LINK_FAILED,
 LINK_REPLAY) = range(8)

CALIBRATION_GYRO, CALIBRATION_MAG, CALIBRATION_TPOSE, CALIBRATION_NPOSE = range(4)
CALIBRATION_IDLE, CALIBRATION_RUNNING, CALIBRATION_DONE, CALIBRATION_FAILED = range(4)

LOG_TRACE, LOG_DEBUG, LOG_INFO, LOG_WARN, LOG_ERROR, LOG_OFF = range(6)

(STRUCT_VEC3, STRUCT_QUAT, STRUCT_SEGMENT, STRUCT_HAND, STRUCT_OBJECT, STRUCT_HARDWARE, STRUCT_CALIBRATION,
 STRUCT_RECORDING, STRUCT_FRAME, STRUCT_SESSION_CONFIG, STRUCT_SIMULATOR_CONFIG, STRUCT_STATS,
 STRUCT_LOG_MESSAGE) = range(13)

# ------------------------------------------------------------------------------------------------ structs

c_u8, c_i8, c_u16, c_i16, c_u32, c_i32, c_u64, c_i64 = (
    ctypes.c_uint8, ctypes.c_int8, ctypes.c_uint16, ctypes.c_int16,
    ctypes.c_uint32, ctypes.c_int32, ctypes.c_uint64, ctypes.c_int64)
c_float = ctypes.c_float


def _text(raw):
    """A fixed char array's bytes up to the first NUL, as str."""
    return bytes(raw).split(b"\0", 1)[0].decode("utf-8", "replace")


class Vec3(ctypes.Structure):
    _fields_ = [("x", c_float), ("y", c_float), ("z", c_float)]

    def tuple(self):
        return (self.x, self.y, self.z)

    def __repr__(self):
        return "Vec3(%g, %g, %g)" % self.tuple()


class Quat(ctypes.Structure):
    """Hamilton unit quaternion, w first."""
    _fields_ = [("w", c_float), ("x", c_float), ("y", c_float), ("z", c_float)]

    def tuple(self):
        return (self.w, self.x, self.y, self.z)

    def __repr__(self):
        return "Quat(%g, %g, %g, %g)" % self.tuple()


class Segment(ctypes.Structure):
    _fields_ = [("q_world_segment", Quat), ("q_world_sensor", Quat), ("joint_m", Vec3), ("end_m", Vec3),
                ("flags", c_u16), ("health", c_u8), ("channel", c_i8)]


class Hand(ctypes.Structure):
    _fields_ = [("present", c_u8), ("gesture", c_i8), ("raw_gesture", c_i8), ("contact_count", c_u8),
                ("confidence", c_float), ("_gesture_label", ctypes.c_char * LABEL_SIZE), ("holding", c_i16),
                ("contacts", c_i16 * MAX_HAND_CONTACTS), ("reserved0", c_u16), ("palm_m", Vec3)]

    @property
    def gesture_label(self):
        return _text(self._gesture_label)


class Object(ctypes.Structure):
    _fields_ = [("_id", ctypes.c_char * LABEL_SIZE), ("position_m", Vec3), ("q_world_object", Quat),
                ("bounding_radius_m", c_float), ("flags", c_u8), ("reserved", c_u8 * 3)]

    @property
    def id(self):
        return _text(self._id)


class Hardware(ctypes.Structure):
    _fields_ = [("device_id", c_u64), ("frames_received", c_u64), ("frames_lost", c_u64), ("reconnects", c_u64),
                ("_device_name", ctypes.c_char * LABEL_SIZE), ("frame_rate_hz", c_float), ("board_temp_c", c_float),
                ("rtt_ms", c_float), ("sample_rate_hz", c_u16), ("phase", c_u8), ("battery_percent", c_u8),
                ("charging", c_u8), ("wifi_rssi_dbm", c_i8), ("nodes_ok", c_u8), ("reserved", c_u8 * 5)]

    @property
    def device_name(self):
        return _text(self._device_name)


class Calibration(ctypes.Structure):
    _fields_ = [("step", c_u8), ("phase", c_u8), ("aligned", c_u8), ("reserved0", c_u8), ("progress", c_float),
                ("_message", ctypes.c_char * MESSAGE_SIZE)]

    @property
    def message(self):
        return _text(self._message)


class Recording(ctypes.Structure):
    _fields_ = [("frames", c_u64), ("bytes", c_u64), ("active", c_u8), ("reserved", c_u8 * 7),
                ("_path", ctypes.c_char * PATH_SIZE), ("_error", ctypes.c_char * MESSAGE_SIZE)]

    @property
    def path(self):
        return _text(self._path)

    @property
    def error(self):
        return _text(self._error)


class Frame(ctypes.Structure):
    """One solved frame; create it once with Frame.new() and pass it to Session.poll() every time."""
    _fields_ = [("struct_size", c_u32), ("sequence", c_u32), ("frame_index", c_u64), ("device_time_us", c_u64),
                ("time_us", c_i64), ("latency_us", c_i64), ("age_us", c_i64), ("root_m", Vec3),
                ("object_count", c_u16), ("reserved0", c_u16), ("segments", Segment * NODE_COUNT),
                ("hands", Hand * 2), ("objects", Object * MAX_OBJECTS), ("reserved1", c_u32),
                ("hardware", Hardware), ("calibration", Calibration), ("recording", Recording)]

    @classmethod
    def new(cls):
        frame = cls()
        frame.struct_size = ctypes.sizeof(cls)
        return frame


class SessionConfig(ctypes.Structure):
    """Start from SessionConfig.default(); fields and defaults as imucap_session_config."""
    _fields_ = [("struct_size", c_u32), ("sample_rate_hz", c_u16), ("discovery_port", c_u16),
                ("find_timeout_ms", c_u32), ("discovery_window_ms", c_u32), ("gyro_calibration_s", c_float),
                ("mag_calibration_s", c_float), ("pose_calibration_s", c_float), ("reconnect", c_u8),
                ("load_calibration_from_suit", c_u8), ("store_calibration_on_suit", c_u8), ("log_level", c_u8),
                ("log_to_stderr", c_u8), ("reserved", c_u8 * 3), ("bind_address", ctypes.c_char * 64)]

    @classmethod
    def default(cls):
        config = cls()
        _lib().imucap_session_config_init(ctypes.byref(config))
        return config


class SimulatorConfig(ctypes.Structure):
    """Start from SimulatorConfig.default(); fields and defaults as imucap_simulator_config."""
    _fields_ = [("struct_size", c_u32), ("sample_rate_hz", c_u16), ("configuration", c_u16), ("seed", c_u64),
                ("height_m", c_float), ("hold_tpose_s", c_float), ("motion", ctypes.c_char * PATH_SIZE)]

    @classmethod
    def default(cls):
        config = cls()
        _lib().imucap_simulator_config_init(ctypes.byref(config))
        return config


class Stats(ctypes.Structure):
    _fields_ = [("struct_size", c_u32), ("reserved0", c_u32)] + [
        (name, c_u64) for name in ("frames_solved", "frames_dropped", "commands_applied", "calibration_writes",
                                   "calibration_write_errors", "frames_received", "frames_lost", "crc_errors",
                                   "malformed", "reconnects", "polls", "log_lines_dropped")]


class LogMessage(ctypes.Structure):
    _fields_ = [("struct_size", c_u32), ("level", c_i32), ("_component", ctypes.c_char * LABEL_SIZE),
                ("_text", ctypes.c_char * LOG_TEXT_SIZE)]

    @property
    def component(self):
        return _text(self._component)

    @property
    def text(self):
        return _text(self._text)


_STRUCTS = [(STRUCT_VEC3, Vec3), (STRUCT_QUAT, Quat), (STRUCT_SEGMENT, Segment), (STRUCT_HAND, Hand),
            (STRUCT_OBJECT, Object), (STRUCT_HARDWARE, Hardware), (STRUCT_CALIBRATION, Calibration),
            (STRUCT_RECORDING, Recording), (STRUCT_FRAME, Frame), (STRUCT_SESSION_CONFIG, SessionConfig),
            (STRUCT_SIMULATOR_CONFIG, SimulatorConfig), (STRUCT_STATS, Stats), (STRUCT_LOG_MESSAGE, LogMessage)]

# ------------------------------------------------------------------------------------------------ library


class ImucapError(Exception):
    """A negative status code, with the library's detail text."""

    def __init__(self, code, detail=""):
        self.code = code
        self.detail = detail
        text = error_string(code)
        super().__init__(text + (": " + detail if detail else ""))


_loaded = []


def _lib():
    if _loaded:
        return _loaded[0]
    path = os.environ.get("IMUCAP_LIBRARY") or ctypes.util.find_library("imucap") or "libimucap.so"
    lib = ctypes.CDLL(path)
    p = ctypes.POINTER
    session_p = ctypes.c_void_p
    signatures = {
        "imucap_version": (c_u32, []),
        "imucap_version_string": (ctypes.c_char_p, []),
        "imucap_error_string": (ctypes.c_char_p, [c_i32]),
        "imucap_node_count": (c_i32, []),
        "imucap_node_name": (ctypes.c_char_p, [c_i32]),
        "imucap_node_parent": (c_i32, [c_i32]),
        "imucap_node_find": (c_i32, [ctypes.c_char_p]),
        "imucap_struct_size": (c_u32, [c_i32]),
        "imucap_frame_init": (None, [p(Frame)]),
        "imucap_session_config_init": (None, [p(SessionConfig)]),
        "imucap_simulator_config_init": (None, [p(SimulatorConfig)]),
        "imucap_session_create": (c_i32, [p(SessionConfig), p(session_p)]),
        "imucap_session_destroy": (None, [session_p]),
        "imucap_session_connect": (c_i32, [session_p, ctypes.c_char_p]),
        "imucap_session_connect_simulator": (c_i32, [session_p, p(SimulatorConfig)]),
        "imucap_session_disconnect": (c_i32, [session_p]),
        "imucap_session_poll": (c_i32, [session_p, p(Frame)]),
        "imucap_session_calibrate": (c_i32, [session_p, c_i32]),
        "imucap_session_cancel_calibration": (c_i32, [session_p]),
        "imucap_session_set_hand_pose": (c_i32, [session_p, c_i32, p(c_float), p(c_float)]),
        "imucap_session_clear_hand_pose": (c_i32, [session_p, c_i32]),
        "imucap_session_load_scene": (c_i32, [session_p, ctypes.c_char_p]),
        "imucap_session_load_scene_file": (c_i32, [session_p, ctypes.c_char_p]),
        "imucap_session_start_recording": (c_i32, [session_p, ctypes.c_char_p]),
        "imucap_session_stop_recording": (c_i32, [session_p]),
        "imucap_session_stats": (c_i32, [session_p, p(Stats)]),
        "imucap_session_next_log": (c_i32, [session_p, p(LogMessage)]),
        "imucap_last_error_message": (ctypes.c_char_p, [session_p]),
        "imucap_replay_open": (c_i32, [ctypes.c_char_p, p(ctypes.c_void_p), ctypes.c_char_p]),
        "imucap_replay_next": (c_i32, [ctypes.c_void_p, p(Frame)]),
        "imucap_replay_error": (ctypes.c_char_p, [ctypes.c_void_p]),
        "imucap_replay_close": (None, [ctypes.c_void_p]),
        "imucap_unity_position": (None, [p(Vec3), p(Vec3)]),
        "imucap_unity_rotation": (None, [p(Quat), p(Quat)]),
        "imucap_unity_segment_rotation": (None, [p(Quat), p(Quat)]),
    }
    for name, (restype, argtypes) in signatures.items():
        fn = getattr(lib, name)
        fn.restype = restype
        fn.argtypes = argtypes
    _loaded.append(lib)
    return lib


def version():
    """(major, minor, patch) of the loaded library."""
    v = _lib().imucap_version()
    return (v >> 16, (v >> 8) & 0xFF, v & 0xFF)


def error_string(code):
    return _lib().imucap_error_string(code).decode()


def node_count():
    return _lib().imucap_node_count()


def node_name(node):
    """snake_case name of node 0..46, None out of range."""
    name = _lib().imucap_node_name(node)
    return None if name is None else name.decode()


def node_parent(node):
    """The parent's index, -1 for the root."""
    parent = _lib().imucap_node_parent(node)
    if parent < -1:
        raise ImucapError(parent, "node %d" % node)
    return parent


def node_find(name):
    index = _lib().imucap_node_find(name.encode())
    if index < 0:
        raise ImucapError(index, "no node named '%s'" % name)
    return index


def check_abi():
    """Raises ImucapError(ERROR_ABI_MISMATCH) unless every Structure here has the library's size."""
    major = version()[0]
    if major != 0:
        raise ImucapError(ERROR_ABI_MISMATCH, "the library is version %d.x, this binding is for 0.x" % major)
    for which, cls in _STRUCTS:
        native = _lib().imucap_struct_size(which)
        if native != ctypes.sizeof(cls):
            raise ImucapError(ERROR_ABI_MISMATCH, "%s has %d bytes here, the library's has %d" %
                              (cls.__name__, ctypes.sizeof(cls), native))


# ------------------------------------------------------------------------------------------------ Unity

def unity_position(v):
    """ENU (x east, y north, z up) -> Unity (x east, y up, z north): (x, y, z) -> (x, z, y)."""
    return (v[0], v[2], v[1])


def unity_rotation(q):
    """(w, x, y, z) between ENU frames -> the same rotation in Unity's axes: (w, -x, -z, -y)."""
    return (q[0], -q[1], -q[3], -q[2])


def unity_segment_rotation(q):
    """A segment's q_world_segment -> the Unity world rotation from the avatar's T-pose facing +z (north):
    unity_rotation(q) * (90 deg about Unity's y)."""
    w, x, y, z = unity_rotation(q)
    c = 0.7071067811865476
    return (c * (w - y), c * (x - z), c * (y + w), c * (z + x))


# ------------------------------------------------------------------------------------------------ session

class Session:
    """One session with one suit or the built-in simulator. Use as a context manager, or call close()."""

    def __init__(self, config=None, **fields):
        check_abi()
        if config is None:
            config = SessionConfig.default()
        for name, value in fields.items():
            setattr(config, name, value.encode() if isinstance(value, str) else value)
        handle = ctypes.c_void_p()
        code = _lib().imucap_session_create(ctypes.byref(config), ctypes.byref(handle))
        if code < 0:
            raise ImucapError(code, "creating the session")
        self._handle = handle

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def __del__(self):
        self.close()

    def close(self):
        handle = getattr(self, "_handle", None)
        if handle:
            self._handle = None
            _lib().imucap_session_destroy(handle)

    def _h(self):
        if not self._handle:
            raise ValueError("the session is closed")
        return self._handle

    def _check(self, code):
        if code < 0:
            detail = _lib().imucap_last_error_message(self._handle) or b""
            raise ImucapError(code, detail.decode("utf-8", "replace"))
        return code

    def connect(self, device="auto"):
        """"auto", a decimal id or a 0x-hex id; blocks until frames flow (up to the find timeout)."""
        self._check(_lib().imucap_session_connect(self._h(), device.encode()))

    def connect_simulator(self, config=None, **fields):
        """The built-in simulated suit; fields of SimulatorConfig as keywords (motion="builtin:spin", ...)."""
        if config is None:
            config = SimulatorConfig.default()
        for name, value in fields.items():
            setattr(config, name, value.encode() if isinstance(value, str) else value)
        self._check(_lib().imucap_session_connect_simulator(self._h(), ctypes.byref(config)))

    def disconnect(self):
        self._check(_lib().imucap_session_disconnect(self._h()))

    def poll(self, frame):
        """Copies the newest frame into `frame` (Frame.new()); True when it is newer than the last poll's."""
        return self._check(_lib().imucap_session_poll(self._h(), ctypes.byref(frame))) == 1

    def calibrate(self, step):
        self._check(_lib().imucap_session_calibrate(self._h(), step))

    def cancel_calibration(self):
        self._check(_lib().imucap_session_cancel_calibration(self._h()))

    def set_hand_pose(self, hand, position_m, q_world_hand=None):
        """A tracker's pose for a hand whose arm has no sensor (HAND_LEFT or HAND_RIGHT): the wrist at position_m
        (x, y, z world ENU metres) and, when given, the hand turned to q_world_hand (w, x, y, z). Does not wait;
        applied before the next frame (imucap_session_set_hand_pose)."""
        position = (c_float * 3)(*position_m)
        rotation = None if q_world_hand is None else (c_float * 4)(*q_world_hand)
        self._check(_lib().imucap_session_set_hand_pose(self._h(), hand, position, rotation))

    def clear_hand_pose(self, hand):
        """Releases the hand from its tracker pose: back to its configured place."""
        self._check(_lib().imucap_session_clear_hand_pose(self._h(), hand))

    def load_scene(self, scene_json):
        self._check(_lib().imucap_session_load_scene(self._h(), scene_json.encode()))

    def load_scene_file(self, path):
        self._check(_lib().imucap_session_load_scene_file(self._h(), os.fsencode(path)))

    def start_recording(self, path):
        self._check(_lib().imucap_session_start_recording(self._h(), os.fsencode(path)))

    def stop_recording(self):
        self._check(_lib().imucap_session_stop_recording(self._h()))

    def stats(self):
        stats = Stats()
        stats.struct_size = ctypes.sizeof(Stats)
        self._check(_lib().imucap_session_stats(self._h(), ctypes.byref(stats)))
        return stats

    def logs(self):
        """Every queued log line, oldest first, as (level, component, text)."""
        line = LogMessage()
        line.struct_size = ctypes.sizeof(LogMessage)
        out = []
        while self._check(_lib().imucap_session_next_log(self._h(), ctypes.byref(line))) == 1:
            out.append((line.level, line.component, line.text))
        return out


# ------------------------------------------------------------------------------------------------ replay

class Replay:
    """The re-solve of a recording, as `imucap replay` and `imucap export` run it (imucap_replay_open): iterating
    yields one Frame per solved frame, in order; it is the same Frame object each time, refilled (copy what you
    keep). A damaged recording yields its intact frames, then raises ImucapError(ERROR_CORRUPT) saying what was
    lost. Use as a context manager, or call close()."""

    def __init__(self, path):
        check_abi()
        handle = ctypes.c_void_p()
        message = ctypes.create_string_buffer(MESSAGE_SIZE)
        code = _lib().imucap_replay_open(os.fsencode(path), ctypes.byref(handle), message)
        if code < 0:
            raise ImucapError(code, _text(message.raw))
        self._handle = handle
        self._frame = Frame.new()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def __del__(self):
        self.close()

    def close(self):
        handle = getattr(self, "_handle", None)
        if handle:
            self._handle = None
            _lib().imucap_replay_close(handle)

    def next_frame(self):
        """The next solved Frame, or None at the end."""
        if not self._handle:
            raise ValueError("the replay is closed")
        code = _lib().imucap_replay_next(self._handle, ctypes.byref(self._frame))
        if code < 0:
            detail = _lib().imucap_replay_error(self._handle) or b""
            raise ImucapError(code, detail.decode("utf-8", "replace"))
        return self._frame if code == 1 else None

    def __iter__(self):
        while True:
            frame = self.next_frame()
            if frame is None:
                return
            yield frame
