#pragma once
// The pose snapshot: everything one solved frame tells the outside world (poses, joint positions, gestures,
// contacts, objects, hardware status, calibration and recording state), in fixed-size plain data so that it can be
// copied without allocating, published without locks (SnapshotChannel) and mapped 1:1 onto the C ABI's structs.
//
// Frames: world ENU (x east, y north, z up, metres); q_world_segment as in libs/body (segment frames coincide with
// the body frame x forward, y left, z up in the T-pose).

#include "imucap/body/topology.hpp"
#include "imucap/core/math.hpp"
#include "imucap/core/time.hpp"

#include <array>
#include <cstddef>
#include <cstdint>

namespace imucap::runtime {

inline constexpr std::size_t kNodeCount = body::kNodeCount;
inline constexpr std::size_t kMaxObjects = 64;        ///< scene objects carried by a snapshot
inline constexpr std::size_t kMaxHandContacts = 16;   ///< objects touched per hand
inline constexpr std::size_t kLabelSize = 32;         ///< fixed text fields, NUL-terminated
inline constexpr std::size_t kMessageSize = 160;

/// Per-node flags (bits of SegmentSnapshot::flags).
enum SegmentFlags : std::uint16_t {
  kSegmentPresent = 1u << 0,       ///< the node's sensor delivered a sample in this frame
  kSegmentDriven = 1u << 1,        ///< the pose comes from the sensor (else the undriven rule of libs/body)
  kSegmentAligned = 1u << 2,       ///< the sensor has a sensor-to-segment alignment
  kSegmentGyroCalibrated = 1u << 3,
  kSegmentMagCalibrated = 1u << 4,
  kSegmentMagDisturbed = 1u << 5,  ///< the orientation filter rejects the magnetometer right now
  kSegmentAtRest = 1u << 6,
  kSegmentHasEnd = 1u << 7,        ///< end_m is set (head top, toe tips, fingertips)
  /// A hand whose joint is placed (its arm is not tracked: a configured place or a tracker pose), not at the end
  /// of its forearm.
  kSegmentPlaced = 1u << 8,
  kSegmentTracked = 1u << 9,       ///< a hand that follows a tracker pose (SetHandPose)
  /// The node's sensor has no data right now (a dropout, lost frames, a network cut): the segment is held at its
  /// last rotation on its parent (SolverParams::gaps) ...
  kSegmentStale = 1u << 10,
  kSegmentLost = 1u << 11,         ///< ... and has had none for longer than gaps.lost_after_s (still held)
};

struct SegmentSnapshot {
  Quat q_world_segment;              ///< the segment's orientation
  Quat q_world_sensor;               ///< the fused sensor orientation (identity when there is no sensor)
  Vec3 joint_m = Vec3::Zero();       ///< the segment's joint (proximal end), world
  Vec3 end_m = Vec3::Zero();         ///< the free end when kSegmentHasEnd
  std::uint16_t flags = 0;
  std::uint8_t health = 0;           ///< protocol::NodeHealth of the node's channel (0 Ok)
  std::int8_t channel = -1;          ///< hardware channel carrying the node, -1 none (for display only)
};

/// Gesture classes: the index into the gesture model's labels; the label text is carried too.
struct HandSnapshot {
  std::uint8_t present = 0;          ///< the glove is present and solved
  std::int8_t gesture = -1;          ///< stable gesture class, -1 none
  std::int8_t raw_gesture = -1;      ///< this frame's classification, -1 none
  float confidence = 0.0f;           ///< of raw_gesture, 0..1
  char gesture_label[kLabelSize]{};  ///< label of `gesture`, "" when none
  std::int16_t holding = -1;         ///< object index held, -1 none
  std::uint8_t contact_count = 0;
  std::array<std::int16_t, kMaxHandContacts> contacts{};  ///< object indices touched
  Vec3 palm_m = Vec3::Zero();        ///< palm centre, world
};

enum ObjectFlags : std::uint8_t {
  kObjectGrabbable = 1u << 0,
  kObjectHeldLeft = 1u << 1,
  kObjectHeldRight = 1u << 2,
  kObjectTouched = 1u << 3,   ///< at least one hand touches it
  kObjectFalling = 1u << 4,
};

struct ObjectSnapshot {
  char id[kLabelSize]{};
  Vec3 position_m = Vec3::Zero();
  Quat q_world_object;
  float bounding_radius_m = 0.0f;  ///< radius of a sphere around the object's sphere set (display)
  std::uint8_t flags = 0;
};

/// The link and the suit, as of this frame.
enum class LinkPhase : std::uint8_t { Searching, Claiming, Connected, Streaming, Reconnecting, Stopped, Failed, Replay };

struct HardwareSnapshot {
  LinkPhase phase = LinkPhase::Stopped;
  std::uint64_t device_id = 0;
  char device_name[kLabelSize]{};
  std::uint16_t sample_rate_hz = 0;
  float frame_rate_hz = 0.0f;        ///< measured
  std::uint8_t battery_percent = 0;
  std::uint8_t charging = 0;
  float board_temp_c = 0.0f;
  std::int8_t wifi_rssi_dbm = 0;
  float rtt_ms = 0.0f;
  std::uint64_t frames_received = 0;
  std::uint64_t frames_lost = 0;
  std::uint64_t reconnects = 0;
  std::uint8_t nodes_ok = 0;
};

enum class CalibrationStep : std::uint8_t {
  Gyro,       ///< hold every sensor still: gyro bias (a few seconds)
  Mag,        ///< turn every sensor through many directions: hard/soft iron (about 20 s)
  TPose,      ///< hold a T-pose: sensor-to-segment alignment
  NPose,      ///< hold an N-pose: sensor-to-segment alignment
};
enum class CalibrationPhase : std::uint8_t { Idle, Running, Done, Failed };

struct CalibrationSnapshot {
  CalibrationStep step = CalibrationStep::Gyro;  ///< the current or last step
  CalibrationPhase phase = CalibrationPhase::Idle;
  float progress = 0.0f;                 ///< 0..1 while Running
  char message[kMessageSize]{};          ///< what to do, or why it failed
  std::uint8_t aligned = 0;              ///< the body has a complete alignment (a pose step succeeded)
};

struct RecordingSnapshot {
  std::uint8_t active = 0;
  std::uint64_t frames = 0;
  std::uint64_t bytes = 0;
  char path[256]{};
  char error[kMessageSize]{};            ///< the last write failure, "" when none
};

struct Snapshot {
  std::uint64_t frame_index = 0;     ///< solved frames since the session began (0: nothing solved yet)
  std::uint32_t sequence = 0;        ///< the suit's sequence number of the frame
  std::uint64_t device_time_us = 0;  ///< the suit's clock at the sampling instant
  double t_s = 0.0;                  ///< session time of the frame (device time since the first frame), s
  SteadyTime arrived{};              ///< when the frame reached the host (link handler)
  SteadyTime published{};            ///< when this snapshot was published
  Vec3 root_m = Vec3::Zero();        ///< the pelvis joint, world
  std::array<SegmentSnapshot, kNodeCount> segments{};
  std::array<HandSnapshot, 2> hands{};  ///< [0] left, [1] right
  std::uint16_t object_count = 0;
  std::array<ObjectSnapshot, kMaxObjects> objects{};
  HardwareSnapshot hardware;
  CalibrationSnapshot calibration;
  RecordingSnapshot recording;
};

}  // namespace imucap::runtime
