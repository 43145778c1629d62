#pragma once
// From sensor orientations to segment orientations (with the rule for segments without a sensor), and forward
// kinematics from segment orientations to joint positions in the world frame.

#include "imucap/body/skeleton.hpp"
#include "imucap/body/topology.hpp"
#include "imucap/core/math.hpp"

#include <array>
#include <optional>

namespace imucap::body {

using SegmentOrientations = std::array<Quat, kNodeCount>;        ///< q_world_segment per node
using PartialOrientations = std::array<std::optional<Quat>, kNodeCount>;

/// The rule for undriven segments (no sensor, or no data this frame): each is held neutral relative to its
/// parent, q_world_segment = q_world_parent * restRelative(neutral_pose, node). An undriven pelvis stands upright
/// facing the chest's heading when the chest is driven, else `pelvis_heading_rad`.
struct UndrivenParams {
  RestPose neutral_pose = RestPose::NPose;  ///< default: arms hang, fingers straight
  double pelvis_heading_rad = 0.5 * kPi;    ///< radians counter-clockwise from east; default north
};

/// Fills in every segment: driven ones from `driven`, the rest by the UndrivenParams rule (in tree order).
SegmentOrientations completeOrientations(const PartialOrientations& driven, const UndrivenParams& params = {});

/// World joint positions of one frame, metres.
struct JointPositions {
  std::array<Vec3, kNodeCount> joint_m{};               ///< each node's joint (proximal end of its segment)
  std::array<std::optional<Vec3>, kNodeCount> end_m{};  ///< free ends: head top, toe tips, fingertips
  Vec3 left_heel_m = Vec3::Zero();
  Vec3 right_heel_m = Vec3::Zero();
  Vec3 left_toe_m = Vec3::Zero();   ///< same point as end_m[LeftFoot]
  Vec3 right_toe_m = Vec3::Zero();

  /// Fingertip of a finger (the distal phalanx's end site).
  const Vec3& fingertip(Side side, Finger finger) const { return *end_m[index(fingerNode(side, finger, 2))]; }
};

/// Optional placement of a glove whose arm is not tracked (gloves-only suits): the hand's joint (wrist) is put at
/// this world position and its fingers follow; the hand's orientation still comes from its segment orientation.
struct HandAnchors {
  std::optional<Vec3> left_wrist_m;
  std::optional<Vec3> right_wrist_m;
};

/// Forward kinematics: pelvis joint (hip-joint centre) at root_m, every joint from its parent by the rotated bone
/// offset: p_child = p_parent + q_world_parent * jointOffset(child).
JointPositions forwardKinematics(const Skeleton& skeleton, const SegmentOrientations& q_world_segment,
                                 const Vec3& root_m, const HandAnchors& anchors = {});

}  // namespace imucap::body
