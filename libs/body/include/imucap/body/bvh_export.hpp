#pragma once
// BVH export of our skeleton: all 47 segments, the joint names animators expect (Mixamo-style names without a
// prefix: Hips, Spine, Head, LeftShoulder, LeftArm, LeftForeArm, LeftHand, LeftHandThumb1..3, LeftHandIndex1..3,
// LeftHandMiddle1..3, LeftHandRing1..3, LeftHandPinky1..3, LeftUpLeg, LeftLeg, LeftFoot, and the Right ones),
// End Sites at the head top, the toe tips and the fingertips, rotation channels Zrotation Xrotation Yrotation,
// root position channels, centimetres. The rest pose in the file is the T-pose.
//
// Frame conversion (BVH is Y-up): the BVH frame has +Y up, +Z the body's forward direction of the export and +X
// its left. For forward heading psi (counter-clockwise from east), a world ENU vector v maps to
// v_bvh = C v with C = B * Rz(-psi), where B takes body axes (x forward, y left, z up) to BVH axes:
// X_bvh = y_body, Y_bvh = z_body, Z_bvh = x_body. With psi = pi/2 (facing north): X = west, Y = up, Z = north.
// A segment's BVH global rotation is G = C * q_world_segment * B^-1, and each joint's channels hold
// G_parent^-1 * G as ZXY Euler angles in degrees.

#include "imucap/body/bvh.hpp"
#include "imucap/body/kinematics.hpp"
#include "imucap/body/skeleton.hpp"

#include <string_view>

namespace imucap::body {

struct BvhExportParams {
  /// World heading (counter-clockwise from east, radians) that becomes the file's +Z (forward). Default north.
  double forward_heading_rad = 0.5 * kPi;
  double frame_time_s = 1.0 / 60.0;
  bool include_fingers = true;  ///< false: the hands end in an End Site, no finger joints
  /// Position channels on both hand joints (before their rotations): where each wrist is relative to its forearm,
  /// for hands placed apart from their arms (gloves without arm sensors, docs/body.md). Their values are the
  /// fixed forearm-to-wrist offset for a hand on its arm. clipOf() can leave them out again.
  bool hand_positions = false;
};

/// The BVH joint name of a node ("Hips", "LeftForeArm", "RightHandPinky2", ...).
std::string_view bvhJointName(NodeId node);

/// Builds clips of our skeleton frame by frame.
class BvhWriter {
 public:
  BvhWriter(const Skeleton& skeleton, BvhExportParams params = {});

  /// Appends one frame: world segment orientations and the pelvis joint position (metres, ENU). With
  /// hand_positions, `joint_m` gives every joint's position (metres, ENU; the hands' and forearms' are used); a
  /// frame without it writes the hands at their fixed offsets.
  void addFrame(const SegmentOrientations& q_world_segment, const Vec3& root_m,
                const std::array<Vec3, kNodeCount>* joint_m = nullptr);

  /// The clip so far (hierarchy in centimetres, frames as added).
  const BvhClip& clip() const { return clip_; }
  /// The clip so far with only the joints of the nodes in `keep` and of their ancestors: every subtree without a
  /// node of `keep` is left out (the root always stays). A joint whose children are all left out ends in an End
  /// Site at its first child's joint (a hand: at its straight middle fingertip), so its bone keeps its length.
  /// `hand_positions` false drops the hands' position channels (when the writer has them).
  BvhClip clipOf(const NodeMask& keep, bool hand_positions = true) const;
  /// The nodes clipOf(keep) writes as joints.
  NodeMask jointsOf(const NodeMask& keep) const;
  /// The BVH joint index of a node (empty for fingers when they are left out).
  std::optional<std::size_t> jointOf(NodeId node) const { return joint_of_[index(node)]; }

  /// World ENU (metres) to BVH (centimetres) for points, and the rotation part.
  Vec3 toBvhPosition_cm(const Vec3& world_m) const;
  Quat toBvhRotation(const Quat& q_world_segment) const;
  /// The inverse of toBvhRotation: BVH global rotation back to q_world_segment.
  Quat fromBvhRotation(const Quat& g_bvh) const;

 private:
  BvhExportParams params_;
  BvhClip clip_;
  std::array<std::optional<std::size_t>, kNodeCount> joint_of_{};
  std::vector<NodeId> node_of_joint_;
  std::array<std::optional<Vec3>, kNodeCount> leaf_end_{};  ///< End Site of a hand without fingers, cm
  Quat c_;  ///< world -> BVH
  Quat b_;  ///< body -> BVH
};

}  // namespace imucap::body
