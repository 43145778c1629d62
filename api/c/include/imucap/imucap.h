/*
 * imucap.h: the C ABI of imucap (libimucap.so), for games, engines and any language with a C FFI.
 *
 * A session connects to one suit (by device id, "auto", or the built-in simulator), solves every frame on its own
 * threads and keeps the newest pose snapshot; the caller copies it into a caller-owned, fixed-size imucap_frame with
 * imucap_session_poll() whenever it likes (once per rendered frame, typically). docs/api.md is the guide.
 *
 * Conventions
 *   - Every function returns an int32_t status: IMUCAP_OK (0) or a negative IMUCAP_ERROR_* code;
 *     imucap_session_poll() and imucap_session_next_log() return 1 (something new) or 0 (nothing new) on success.
 *     imucap_error_string() names a code; imucap_last_error_message() gives the detail of a session's last failure.
 *   - Structs the caller passes in begin with `struct_size`: set it to sizeof(the struct) (the *_init functions
 *     do). A wrong size fails with IMUCAP_ERROR_ABI_MISMATCH, so a binding built against another layout is caught
 *     at once. imucap_struct_size() gives every struct's size for the same check from other languages.
 *   - Structs have no implicit padding (explicit `reserved` fields), use only fixed-width integers, float and char,
 *     and no bool, so that C# [StructLayout(LayoutKind.Sequential)] structs and Python ctypes Structures match them.
 *   - Text is UTF-8, NUL-terminated, truncated to its array.
 *
 * Frames and units
 *   World frame: ENU, right-handed, z up (x east, y north, z up), metres. Quaternions are Hamilton unit quaternions
 *   (w, x, y, z); q_world_segment rotates segment-frame vectors into the world frame. A segment's frame coincides
 *   with the body frame (x forward, y left, z up) when the performer stands in the T-pose. Unity (left-handed,
 *   y up): imucap_unity_position(), imucap_unity_rotation() and imucap_unity_segment_rotation() convert; the
 *   formulas are in docs/api.md.
 *
 * Threads
 *   - Functions without a session argument may be called from any thread at any time.
 *   - Different sessions are independent.
 *   - On one session, every function may be called from any thread, but not during or after
 *     imucap_session_destroy() (destroy must be the last call, made when no other call on the session runs).
 *     Control calls (connect, disconnect, calibrate, scene, recording, stats) are serialised inside the session:
 *     a second one waits for the first; connect waits up to the configured find timeout.
 *     imucap_session_set_hand_pose() and _clear_hand_pose() are not control calls: they never wait for them.
 *   - imucap_session_poll() and imucap_session_next_log() never wait for a control call, the network or the solver:
 *     they copy what is there and return. Two polls on one session at the same time: the second returns
 *     IMUCAP_ERROR_BUSY (poll from one thread, typically the render thread).
 *   - The library calls no user code: there are no callbacks. Log lines are queued in the session and read with
 *     imucap_session_next_log().
 *   - No C++ exception leaves the library.
 */
#ifndef IMUCAP_IMUCAP_H
#define IMUCAP_IMUCAP_H

#include <stddef.h>
#include <stdint.h>

#if defined(_WIN32)
#  if defined(IMUCAP_BUILDING_LIBRARY)
#    define IMUCAP_API __declspec(dllexport)
#  else
#    define IMUCAP_API __declspec(dllimport)
#  endif
#elif defined(__GNUC__) || defined(__clang__)
#  define IMUCAP_API __attribute__((visibility("default")))
#else
#  define IMUCAP_API
#endif

#ifdef __cplusplus
extern "C" {
#endif

/* ------------------------------------------------------------------------------------------------ version */

#define IMUCAP_VERSION_MAJOR 0
#define IMUCAP_VERSION_MINOR 1
#define IMUCAP_VERSION_PATCH 0
/** (major << 16) | (minor << 8) | patch of this header. */
#define IMUCAP_VERSION ((IMUCAP_VERSION_MAJOR << 16) | (IMUCAP_VERSION_MINOR << 8) | IMUCAP_VERSION_PATCH)

/** The version of the loaded library, encoded like IMUCAP_VERSION. A caller built against another major version
 *  should not use the library. */
IMUCAP_API uint32_t imucap_version(void);
/** "0.1.0" */
IMUCAP_API const char* imucap_version_string(void);

/* ------------------------------------------------------------------------------------------------ errors */

#define IMUCAP_OK 0
#define IMUCAP_ERROR_INVALID_ARGUMENT (-1) /**< NULL pointer, value out of range, malformed text */
#define IMUCAP_ERROR_NOT_FOUND (-2)        /**< no such device, file, node or motion */
#define IMUCAP_ERROR_TIMEOUT (-3)          /**< nothing arrived in time (no suit heard) */
#define IMUCAP_ERROR_IO (-4)               /**< the OS refused a socket or file operation */
#define IMUCAP_ERROR_PROTOCOL (-5)         /**< the suit sent something the wire format does not allow */
#define IMUCAP_ERROR_CORRUPT (-6)          /**< stored data failed a checksum or structural check */
#define IMUCAP_ERROR_UNSUPPORTED (-7)      /**< a version, rate or feature this build cannot handle */
#define IMUCAP_ERROR_BUSY (-8)             /**< the resource is taken (suit claimed elsewhere, a poll running) */
#define IMUCAP_ERROR_AMBIGUOUS (-9)        /**< several suits answer "auto": choose one by id */
#define IMUCAP_ERROR_CANCELLED (-10)       /**< stopped on request */
#define IMUCAP_ERROR_STATE (-11)           /**< not allowed now (not connected, already connected) */
#define IMUCAP_ERROR_ABI_MISMATCH (-12)    /**< a struct_size does not match this library's struct */
#define IMUCAP_ERROR_NO_MEMORY (-13)       /**< an allocation failed */
#define IMUCAP_ERROR_INTERNAL (-14)        /**< a broken invariant inside imucap (please report) */

/** A short English description of a status code ("invalid argument"); never NULL (unknown codes too). */
IMUCAP_API const char* imucap_error_string(int32_t code);

/* ------------------------------------------------------------------------------------------------ limits */

#define IMUCAP_NODE_COUNT 47         /**< segments (15 body + 2 x 16 glove) */
#define IMUCAP_MAX_OBJECTS 64        /**< scene objects carried by a frame */
#define IMUCAP_MAX_HAND_CONTACTS 16  /**< objects touched per hand */
#define IMUCAP_LABEL_SIZE 32         /**< fixed text fields: names, labels, ids */
#define IMUCAP_MESSAGE_SIZE 160      /**< calibration and error messages */
#define IMUCAP_PATH_SIZE 256         /**< file paths, motion specs */
#define IMUCAP_LOG_TEXT_SIZE 256     /**< one log line */

/* ------------------------------------------------------------------------------------------------ skeleton */

/** Node indices 0..46 (docs/body.md): parents always come before their children. */
enum {
  IMUCAP_NODE_PELVIS = 0, IMUCAP_NODE_CHEST = 1, IMUCAP_NODE_HEAD = 2,
  IMUCAP_NODE_LEFT_SHOULDER = 3, IMUCAP_NODE_LEFT_UPPER_ARM = 4, IMUCAP_NODE_LEFT_FOREARM = 5,
  IMUCAP_NODE_RIGHT_SHOULDER = 6, IMUCAP_NODE_RIGHT_UPPER_ARM = 7, IMUCAP_NODE_RIGHT_FOREARM = 8,
  IMUCAP_NODE_LEFT_THIGH = 9, IMUCAP_NODE_LEFT_SHANK = 10, IMUCAP_NODE_LEFT_FOOT = 11,
  IMUCAP_NODE_RIGHT_THIGH = 12, IMUCAP_NODE_RIGHT_SHANK = 13, IMUCAP_NODE_RIGHT_FOOT = 14,
  /** Left glove: hand, then thumb (metacarpal, proximal, distal), index, middle, ring, little
   *  (proximal, middle, distal each): 15..30. */
  IMUCAP_NODE_LEFT_HAND = 15,
  /** Right glove likewise: 31..46. */
  IMUCAP_NODE_RIGHT_HAND = 31
};

/** Number of nodes (IMUCAP_NODE_COUNT). */
IMUCAP_API int32_t imucap_node_count(void);
/** "pelvis", "left_upper_arm", "right_index_distal", ... (stable snake_case names); NULL when i is out of range. */
IMUCAP_API const char* imucap_node_name(int32_t node);
/** The parent's index, -1 for the pelvis (the root), IMUCAP_ERROR_INVALID_ARGUMENT when out of range. */
IMUCAP_API int32_t imucap_node_parent(int32_t node);
/** The node with that name, or IMUCAP_ERROR_NOT_FOUND (IMUCAP_ERROR_INVALID_ARGUMENT for NULL). */
IMUCAP_API int32_t imucap_node_find(const char* name);

/* ------------------------------------------------------------------------------------------------ frame */

typedef struct imucap_vec3 {
  float x, y, z;
} imucap_vec3;

/** Hamilton unit quaternion, w first. */
typedef struct imucap_quat {
  float w, x, y, z;
} imucap_quat;

/** Bits of imucap_segment.flags. */
enum {
  IMUCAP_SEGMENT_PRESENT = 1 << 0,          /**< the node's sensor delivered a sample in this frame */
  IMUCAP_SEGMENT_DRIVEN = 1 << 1,           /**< the pose comes from the sensor (else inferred from neighbours) */
  IMUCAP_SEGMENT_ALIGNED = 1 << 2,          /**< the sensor has a sensor-to-segment alignment */
  IMUCAP_SEGMENT_GYRO_CALIBRATED = 1 << 3,
  IMUCAP_SEGMENT_MAG_CALIBRATED = 1 << 4,
  IMUCAP_SEGMENT_MAG_DISTURBED = 1 << 5,    /**< the magnetometer is ignored right now (disturbed field) */
  IMUCAP_SEGMENT_AT_REST = 1 << 6,
  IMUCAP_SEGMENT_HAS_END = 1 << 7,          /**< end_m is set (head top, toe tips, fingertips) */
  /** A hand whose arm carries no sensor (gloves only, one glove), placed at its configured place or at a tracker's
   *  pose (imucap_session_set_hand_pose) instead of at the end of its forearm. */
  IMUCAP_SEGMENT_PLACED = 1 << 8,
  IMUCAP_SEGMENT_TRACKED = 1 << 9,          /**< a hand that follows a tracker pose (imucap_session_set_hand_pose) */
  /** The node's sensor has no data right now (a dropout, lost frames, a network cut): the segment is held at its
   *  last rotation on its parent ... */
  IMUCAP_SEGMENT_STALE = 1 << 10,
  IMUCAP_SEGMENT_LOST = 1 << 11             /**< ... and has had none for over a second (still held) */
};

typedef struct imucap_segment {       /* 60 bytes */
  imucap_quat q_world_segment;        /**< the segment's orientation */
  imucap_quat q_world_sensor;         /**< the fused sensor orientation (identity without a sensor) */
  imucap_vec3 joint_m;                /**< the segment's joint (proximal end), world, m */
  imucap_vec3 end_m;                  /**< the free end when IMUCAP_SEGMENT_HAS_END, world, m */
  uint16_t flags;                     /**< IMUCAP_SEGMENT_* bits */
  uint8_t health;                     /**< the channel's node health (0 ok, 1 not fitted, 2 not responding, ...) */
  int8_t channel;                     /**< hardware channel carrying the node, -1 none (display only) */
} imucap_segment;

#define IMUCAP_HAND_LEFT 0
#define IMUCAP_HAND_RIGHT 1

typedef struct imucap_hand {          /* 88 bytes */
  uint8_t present;                    /**< 1: the glove is present and solved */
  int8_t gesture;                     /**< stable gesture class, -1 none */
  int8_t raw_gesture;                 /**< this frame's classification, -1 none */
  uint8_t contact_count;              /**< entries used in contacts */
  float confidence;                   /**< of raw_gesture, 0..1 */
  char gesture_label[IMUCAP_LABEL_SIZE]; /**< label of `gesture`, "" when none */
  int16_t holding;                    /**< index into imucap_frame.objects of the object held, -1 none */
  int16_t contacts[IMUCAP_MAX_HAND_CONTACTS]; /**< indices of the objects touched */
  uint16_t reserved0;
  imucap_vec3 palm_m;                 /**< palm centre, world, m */
} imucap_hand;

/** Bits of imucap_object.flags. */
enum {
  IMUCAP_OBJECT_GRABBABLE = 1 << 0,
  IMUCAP_OBJECT_HELD_LEFT = 1 << 1,
  IMUCAP_OBJECT_HELD_RIGHT = 1 << 2,
  IMUCAP_OBJECT_TOUCHED = 1 << 3,     /**< at least one hand touches it */
  IMUCAP_OBJECT_FALLING = 1 << 4
};

typedef struct imucap_object {        /* 68 bytes */
  char id[IMUCAP_LABEL_SIZE];         /**< the scene's id of the object */
  imucap_vec3 position_m;             /**< world, m */
  imucap_quat q_world_object;
  float bounding_radius_m;            /**< radius of a sphere around the object (display), m */
  uint8_t flags;                      /**< IMUCAP_OBJECT_* bits */
  uint8_t reserved[3];
} imucap_object;

/** imucap_hardware.phase */
enum {
  IMUCAP_LINK_SEARCHING = 0,          /**< listening for the suit's announce */
  IMUCAP_LINK_CLAIMING = 1,
  IMUCAP_LINK_CONNECTED = 2,
  IMUCAP_LINK_STREAMING = 3,
  IMUCAP_LINK_RECONNECTING = 4,       /**< the session was lost; waiting for the suit to come back */
  IMUCAP_LINK_STOPPED = 5,            /**< not connected */
  IMUCAP_LINK_FAILED = 6,
  IMUCAP_LINK_REPLAY = 7
};

typedef struct imucap_hardware {      /* 88 bytes */
  uint64_t device_id;
  uint64_t frames_received;
  uint64_t frames_lost;
  uint64_t reconnects;
  char device_name[IMUCAP_LABEL_SIZE];
  float frame_rate_hz;                /**< measured over the last second */
  float board_temp_c;
  float rtt_ms;                       /**< last keep-alive round trip */
  uint16_t sample_rate_hz;
  uint8_t phase;                      /**< IMUCAP_LINK_* */
  uint8_t battery_percent;
  uint8_t charging;                   /**< 1 while charging */
  int8_t wifi_rssi_dbm;
  uint8_t nodes_ok;                   /**< channels healthy and present */
  uint8_t reserved[5];
} imucap_hardware;

/** Calibration steps (imucap_session_calibrate, imucap_calibration.step). */
enum {
  IMUCAP_CALIBRATION_GYRO = 0,        /**< hold every sensor still: gyroscope bias (a few seconds) */
  IMUCAP_CALIBRATION_MAG = 1,         /**< turn every sensor through many directions: hard/soft iron (about 20 s) */
  IMUCAP_CALIBRATION_TPOSE = 2,       /**< hold a T-pose: sensor-to-segment alignment */
  IMUCAP_CALIBRATION_NPOSE = 3        /**< hold an N-pose (arms down): sensor-to-segment alignment */
};
/** imucap_calibration.phase */
enum {
  IMUCAP_CALIBRATION_IDLE = 0,
  IMUCAP_CALIBRATION_RUNNING = 1,
  IMUCAP_CALIBRATION_DONE = 2,
  IMUCAP_CALIBRATION_FAILED = 3
};

typedef struct imucap_calibration {   /* 168 bytes */
  uint8_t step;                       /**< the current or last step, IMUCAP_CALIBRATION_GYRO.. */
  uint8_t phase;                      /**< IMUCAP_CALIBRATION_IDLE.. */
  uint8_t aligned;                    /**< 1: the body has a complete alignment (a pose step succeeded) */
  uint8_t reserved0;
  float progress;                     /**< 0..1 while running */
  char message[IMUCAP_MESSAGE_SIZE];  /**< what to do, or why it failed */
} imucap_calibration;

typedef struct imucap_recording {     /* 440 bytes */
  uint64_t frames;                    /**< frames written */
  uint64_t bytes;                     /**< bytes written */
  uint8_t active;                     /**< 1 while recording */
  uint8_t reserved[7];
  char path[IMUCAP_PATH_SIZE];
  char error[IMUCAP_MESSAGE_SIZE];    /**< the write failure that stopped it, "" when none */
} imucap_recording;

/** One solved frame. Caller-owned: set struct_size (imucap_frame_init) and pass it to imucap_session_poll(). */
typedef struct imucap_frame {
  uint32_t struct_size;               /**< sizeof(imucap_frame), set by the caller */
  uint32_t sequence;                  /**< the suit's sequence number of the frame */
  uint64_t frame_index;               /**< frames solved since connecting; 0: nothing solved yet */
  uint64_t device_time_us;            /**< the suit's clock at the sampling instant, us */
  int64_t time_us;                    /**< session time of the frame (device time since the first frame), us */
  int64_t latency_us;                 /**< from the frame's arrival at the host to its snapshot, us */
  int64_t age_us;                     /**< from the snapshot's publication to this poll, us */
  imucap_vec3 root_m;                 /**< the pelvis joint, world, m */
  uint16_t object_count;              /**< entries used in objects */
  uint16_t reserved0;
  imucap_segment segments[IMUCAP_NODE_COUNT];
  imucap_hand hands[2];               /**< IMUCAP_HAND_LEFT, IMUCAP_HAND_RIGHT */
  imucap_object objects[IMUCAP_MAX_OBJECTS];
  uint32_t reserved1;
  imucap_hardware hardware;
  imucap_calibration calibration;
  imucap_recording recording;
} imucap_frame;

/** Zeroes *frame and sets struct_size. */
IMUCAP_API void imucap_frame_init(imucap_frame* frame);

/* ------------------------------------------------------------------------------------------------ sizes */

/** Struct identifiers for imucap_struct_size(). */
enum {
  IMUCAP_STRUCT_VEC3 = 0,
  IMUCAP_STRUCT_QUAT = 1,
  IMUCAP_STRUCT_SEGMENT = 2,
  IMUCAP_STRUCT_HAND = 3,
  IMUCAP_STRUCT_OBJECT = 4,
  IMUCAP_STRUCT_HARDWARE = 5,
  IMUCAP_STRUCT_CALIBRATION = 6,
  IMUCAP_STRUCT_RECORDING = 7,
  IMUCAP_STRUCT_FRAME = 8,
  IMUCAP_STRUCT_SESSION_CONFIG = 9,
  IMUCAP_STRUCT_SIMULATOR_CONFIG = 10,
  IMUCAP_STRUCT_STATS = 11,
  IMUCAP_STRUCT_LOG_MESSAGE = 12,
  IMUCAP_STRUCT_COUNT = 13
};
/** sizeof the struct in this library, or 0 for an unknown id. Bindings compare it with their own layout. */
IMUCAP_API uint32_t imucap_struct_size(int32_t which);

/* ------------------------------------------------------------------------------------------------ session */

typedef struct imucap_session imucap_session;

/** Log levels (imucap_session_config.log_level, imucap_log_message.level). */
enum {
  IMUCAP_LOG_TRACE = 0,
  IMUCAP_LOG_DEBUG = 1,
  IMUCAP_LOG_INFO = 2,
  IMUCAP_LOG_WARN = 3,
  IMUCAP_LOG_ERROR = 4,
  IMUCAP_LOG_OFF = 5
};

typedef struct imucap_session_config {
  uint32_t struct_size;               /**< sizeof(imucap_session_config) */
  uint16_t sample_rate_hz;            /**< rate to ask the suit for (100, 200, 400, 500, 1000); 0 keeps the suit's */
  uint16_t discovery_port;            /**< UDP port the suit announces on; default 47800 */
  uint32_t find_timeout_ms;           /**< how long connect waits for the suit, ms; default 5000 */
  uint32_t discovery_window_ms;       /**< "auto": how long to listen before choosing, ms; default 1500 */
  float gyro_calibration_s;           /**< IMUCAP_CALIBRATION_GYRO: how long to hold still, s; default 3 */
  float mag_calibration_s;            /**< IMUCAP_CALIBRATION_MAG: how long to collect, s; default 20 */
  float pose_calibration_s;           /**< T-/N-pose: how long to hold the pose, s; default 3 */
  uint8_t reconnect;                  /**< 1: after a lost session, wait for the suit and resume; default 1 */
  uint8_t load_calibration_from_suit; /**< 1: read the calibration stored on the suit when connecting; default 1 */
  uint8_t store_calibration_on_suit;  /**< 1: write finished gyro/mag calibrations to the suit; default 1 */
  uint8_t log_level;                  /**< lines at or above this are queued (IMUCAP_LOG_*); default INFO */
  uint8_t log_to_stderr;              /**< 1: also print them on stderr; default 0 */
  uint8_t reserved[3];
  char bind_address[64];              /**< local address of the discovery socket; default "0.0.0.0" */
} imucap_session_config;

/** Fills *config with the defaults above (struct_size included). */
IMUCAP_API void imucap_session_config_init(imucap_session_config* config);

/** Creates a session (no sockets yet). config NULL: the defaults. Errors: INVALID_ARGUMENT (out NULL, a field out
 *  of range), ABI_MISMATCH, NO_MEMORY. *out is set to NULL on failure. */
IMUCAP_API int32_t imucap_session_create(const imucap_session_config* config, imucap_session** out);
/** Disconnects (stopping a running calibration and recording, which keeps what was written) and frees the
 *  session. NULL is ignored. Must be the last call on the session. */
IMUCAP_API void imucap_session_destroy(imucap_session* session);

/** Finds the suit, claims it and starts streaming; returns once frames flow or with an error. device: "auto" (the
 *  only suit on the LAN), a decimal id, or a 0x-hex id ("0x1A2B3C4D"). Blocks up to find_timeout_ms (plus the
 *  claim). Errors: STATE (already connected), INVALID_ARGUMENT (device text), TIMEOUT (no suit heard), NOT_FOUND
 *  (the id asked for is not there), AMBIGUOUS (several suits for "auto"), IO (sockets), UNSUPPORTED (rate). */
IMUCAP_API int32_t imucap_session_connect(imucap_session* session, const char* device);

/** Options of the built-in simulator (a simulated suit in this process, on the loopback interface). */
/** Suit configurations: which nodes a suit has fitted (docs/body.md), for imucap_simulator_config.configuration. */
enum {
  IMUCAP_CONFIGURATION_FULL = 0,       /**< all 47 nodes */
  IMUCAP_CONFIGURATION_UPPER = 1,      /**< pelvis, chest, head, shoulders, arms and both gloves (41) */
  IMUCAP_CONFIGURATION_LOWER = 2,      /**< pelvis, thighs, shanks and feet (7) */
  IMUCAP_CONFIGURATION_HANDS = 3,      /**< both gloves (32) */
  IMUCAP_CONFIGURATION_LEFT_HAND = 4,  /**< the left glove (16) */
  IMUCAP_CONFIGURATION_RIGHT_HAND = 5  /**< the right glove (16) */
};

typedef struct imucap_simulator_config {
  uint32_t struct_size;               /**< sizeof(imucap_simulator_config) */
  uint16_t sample_rate_hz;            /**< 100, 200, 400, 500 or 1000; default 200 */
  uint16_t configuration;             /**< the nodes fitted, IMUCAP_CONFIGURATION_*; default FULL */
  uint64_t seed;                      /**< every random choice (mounting, noise); default 1 */
  float height_m;                     /**< the simulated performer's height, m (0.5..2.5); default 1.75 */
  /** The performer first holds a still T-pose this long (time for the gyro and T-pose calibration), then blends
   *  into `motion` over 1 s; 0: `motion` from the start. s; default 0. */
  float hold_tpose_s;
  /** "builtin:idle" (default), "builtin:tpose", "builtin:spin", a BVH file's path, or "still" /
   *  "slow-rotation" (independent sensors, no body). */
  char motion[IMUCAP_PATH_SIZE];
} imucap_simulator_config;

/** Fills *config with the defaults above (struct_size included). */
IMUCAP_API void imucap_simulator_config_init(imucap_simulator_config* config);

/** Starts the built-in simulated suit and connects to it (see imucap_session_connect), so that an engine can be
 *  tried without hardware. config NULL: the defaults. Errors as connect, and INVALID_ARGUMENT / NOT_FOUND for a bad
 *  motion (the message names it). */
IMUCAP_API int32_t imucap_session_connect_simulator(imucap_session* session, const imucap_simulator_config* config);

/** Stops streaming, releases the suit (and the simulator). Safe when not connected. */
IMUCAP_API int32_t imucap_session_disconnect(imucap_session* session);

/** Copies the newest solved frame into *out (out->struct_size must be set). Returns 1 when it is newer than the one
 *  the previous poll returned, 0 when it is the same one (or none yet: frame_index 0; or not connected: phase
 *  IMUCAP_LINK_STOPPED), or a negative error (INVALID_ARGUMENT, ABI_MISMATCH, BUSY). Never blocks. */
IMUCAP_API int32_t imucap_session_poll(imucap_session* session, imucap_frame* out);

/** Starts a calibration step (IMUCAP_CALIBRATION_*) before the next frame; its progress and result are in
 *  imucap_frame.calibration. Errors: STATE (not connected), INVALID_ARGUMENT (unknown step), BUSY (a step is
 *  running: wait for it or cancel it). */
IMUCAP_API int32_t imucap_session_calibrate(imucap_session* session, int32_t step);
/** Cancels the running step, if any. Errors: STATE (not connected). */
IMUCAP_API int32_t imucap_session_cancel_calibration(imucap_session* session);

/** A hand's pose from another tracker (a VR controller, a camera), for a hand whose arm carries no sensor
 *  (gloves only, one glove; docs/body.md "Hands without arms"). Such a hand otherwise floats at its configured
 *  place in front of the body; with a tracker pose its wrist (the hand segment's joint) goes to `position_m`
 *  (world ENU x, y, z, metres) and, when `q_world_hand` (w, x, y, z; any non-zero length, normalised here) is not
 *  NULL, the hand takes that orientation and its fingers turn with it, keeping the glove's finger angles relative
 *  to the hand. NULL `q_world_hand`: the glove (or, without one, the neutral rule) keeps turning the hand.
 *  q_world_hand rotates hand-segment vectors into the world; the hand's frame is the body frame (x forward, y left,
 *  z up) when the performer stands in the T-pose, so a left hand held out sideways with the palm down and the
 *  thumb forward has the body's heading rotation. From Unity: the position by imucap_unity_position() (its own
 *  inverse); the orientation by undoing imucap_unity_segment_rotation(): q_world_hand =
 *  imucap_unity_rotation(r * (-90 degrees about Unity's y)) for a Unity world rotation r of the avatar's hand bone
 *  relative to its T-pose (docs/api.md).
 *  A hand whose arm is tracked by the suit stays at the end of its forearm; the pose is kept and used if the
 *  arm has no sensor. Shown in frames by IMUCAP_SEGMENT_TRACKED and IMUCAP_SEGMENT_PLACED on the hand segment.
 *  hand: IMUCAP_HAND_LEFT or IMUCAP_HAND_RIGHT. Does not wait: the pose is applied (and recorded, so a replay
 *  reproduces it) before the next frame; a newer pose for the same hand given before that replaces it, so call it
 *  at the tracker's rate from any thread. Never waits for connect or the other control calls.
 *  Errors: INVALID_ARGUMENT (hand, NULL position_m, a number not finite, the wrist more than 1000 m from the
 *  origin, a zero quaternion), STATE (not connected). */
IMUCAP_API int32_t imucap_session_set_hand_pose(imucap_session* session, int32_t hand, const float position_m[3],
                                                const float q_world_hand[4]);
/** Releases a hand from its tracker pose: it returns to its configured place. Same rules and errors. */
IMUCAP_API int32_t imucap_session_clear_hand_pose(imucap_session* session, int32_t hand);

/** Loads a scene (docs/interact.md: objects, colliders, what can be grabbed), as JSON text or from a file. Before
 *  connecting it is checked and kept for the connection. Errors: INVALID_ARGUMENT (the message says what is wrong),
 *  NOT_FOUND / IO (file). */
IMUCAP_API int32_t imucap_session_load_scene(imucap_session* session, const char* scene_json);
IMUCAP_API int32_t imucap_session_load_scene_file(imucap_session* session, const char* path);

/** Raw recording of everything the suit sends (docs/recording.md) into a new file. Errors: STATE (not connected,
 *  or already recording), IO / INVALID_ARGUMENT (the file exists or cannot be created). */
IMUCAP_API int32_t imucap_session_start_recording(imucap_session* session, const char* path);
/** Flushes and closes the recording. Errors: STATE (none running), IO (a write failed: the message says why; what
 *  was written stays readable). */
IMUCAP_API int32_t imucap_session_stop_recording(imucap_session* session);

typedef struct imucap_stats {
  uint32_t struct_size;               /**< sizeof(imucap_stats) */
  uint32_t reserved0;
  uint64_t frames_solved;
  uint64_t frames_dropped;            /**< the solver fell behind (counted, never silent) */
  uint64_t commands_applied;
  uint64_t calibration_writes;        /**< channels written to the suit */
  uint64_t calibration_write_errors;
  uint64_t frames_received;           /**< link: valid frames delivered */
  uint64_t frames_lost;               /**< link: sequence numbers never received */
  uint64_t crc_errors;
  uint64_t malformed;                 /**< link: datagrams that failed to decode (other than CRC) */
  uint64_t reconnects;
  uint64_t polls;                     /**< imucap_session_poll calls that returned a new frame */
  uint64_t log_lines_dropped;         /**< log lines lost because nobody read them (the queue keeps 256) */
} imucap_stats;

/** Counters of the session (zeros before the first connect; they survive disconnect until the next connect).
 *  out->struct_size must be set. */
IMUCAP_API int32_t imucap_session_stats(imucap_session* session, imucap_stats* out);

typedef struct imucap_log_message {
  uint32_t struct_size;               /**< sizeof(imucap_log_message) */
  int32_t level;                      /**< IMUCAP_LOG_* */
  char component[IMUCAP_LABEL_SIZE];  /**< "link", "session", "sim", ... */
  char text[IMUCAP_LOG_TEXT_SIZE];
} imucap_log_message;

/** Takes the oldest queued log line: 1 when one was copied into *out, 0 when the queue is empty. Never blocks. */
IMUCAP_API int32_t imucap_session_next_log(imucap_session* session, imucap_log_message* out);

/** The detail of the last call on this session that failed, made by the calling thread ("" when none). The text
 *  stays valid until that thread's next failing call on the session, or destroy. NULL session: "". */
IMUCAP_API const char* imucap_last_error_message(imucap_session* session);

/* ------------------------------------------------------------------------------------------------ replay */

typedef struct imucap_replay imucap_replay;

/** Opens a recording for its re-solve, the one `imucap replay` and `imucap export` run (docs/recording.md): the
 *  solver is built from the recording's settings, every recorded command is applied before the frame it preceded
 *  live, and the frames are solved in recorded order, as fast as the solver goes; the same recording gives the
 *  same frames every time. A worker thread solves a few frames ahead of imucap_replay_next(). Errors: NOT_FOUND,
 *  CORRUPT, UNSUPPORTED (the file), INVALID_ARGUMENT (path or out NULL, settings the solver refuses), NO_MEMORY;
 *  message[IMUCAP_MESSAGE_SIZE] (may be NULL) gets the detail ("" on success). *out is NULL on failure. */
IMUCAP_API int32_t imucap_replay_open(const char* path, imucap_replay** out, char* message);
/** Copies the next solved frame into *out (out->struct_size set; age_us is 0, hardware.phase is
 *  IMUCAP_LINK_REPLAY): 1 a frame, 0 the recording has ended. Waits while the worker solves it. A damaged recording
 *  gives the frames of its intact blocks, then IMUCAP_ERROR_CORRUPT instead of 0 (imucap_replay_error() says what
 *  was lost). After the end, every call returns the same end code. Calls on one replay: from one thread at a time. */
IMUCAP_API int32_t imucap_replay_next(imucap_replay* replay, imucap_frame* out);
/** Why the replay's last call failed, or what a damaged recording lost ("" when nothing failed). Valid until the
 *  next call on the replay. NULL: "". */
IMUCAP_API const char* imucap_replay_error(imucap_replay* replay);
/** Stops the worker (a replay may be closed before its end) and frees the replay. NULL is ignored. */
IMUCAP_API void imucap_replay_close(imucap_replay* replay);

/* ----------------------------------------------------------------------------------------------- Gestures */

/** Per-user gesture calibration (docs/interact.md, "Per-user calibration"). `samples_json` holds one person's
 *  labelled hand poses, a few seconds of each gesture: `[{"side": "left"|"right", "label": "grab", "joints":
 *  [26 x [x, y, z]]}, ...]` (metres, OpenXR hand joint order, any frame; label "none" for shapes that must not be
 *  recognised; another label adds that gesture). `base_templates_json` is the model to start from (NULL: the
 *  built-in one). The calibrated templates (JSON text, NUL-terminated) are written into templates_out[capacity];
 *  *length (may be NULL) gets the text's length without the NUL. templates_out may be NULL with capacity 0 to ask
 *  for the length; a capacity of length or less writes nothing and returns IMUCAP_ERROR_INVALID_ARGUMENT with
 *  *length set. On failure, message[IMUCAP_MESSAGE_SIZE] (may be NULL) gets the detail ("" on success). Takes
 *  about a second (the thresholds are chosen again). No session needed; any thread. */
IMUCAP_API int32_t imucap_gesture_calibrate(const char* samples_json, const char* base_templates_json,
                                            char* templates_out, uint32_t capacity, uint32_t* length,
                                            char* message);

/* ------------------------------------------------------------------------------------------------ Unity */

/** ENU (right-handed, z up) to Unity (left-handed, y up) with Unity +x = east, +y = up, +z = north:
 *  (x, y, z) -> (x, z, y). NULL pointers are ignored. */
IMUCAP_API void imucap_unity_position(const imucap_vec3* enu, imucap_vec3* unity);
/** The same change of basis for a rotation between frames that are both converted this way (objects, sensors):
 *  (w, x, y, z) -> (w, -x, -z, -y). */
IMUCAP_API void imucap_unity_rotation(const imucap_quat* enu, imucap_quat* unity);
/** A segment's rotation for a Unity avatar: the rotation, in Unity's world, from the avatar's T-pose facing +z
 *  (north) to the segment's current pose. bone.rotation = result * bone_rotation_in_that_T_pose.
 *  = imucap_unity_rotation(q_world_segment) * (rotation of +90 degrees about Unity's y axis). */
IMUCAP_API void imucap_unity_segment_rotation(const imucap_quat* q_world_segment, imucap_quat* unity);

#ifdef __cplusplus
} /* extern "C" */
#endif

#endif /* IMUCAP_IMUCAP_H */
