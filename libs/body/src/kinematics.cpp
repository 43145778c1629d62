#include "imucap/body/kinematics.hpp"

#include <algorithm>

namespace imucap::body {

SegmentOrientations completeOrientations(const PartialOrientations& driven, const UndrivenParams& params) {
  return completeOrientations(driven, HeldSegments{}, params);
}

SegmentOrientations completeOrientations(const PartialOrientations& driven, const HeldSegments& held,
                                         const UndrivenParams& params) {
  SegmentOrientations out{};
  for (const NodeId node : nodesInTreeOrder()) {
    const std::size_t i = index(node);
    const auto parent = parentOf(node);
    const auto heldPose = [&] { return parent ? out[index(*parent)] * *held.local[i] : *held.local[i]; };
    if (driven[i]) {
      const double w = held.return_weight[i];
      out[i] = held.local[i] && w < 1.0 ? Quat::slerp(heldPose(), *driven[i], std::max(0.0, w)) : *driven[i];
      continue;
    }
    if (held.local[i]) {
      out[i] = heldPose();
      continue;
    }
    if (!parent) {
      const std::size_t chest = index(NodeId::Chest);
      const double heading = driven[chest] ? headingOf(*driven[chest]) : params.pelvis_heading_rad;
      out[i] = bodyToWorld(heading) * Skeleton::restOrientation(params.neutral_pose, node);
      continue;
    }
    out[i] = out[index(*parent)] * Skeleton::restRelative(params.neutral_pose, node);
  }
  return out;
}

JointPositions forwardKinematics(const Skeleton& skeleton, const SegmentOrientations& q, const Vec3& root_m,
                                 const HandAnchors& anchors) {
  JointPositions out;
  for (const NodeId node : nodesInTreeOrder()) {
    const std::size_t i = index(node);
    const auto parent = parentOf(node);
    if (!parent) {
      out.joint_m[i] = root_m;
    } else if (node == NodeId::LeftHand && anchors.left_wrist_m) {
      out.joint_m[i] = *anchors.left_wrist_m;
    } else if (node == NodeId::RightHand && anchors.right_wrist_m) {
      out.joint_m[i] = *anchors.right_wrist_m;
    } else {
      const std::size_t p = index(*parent);
      out.joint_m[i] = out.joint_m[p] + q[p] * skeleton.jointOffset(node);
    }
    if (const auto& end = skeleton.endOffset(node)) out.end_m[i] = out.joint_m[i] + q[i] * *end;
  }
  const std::size_t lf = index(NodeId::LeftFoot);
  const std::size_t rf = index(NodeId::RightFoot);
  out.left_heel_m = out.joint_m[lf] + q[lf] * skeleton.heelOffset(Side::Left);
  out.right_heel_m = out.joint_m[rf] + q[rf] * skeleton.heelOffset(Side::Right);
  out.left_toe_m = out.joint_m[lf] + q[lf] * skeleton.toeOffset(Side::Left);
  out.right_toe_m = out.joint_m[rf] + q[rf] * skeleton.toeOffset(Side::Right);
  return out;
}

std::array<HandPlacement, 2> placeHands(const HandPlacementParams& params, const HandPlacementInput& input,
                                        const Vec3& root_m, SegmentOrientations& q, HandAnchors& anchors) {
  std::array<HandPlacement, 2> out{HandPlacement::Arm, HandPlacement::Arm};
  constexpr std::array<Side, 2> kSides{Side::Left, Side::Right};
  for (std::size_t h = 0; h < 2; ++h) {
    if (input.arm_tracked[h]) continue;
    const Side side = kSides[h];
    const std::size_t hand = index(handOf(side));
    std::optional<Vec3> wrist_m;
    if (const auto& tracker = input.trackers[h]) {
      wrist_m = tracker->wrist_m;
      if (tracker->q_world_hand) {
        // The same world-frame turn for the hand and its fingers: their rotations relative to it stay as they were.
        const Quat correction = *tracker->q_world_hand * q[hand].inverse();
        q[hand] = *tracker->q_world_hand;
        for (std::size_t f = 0; f < kFingerCount; ++f) {
          for (std::size_t p = 0; p < kPhalanxCount; ++p) {
            const std::size_t n = index(fingerNode(side, static_cast<Finger>(f), p));
            q[n] = correction * q[n];
          }
        }
      }
      out[h] = HandPlacement::Tracker;
    } else if (input.glove_worn[h]) {
      if (params.wrist_m[h]) {
        wrist_m = params.wrist_m[h];
      } else {
        const Vec3 offset(params.default_offset_m.x(),
                          side == Side::Left ? params.default_offset_m.y() : -params.default_offset_m.y(),
                          params.default_offset_m.z());
        wrist_m = root_m + bodyToWorld(headingOf(q[index(NodeId::Pelvis)])) * offset;
      }
      out[h] = HandPlacement::Place;
    }
    if (wrist_m) (side == Side::Left ? anchors.left_wrist_m : anchors.right_wrist_m) = *wrist_m;
  }
  return out;
}

}  // namespace imucap::body
