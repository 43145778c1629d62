#pragma once
// One hand as joint positions, whatever the source: the solved skeleton (libs/body) or 26 OpenXR hand joints
// (XR_EXT_hand_tracking) from another device. Every feature, collider and hand frame is computed from this.

#include "imucap/body/kinematics.hpp"
#include "imucap/body/topology.hpp"
#include "imucap/core/math.hpp"
#include "imucap/core/result.hpp"

#include <array>
#include <string_view>
#include <vector>

namespace imucap::interact {

using body::Finger;
using body::Side;

/// Joint positions of one hand, metres, in any one frame (the world frame when it comes from the body).
/// point[f][0] is the finger's root (thumb: carpometacarpal joint, other fingers: metacarpophalangeal joint),
/// [1] and [2] the next two joints (thumb: MCP, IP; fingers: PIP, DIP), [3] the fingertip.
struct HandJoints {
  Side side = Side::Left;
  Vec3 wrist_m = Vec3::Zero();
  std::array<std::array<Vec3, 4>, body::kFingerCount> point_m{};

  const Vec3& root(Finger f) const { return point_m[static_cast<std::size_t>(f)][0]; }
  const Vec3& tip(Finger f) const { return point_m[static_cast<std::size_t>(f)][3]; }
  /// Palm centre: halfway between the wrist and the mean of the four knuckles (MCP joints).
  Vec3 palmCentre() const;
  /// Hand size (the hand length): wrist to middle knuckle plus the middle finger's three bone lengths. It does
  /// not change with the pose, so it normalises the features of any pose.
  double size_m() const;
  /// True when every coordinate is finite.
  bool isFinite() const;
};

/// A rigid frame of the hand built from its joints: origin at the wrist, x along the hand (wrist to the middle
/// knuckle), z out of the back of the hand, y completing a right-handed frame. The same rule for every source.
struct HandFrame {
  Vec3 origin_m = Vec3::Zero();
  Quat q_world_hand;
};
HandFrame handFrame(const HandJoints& hand);

/// The hand of `side` from forward kinematics.
HandJoints handFromBody(const body::JointPositions& joints, Side side);

/// Number of joints of the OpenXR hand layout.
inline constexpr std::size_t kOpenXrJointCount = 26;
/// The hand from the 26 OpenXR joints (palm, wrist, thumb metacarpal/proximal/distal/tip, index metacarpal/
/// proximal/intermediate/distal/tip, middle, ring, little likewise). The metacarpal joints of the four fingers and
/// the palm joint are not used.
HandJoints handFromOpenXr(const std::array<Vec3, kOpenXrJointCount>& joints, Side side);
/// The 26 OpenXR joints of a hand (inverse of handFromOpenXr; palm = palmCentre(), finger metacarpal joints
/// placed a fifth of the way from the wrist to the knuckle).
std::array<Vec3, kOpenXrJointCount> toOpenXr(const HandJoints& hand);

/// Parses `[{"side": "left"|"right", "joints": [[x, y, z], ... 26 ...]}, ...]` (metres, any frame). An optional
/// "label" string per pose is returned in `labels` (empty string when absent). Errors name the pose and field.
struct OpenXrPoses {
  std::vector<HandJoints> hands;
  std::vector<std::string> labels;
};
Result<OpenXrPoses> parseOpenXrPoses(std::string_view json);
/// Writes poses in the same format (with "label" when labels is not empty).
std::string formatOpenXrPoses(const std::vector<HandJoints>& hands, const std::vector<std::string>& labels = {});

}  // namespace imucap::interact
