#pragma once
// Shared by the VMC tests: posed snapshots from our forward kinematics, and a small OSC 1.0 reader written
// independently of the encoder.

#include "imucap/body/kinematics.hpp"
#include "imucap/body/profile.hpp"
#include "imucap/body/skeleton.hpp"
#include "imucap/runtime/vmc.hpp"

#include <gtest/gtest.h>

#include <bit>
#include <cstdint>
#include <map>
#include <span>
#include <stdexcept>
#include <string>
#include <vector>

namespace imucap::runtime::vmc_test {

using body::NodeId;
using body::index;

inline constexpr double kHalfSqrt2 = 0.70710678118654752;

inline body::Skeleton testSkeleton() { return body::Skeleton(body::BodyProfile::fromHeight(1.75).value()); }

inline Quat rotZ(double deg) { return Quat::fromAxisAngle(Vec3::UnitZ(), degToRad(deg)); }
inline Quat rotY(double deg) { return Quat::fromAxisAngle(Vec3::UnitY(), degToRad(deg)); }
inline Quat rotX(double deg) { return Quat::fromAxisAngle(Vec3::UnitX(), degToRad(deg)); }

/// A solved-looking snapshot: `local` rotations (relative to the parent segment, identity = T-pose) composed down
/// the tree under a body facing `heading_deg`, joints by our forward kinematics with the pelvis at `root_m`.
inline Snapshot posedSnapshot(const std::map<NodeId, Quat>& local, double heading_deg = 90.0,
                       const Vec3& root_m = Vec3(0.3, -1.2, 0.95)) {
  const body::Skeleton skeleton = testSkeleton();
  body::SegmentOrientations q{};
  for (const NodeId node : body::nodesInTreeOrder()) {
    const auto parent = body::parentOf(node);
    const Quat base = parent ? q[index(*parent)] : rotZ(heading_deg);
    const auto it = local.find(node);
    q[index(node)] = it == local.end() ? base : base * it->second;
  }
  const body::JointPositions joints = body::forwardKinematics(skeleton, q, root_m);
  Snapshot snapshot;
  snapshot.frame_index = 7;
  snapshot.root_m = root_m;
  for (std::size_t i = 0; i < kNodeCount; ++i) {
    SegmentSnapshot& segment = snapshot.segments[i];
    segment.q_world_segment = q[i];
    segment.joint_m = joints.joint_m[i];
    segment.flags = kSegmentPresent | kSegmentDriven;
    if (joints.end_m[i]) {
      segment.end_m = *joints.end_m[i];
      segment.flags |= kSegmentHasEnd;
    }
  }
  snapshot.hardware.phase = LinkPhase::Streaming;
  snapshot.calibration.aligned = 1;
  return snapshot;
}

/// The snapshot of a suit with only `fitted` driven: the other segments lose kSegmentDriven / kSegmentPresent.
inline Snapshot withOnlyDriven(Snapshot snapshot, const body::NodeMask& fitted) {
  for (std::size_t i = 0; i < kNodeCount; ++i) {
    if (!fitted.test(i)) snapshot.segments[i].flags &= static_cast<std::uint16_t>(~(kSegmentDriven | kSegmentPresent));
  }
  return snapshot;
}

inline const VmcBone& boneNamed(const VmcFrame& frame, std::string_view name) {
  for (const VmcBone& bone : frame.bones) {
    if (bone.name == name) return bone;
  }
  ADD_FAILURE() << "no bone " << name;
  return frame.bones[0];
}

inline VmcFrame frameOf(const Snapshot& snapshot, VmcFrameParams params = {}) {
  VmcFrame frame;
  toVmcFrame(snapshot, params, 1.25f, frame);
  return frame;
}

inline void expectNear(const Vec3& a, const Vec3& b, double tolerance, const std::string& what) {
  EXPECT_LT((a - b).norm(), tolerance) << what << ": (" << a.transpose() << ") vs (" << b.transpose() << ")";
}

// ---- OSC ------------------------------------------------------------------------------------------------------------

/// A minimal OSC 1.0 reader for the checks (strings, int32, float32; bundles without nesting).
struct OscMessage {
  std::string address;
  std::string types;
  std::vector<std::int32_t> ints;
  std::vector<float> floats;
  std::vector<std::string> strings;
};

class OscReader {
 public:
  explicit OscReader(std::span<const std::uint8_t> bytes) : bytes_(bytes) {}
  bool atEnd() const { return pos_ == bytes_.size(); }
  std::size_t pos() const { return pos_; }
  std::uint32_t u32() {
    if (pos_ + 4 > bytes_.size()) throw std::runtime_error("truncated int");
    std::uint32_t v = 0;
    for (int i = 0; i < 4; ++i) v = (v << 8) | bytes_[pos_++];
    return v;
  }
  std::uint64_t u64() {
    const std::uint64_t hi = u32();
    return (hi << 32) | u32();
  }
  std::string str() {
    std::string s;
    while (pos_ < bytes_.size() && bytes_[pos_] != 0) s.push_back(static_cast<char>(bytes_[pos_++]));
    const std::size_t padded = (s.size() / 4 + 1) * 4;
    const std::size_t start = pos_ - s.size();
    if (start + padded > bytes_.size()) throw std::runtime_error("truncated string");
    for (std::size_t i = start + s.size(); i < start + padded; ++i) {
      if (bytes_[i] != 0) throw std::runtime_error("string padding is not NUL");
    }
    pos_ = start + padded;
    return s;
  }
  OscMessage message(std::size_t end) {
    OscMessage m;
    m.address = str();
    m.types = str();
    if (m.types.empty() || m.types[0] != ',') throw std::runtime_error("no type tag string");
    for (char t : m.types.substr(1)) {
      if (t == 'i') m.ints.push_back(static_cast<std::int32_t>(u32()));
      else if (t == 'f') m.floats.push_back(std::bit_cast<float>(u32()));
      else if (t == 's') m.strings.push_back(str());
      else throw std::runtime_error("unexpected type tag");
    }
    if (pos_ != end) throw std::runtime_error("message size does not match its content");
    return m;
  }

 private:
  std::span<const std::uint8_t> bytes_;
  std::size_t pos_ = 0;
};

inline std::vector<OscMessage> readBundle(std::span<const std::uint8_t> datagram) {
  OscReader reader(datagram);
  if (reader.str() != "#bundle") throw std::runtime_error("not a bundle");
  if (reader.u64() != 1) throw std::runtime_error("timetag is not 'immediately'");
  std::vector<OscMessage> messages;
  while (!reader.atEnd()) {
    const std::uint32_t size = reader.u32();
    if (size % 4 != 0) throw std::runtime_error("element size not a multiple of 4");
    messages.push_back(reader.message(reader.pos() + size));
  }
  return messages;
}

}  // namespace imucap::runtime::vmc_test
