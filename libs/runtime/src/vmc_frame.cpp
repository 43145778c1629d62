// Snapshot -> VMC frame: our segments as Unity HumanBodyBones with local positions and rotations in Unity's
// left-handed y-up frame (docs/vmc.md, "Frames").

#include "imucap/runtime/vmc.hpp"

#include "imucap/body/topology.hpp"

#include <optional>

namespace imucap::runtime {
namespace {

using body::NodeId;

/// Where a Unity bone's pivot and orientation come from.
enum class Source : std::uint8_t {
  Node,   ///< one of our segments: its joint and orientation
  Chest,  ///< Unity Chest: kChestFraction of the way up our chest segment, with the chest's orientation
  Head,   ///< Unity Head: kNeckFraction of the way from the neck base to the head top, the head's orientation
};

/// Unity Chest sits this far from our chest joint towards the neck base (a fraction of the chest segment).
constexpr double kChestFraction = 0.4;
/// Unity Head (the skull base) sits this far from the neck base towards the head top (a fraction of our head
/// segment, which spans neck and head).
constexpr double kNeckFraction = 0.3;

struct BoneSpec {
  std::string_view name;
  Source source = Source::Node;
  NodeId node = NodeId::Pelvis;  ///< Source::Node; for Chest/Head the segment whose orientation they carry
  int parent = -1;               ///< index into kBones of the Unity parent; -1 for Hips (child of the root)
};

constexpr BoneSpec node(std::string_view name, NodeId id, int parent) { return {name, Source::Node, id, parent}; }

// Indices of the bones that others hang from.
constexpr int kHips = 0, kSpine = 1, kChest = 2, kNeck = 3;
constexpr int kLeftLowerArm = 7, kLeftHand = 8, kRightLowerArm = 11, kRightHand = 12;
constexpr int kLeftFingers = 19, kRightFingers = 34;

constexpr BoneSpec finger(std::string_view name, NodeId id, int hand, int first, int phalanx) {
  return node(name, id, phalanx == 0 ? hand : first + phalanx - 1);
}

constexpr std::array<BoneSpec, kVmcBoneCount> kBones{{
    node("Hips", NodeId::Pelvis, -1),
    node("Spine", NodeId::Chest, kHips),
    {"Chest", Source::Chest, NodeId::Chest, kSpine},
    node("Neck", NodeId::Head, kChest),
    {"Head", Source::Head, NodeId::Head, kNeck},
    node("LeftShoulder", NodeId::LeftShoulder, kChest),
    node("LeftUpperArm", NodeId::LeftUpperArm, 5),
    node("LeftLowerArm", NodeId::LeftForearm, 6),
    node("LeftHand", NodeId::LeftHand, kLeftLowerArm),
    node("RightShoulder", NodeId::RightShoulder, kChest),
    node("RightUpperArm", NodeId::RightUpperArm, 9),
    node("RightLowerArm", NodeId::RightForearm, 10),
    node("RightHand", NodeId::RightHand, kRightLowerArm),
    node("LeftUpperLeg", NodeId::LeftThigh, kHips),
    node("LeftLowerLeg", NodeId::LeftShank, 13),
    node("LeftFoot", NodeId::LeftFoot, 14),
    node("RightUpperLeg", NodeId::RightThigh, kHips),
    node("RightLowerLeg", NodeId::RightShank, 16),
    node("RightFoot", NodeId::RightFoot, 17),
    // Left fingers (19..33): our thumb metacarpal is Unity's ThumbProximal.
    finger("LeftThumbProximal", NodeId::LeftThumbMetacarpal, kLeftHand, 19, 0),
    finger("LeftThumbIntermediate", NodeId::LeftThumbProximal, kLeftHand, 19, 1),
    finger("LeftThumbDistal", NodeId::LeftThumbDistal, kLeftHand, 19, 2),
    finger("LeftIndexProximal", NodeId::LeftIndexProximal, kLeftHand, 22, 0),
    finger("LeftIndexIntermediate", NodeId::LeftIndexMiddle, kLeftHand, 22, 1),
    finger("LeftIndexDistal", NodeId::LeftIndexDistal, kLeftHand, 22, 2),
    finger("LeftMiddleProximal", NodeId::LeftMiddleProximal, kLeftHand, 25, 0),
    finger("LeftMiddleIntermediate", NodeId::LeftMiddleMiddle, kLeftHand, 25, 1),
    finger("LeftMiddleDistal", NodeId::LeftMiddleDistal, kLeftHand, 25, 2),
    finger("LeftRingProximal", NodeId::LeftRingProximal, kLeftHand, 28, 0),
    finger("LeftRingIntermediate", NodeId::LeftRingMiddle, kLeftHand, 28, 1),
    finger("LeftRingDistal", NodeId::LeftRingDistal, kLeftHand, 28, 2),
    finger("LeftLittleProximal", NodeId::LeftLittleProximal, kLeftHand, 31, 0),
    finger("LeftLittleIntermediate", NodeId::LeftLittleMiddle, kLeftHand, 31, 1),
    finger("LeftLittleDistal", NodeId::LeftLittleDistal, kLeftHand, 31, 2),
    // Right fingers (34..48).
    finger("RightThumbProximal", NodeId::RightThumbMetacarpal, kRightHand, 34, 0),
    finger("RightThumbIntermediate", NodeId::RightThumbProximal, kRightHand, 34, 1),
    finger("RightThumbDistal", NodeId::RightThumbDistal, kRightHand, 34, 2),
    finger("RightIndexProximal", NodeId::RightIndexProximal, kRightHand, 37, 0),
    finger("RightIndexIntermediate", NodeId::RightIndexMiddle, kRightHand, 37, 1),
    finger("RightIndexDistal", NodeId::RightIndexDistal, kRightHand, 37, 2),
    finger("RightMiddleProximal", NodeId::RightMiddleProximal, kRightHand, 40, 0),
    finger("RightMiddleIntermediate", NodeId::RightMiddleMiddle, kRightHand, 40, 1),
    finger("RightMiddleDistal", NodeId::RightMiddleDistal, kRightHand, 40, 2),
    finger("RightRingProximal", NodeId::RightRingProximal, kRightHand, 43, 0),
    finger("RightRingIntermediate", NodeId::RightRingMiddle, kRightHand, 43, 1),
    finger("RightRingDistal", NodeId::RightRingDistal, kRightHand, 43, 2),
    finger("RightLittleProximal", NodeId::RightLittleProximal, kRightHand, 46, 0),
    finger("RightLittleIntermediate", NodeId::RightLittleMiddle, kRightHand, 46, 1),
    finger("RightLittleDistal", NodeId::RightLittleDistal, kRightHand, 46, 2),
}};

static_assert(kBones[kLeftFingers].name == "LeftThumbProximal" && kBones[kRightFingers].name == "RightThumbProximal");
static_assert(kBones[kLeftLowerArm].name == "LeftLowerArm" && kBones[kRightHand].name == "RightHand");

constexpr std::array<std::string_view, kVmcBoneCount> namesOf(const std::array<BoneSpec, kVmcBoneCount>& bones) {
  std::array<std::string_view, kVmcBoneCount> names{};
  for (std::size_t i = 0; i < kVmcBoneCount; ++i) names[i] = bones[i].name;
  return names;
}
constexpr std::array<std::string_view, kVmcBoneCount> kBoneNames = namesOf(kBones);

/// The world pivot of a bone.
Vec3 pivotOf(const BoneSpec& bone, const Snapshot& snapshot) {
  const SegmentSnapshot& segment = snapshot.segments[body::index(bone.node)];
  switch (bone.source) {
    case Source::Node: return segment.joint_m;
    case Source::Chest: {
      const Vec3& neck_base = snapshot.segments[body::index(NodeId::Head)].joint_m;
      return segment.joint_m + kChestFraction * (neck_base - segment.joint_m);
    }
    case Source::Head:
      if ((segment.flags & kSegmentHasEnd) == 0) return segment.joint_m;
      return segment.joint_m + kNeckFraction * (segment.end_m - segment.joint_m);
  }
  return segment.joint_m;
}

std::int32_t calibrationStateOf(const CalibrationSnapshot& calibration) {
  const bool pose_step = calibration.step == CalibrationStep::TPose || calibration.step == CalibrationStep::NPose;
  if (calibration.phase == CalibrationPhase::Running && pose_step) return 2;  // Calibrating
  if (calibration.aligned != 0) return 3;                                      // Calibrated
  return 0;                                                                    // Uncalibrated
}

}  // namespace

Vec3 unityFromSegment(const Vec3& v_segment) { return {-v_segment.y(), v_segment.z(), v_segment.x()}; }

Quat unityFromSegment(const Quat& q_segment) {
  // M R M^T for the reflection M = (x, y, z) -> (-y, z, x): the vector part maps by -M (a proper rotation).
  const double sign = q_segment.w() < 0.0 ? -1.0 : 1.0;
  return {sign * q_segment.w(), sign * q_segment.y(), -sign * q_segment.z(), -sign * q_segment.x()};
}

Vec3 unityFromWorld(const Vec3& p_world, double forward_heading_rad) {
  // Rz(-heading) turns the forward heading onto +x, then the segment-frame mapping applies (x forward -> +Z).
  return unityFromSegment(Vec3(Quat::fromAxisAngle(Vec3::UnitZ(), -forward_heading_rad) * p_world));
}

std::span<const std::string_view, kVmcBoneCount> vmcBoneNames() { return kBoneNames; }

Result<VmcUndriven> parseVmcUndriven(std::string_view text) {
  if (text == "send") return VmcUndriven::Send;
  if (text == "omit") return VmcUndriven::Omit;
  return makeError(ErrorCode::InvalidArgument,
                   "undriven VMC bones: '" + std::string(text) + "' is not one of send, omit");
}

void toVmcFrame(const Snapshot& snapshot, const VmcFrameParams& params, float time_s, VmcFrame& out) {
  out.loaded = snapshot.frame_index > 0 ? 1 : 0;
  out.calibration_state = calibrationStateOf(snapshot.calibration);
  out.calibration_mode = 0;
  const LinkPhase phase = snapshot.hardware.phase;
  out.tracking = phase == LinkPhase::Streaming || phase == LinkPhase::Replay ? 1 : 0;
  out.time_s = time_s;
  out.root_position = Vec3::Zero();
  out.root_rotation = Quat::identity();
  out.omit_undriven = params.undriven == VmcUndriven::Omit;

  const Quat q_heading = Quat::fromAxisAngle(Vec3::UnitZ(), -params.forward_heading_rad);
  std::array<Vec3, kVmcBoneCount> pivot_m{};
  for (std::size_t i = 0; i < kVmcBoneCount; ++i) {
    const BoneSpec& spec = kBones[i];
    VmcBone& bone = out.bones[i];
    bone.name = spec.name;
    pivot_m[i] = pivotOf(spec, snapshot);
    const SegmentSnapshot& segment = snapshot.segments[body::index(spec.node)];
    bone.driven = (segment.flags & (kSegmentDriven | kSegmentTracked)) != 0;
    const Quat& q_world_bone = segment.q_world_segment;
    if (spec.parent < 0) {
      // Hips: relative to the root, which is the Unity world origin unrotated.
      bone.position = unityFromWorld(pivot_m[i], params.forward_heading_rad);
      bone.rotation = unityFromSegment(q_heading * q_world_bone);
      continue;
    }
    const auto parent = static_cast<std::size_t>(spec.parent);
    const Quat& q_world_parent = snapshot.segments[body::index(kBones[parent].node)].q_world_segment;
    bone.position = unityFromSegment(Vec3(q_world_parent.inverse() * Vec3(pivot_m[i] - pivot_m[parent])));
    bone.rotation = unityFromSegment(q_world_parent.inverse() * q_world_bone);
  }
}

}  // namespace imucap::runtime
