#include "frame_convert.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstddef>
#include <cstring>
#include <type_traits>

namespace imucap::capi {
namespace {

// The C structs map 1:1 onto the snapshot (snapshot.hpp); a change on either side must show here.
static_assert(IMUCAP_NODE_COUNT == runtime::kNodeCount);
static_assert(IMUCAP_MAX_OBJECTS == runtime::kMaxObjects);
static_assert(IMUCAP_MAX_HAND_CONTACTS == runtime::kMaxHandContacts);
static_assert(IMUCAP_LABEL_SIZE == runtime::kLabelSize);
static_assert(IMUCAP_MESSAGE_SIZE == runtime::kMessageSize);
static_assert(sizeof(imucap_recording::path) == sizeof(runtime::RecordingSnapshot::path));
static_assert(static_cast<unsigned>(IMUCAP_SEGMENT_PRESENT) == runtime::kSegmentPresent);
static_assert(static_cast<unsigned>(IMUCAP_SEGMENT_DRIVEN) == runtime::kSegmentDriven);
static_assert(static_cast<unsigned>(IMUCAP_SEGMENT_ALIGNED) == runtime::kSegmentAligned);
static_assert(static_cast<unsigned>(IMUCAP_SEGMENT_GYRO_CALIBRATED) == runtime::kSegmentGyroCalibrated);
static_assert(static_cast<unsigned>(IMUCAP_SEGMENT_MAG_CALIBRATED) == runtime::kSegmentMagCalibrated);
static_assert(static_cast<unsigned>(IMUCAP_SEGMENT_MAG_DISTURBED) == runtime::kSegmentMagDisturbed);
static_assert(static_cast<unsigned>(IMUCAP_SEGMENT_AT_REST) == runtime::kSegmentAtRest);
static_assert(static_cast<unsigned>(IMUCAP_SEGMENT_HAS_END) == runtime::kSegmentHasEnd);
static_assert(static_cast<unsigned>(IMUCAP_SEGMENT_PLACED) == runtime::kSegmentPlaced);
static_assert(static_cast<unsigned>(IMUCAP_SEGMENT_TRACKED) == runtime::kSegmentTracked);
static_assert(static_cast<unsigned>(IMUCAP_SEGMENT_STALE) == runtime::kSegmentStale);
static_assert(static_cast<unsigned>(IMUCAP_SEGMENT_LOST) == runtime::kSegmentLost);
static_assert(static_cast<unsigned>(IMUCAP_OBJECT_GRABBABLE) == runtime::kObjectGrabbable);
static_assert(static_cast<unsigned>(IMUCAP_OBJECT_HELD_LEFT) == runtime::kObjectHeldLeft);
static_assert(static_cast<unsigned>(IMUCAP_OBJECT_HELD_RIGHT) == runtime::kObjectHeldRight);
static_assert(static_cast<unsigned>(IMUCAP_OBJECT_TOUCHED) == runtime::kObjectTouched);
static_assert(static_cast<unsigned>(IMUCAP_OBJECT_FALLING) == runtime::kObjectFalling);
static_assert(IMUCAP_LINK_SEARCHING == static_cast<int>(runtime::LinkPhase::Searching));
static_assert(IMUCAP_LINK_STREAMING == static_cast<int>(runtime::LinkPhase::Streaming));
static_assert(IMUCAP_LINK_STOPPED == static_cast<int>(runtime::LinkPhase::Stopped));
static_assert(IMUCAP_LINK_REPLAY == static_cast<int>(runtime::LinkPhase::Replay));
static_assert(IMUCAP_CALIBRATION_GYRO == static_cast<int>(runtime::CalibrationStep::Gyro));
static_assert(IMUCAP_CALIBRATION_MAG == static_cast<int>(runtime::CalibrationStep::Mag));
static_assert(IMUCAP_CALIBRATION_TPOSE == static_cast<int>(runtime::CalibrationStep::TPose));
static_assert(IMUCAP_CALIBRATION_NPOSE == static_cast<int>(runtime::CalibrationStep::NPose));
static_assert(IMUCAP_CALIBRATION_IDLE == static_cast<int>(runtime::CalibrationPhase::Idle));
static_assert(IMUCAP_CALIBRATION_FAILED == static_cast<int>(runtime::CalibrationPhase::Failed));

// The layout the bindings (bindings/unity, bindings/python) copy: sizes and a few offsets that a missed padding
// field would move. api/c/tests also compiles the header as C with -Wpadded: no struct has implicit padding.
static_assert(std::is_standard_layout_v<imucap_frame> && std::is_trivially_copyable_v<imucap_frame>);
static_assert(sizeof(imucap_vec3) == 12 && sizeof(imucap_quat) == 16);
static_assert(sizeof(imucap_segment) == 60);
static_assert(sizeof(imucap_hand) == 88 && offsetof(imucap_hand, palm_m) == 76);
static_assert(sizeof(imucap_object) == 68);
static_assert(sizeof(imucap_hardware) == 88 && offsetof(imucap_hardware, sample_rate_hz) == 76);
static_assert(sizeof(imucap_calibration) == 168);
static_assert(sizeof(imucap_recording) == 440);
static_assert(offsetof(imucap_frame, segments) == 64);
static_assert(offsetof(imucap_frame, hands) == 2884);
static_assert(offsetof(imucap_frame, objects) == 3060);
static_assert(offsetof(imucap_frame, hardware) == 7416);
static_assert(offsetof(imucap_frame, calibration) == 7504);
static_assert(offsetof(imucap_frame, recording) == 7672);
static_assert(sizeof(imucap_frame) == 8112);
static_assert(sizeof(imucap_session_config) == 100);
static_assert(sizeof(imucap_simulator_config) == 280);
static_assert(sizeof(imucap_stats) == 104);
static_assert(sizeof(imucap_log_message) == 296);

imucap_vec3 toC(const Vec3& v) {
  return {static_cast<float>(v.x()), static_cast<float>(v.y()), static_cast<float>(v.z())};
}
imucap_quat toC(const Quat& q) {
  return {static_cast<float>(q.w()), static_cast<float>(q.x()), static_cast<float>(q.y()), static_cast<float>(q.z())};
}

/// Copies a NUL-terminated fixed text field, always terminating the destination.
template <std::size_t N, std::size_t M>
void copyText(char (&dst)[N], const char (&src)[M]) {
  static_assert(N > 0);
  const std::size_t limit = std::min(N - 1, M);
  std::size_t n = 0;
  while (n < limit && src[n] != '\0') ++n;
  std::memcpy(dst, src, n);
  std::memset(dst + n, 0, N - n);
}

std::int64_t microsecondsBetween(SteadyTime from, SteadyTime to) {
  if (from == SteadyTime{} || to == SteadyTime{}) return 0;
  return toMicroseconds(to - from);
}

void toSegment(const runtime::SegmentSnapshot& s, imucap_segment& out) {
  out.q_world_segment = toC(s.q_world_segment);
  out.q_world_sensor = toC(s.q_world_sensor);
  out.joint_m = toC(s.joint_m);
  out.end_m = toC(s.end_m);
  out.flags = s.flags;
  out.health = s.health;
  out.channel = s.channel;
}

void toHand(const runtime::HandSnapshot& h, imucap_hand& out) {
  out.present = h.present;
  out.gesture = h.gesture;
  out.raw_gesture = h.raw_gesture;
  out.contact_count = static_cast<std::uint8_t>(std::min<std::size_t>(h.contact_count, IMUCAP_MAX_HAND_CONTACTS));
  out.confidence = h.confidence;
  copyText(out.gesture_label, h.gesture_label);
  out.holding = h.holding;
  for (std::size_t i = 0; i < IMUCAP_MAX_HAND_CONTACTS; ++i) {
    out.contacts[i] = i < out.contact_count ? h.contacts[i] : std::int16_t{-1};
  }
  out.reserved0 = 0;
  out.palm_m = toC(h.palm_m);
}

void toObject(const runtime::ObjectSnapshot& o, imucap_object& out) {
  copyText(out.id, o.id);
  out.position_m = toC(o.position_m);
  out.q_world_object = toC(o.q_world_object);
  out.bounding_radius_m = o.bounding_radius_m;
  out.flags = o.flags;
  std::memset(out.reserved, 0, sizeof(out.reserved));
}

void toHardware(const runtime::HardwareSnapshot& h, imucap_hardware& out) {
  out.device_id = h.device_id;
  out.frames_received = h.frames_received;
  out.frames_lost = h.frames_lost;
  out.reconnects = h.reconnects;
  copyText(out.device_name, h.device_name);
  out.frame_rate_hz = h.frame_rate_hz;
  out.board_temp_c = h.board_temp_c;
  out.rtt_ms = h.rtt_ms;
  out.sample_rate_hz = h.sample_rate_hz;
  out.phase = static_cast<std::uint8_t>(h.phase);
  out.battery_percent = h.battery_percent;
  out.charging = h.charging;
  out.wifi_rssi_dbm = h.wifi_rssi_dbm;
  out.nodes_ok = h.nodes_ok;
  std::memset(out.reserved, 0, sizeof(out.reserved));
}

void toCalibration(const runtime::CalibrationSnapshot& c, imucap_calibration& out) {
  out.step = static_cast<std::uint8_t>(c.step);
  out.phase = static_cast<std::uint8_t>(c.phase);
  out.aligned = c.aligned;
  out.reserved0 = 0;
  out.progress = c.progress;
  copyText(out.message, c.message);
}

void toRecording(const runtime::RecordingSnapshot& r, imucap_recording& out) {
  out.frames = r.frames;
  out.bytes = r.bytes;
  out.active = r.active;
  std::memset(out.reserved, 0, sizeof(out.reserved));
  copyText(out.path, r.path);
  copyText(out.error, r.error);
}

}  // namespace

void toFrame(const runtime::Snapshot& s, imucap_frame& out) {
  out.sequence = s.sequence;
  out.frame_index = s.frame_index;
  out.device_time_us = s.device_time_us;
  out.time_us = std::isfinite(s.t_s) ? static_cast<std::int64_t>(std::llround(s.t_s * 1e6)) : 0;
  out.latency_us = microsecondsBetween(s.arrived, s.published);
  out.root_m = toC(s.root_m);
  out.object_count = static_cast<std::uint16_t>(std::min<std::size_t>(s.object_count, IMUCAP_MAX_OBJECTS));
  out.reserved0 = 0;
  for (std::size_t i = 0; i < IMUCAP_NODE_COUNT; ++i) toSegment(s.segments[i], out.segments[i]);
  for (std::size_t i = 0; i < 2; ++i) toHand(s.hands[i], out.hands[i]);
  for (std::size_t i = 0; i < IMUCAP_MAX_OBJECTS; ++i) {
    if (i < out.object_count) {
      toObject(s.objects[i], out.objects[i]);
    } else {
      out.objects[i] = imucap_object{};
      out.objects[i].q_world_object.w = 1.0f;
    }
  }
  out.reserved1 = 0;
  toHardware(s.hardware, out.hardware);
  toCalibration(s.calibration, out.calibration);
  toRecording(s.recording, out.recording);
}

void stoppedFrame(imucap_frame& out) {
  const std::uint32_t size = out.struct_size;
  out = imucap_frame{};
  out.struct_size = size;
  for (auto& segment : out.segments) {
    segment.q_world_segment.w = 1.0f;
    segment.q_world_sensor.w = 1.0f;
    segment.channel = -1;
  }
  for (auto& hand : out.hands) {
    hand.gesture = -1;
    hand.raw_gesture = -1;
    hand.holding = -1;
    for (auto& c : hand.contacts) c = -1;
  }
  for (auto& object : out.objects) object.q_world_object.w = 1.0f;
  out.hardware.phase = IMUCAP_LINK_STOPPED;
}

}  // namespace imucap::capi
