#include "imucap/body/kinematics.hpp"

namespace imucap::body {

SegmentOrientations completeOrientations(const PartialOrientations& driven, const UndrivenParams& params) {
  SegmentOrientations out{};
  for (const NodeId node : nodesInTreeOrder()) {
    const std::size_t i = index(node);
    if (driven[i]) {
      out[i] = *driven[i];
      continue;
    }
    const auto parent = parentOf(node);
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

}  // namespace imucap::body
