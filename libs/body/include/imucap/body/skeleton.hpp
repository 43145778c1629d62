#pragma once
// The skeleton: rest geometry from a body profile, the rest poses (T-pose, N-pose), the body frame and headings.
//
// Frames
// - World: ENU, x east, y north, z up (metres).
// - Body frame: x forward, y left, z up. The body's heading is the direction of its forward axis in the world,
//   measured counter-clockwise from east about z (radians): heading pi/2 faces north. q_world_body = Rz(heading).
// - Segment frames: every segment frame coincides with the body frame in the T-pose (standing upright, arms
//   straight out to the sides, palms down, thumbs forward, fingers straight). Bone offsets are therefore plain
//   body-frame vectors of the T-pose, and a segment's orientation is its rotation away from the T-pose.

#include "imucap/body/profile.hpp"
#include "imucap/body/topology.hpp"
#include "imucap/core/math.hpp"

#include <array>
#include <optional>

namespace imucap::body {

enum class RestPose : std::uint8_t {
  TPose,  ///< arms straight out to the sides, palms down
  NPose,  ///< arms hanging straight down by the sides, palms facing the thighs, thumbs forward
};

std::string_view toString(RestPose pose);

/// q_world_body for a body facing `heading_rad` (counter-clockwise from east).
Quat bodyToWorld(double heading_rad);
/// The heading (counter-clockwise from east, in (-pi, pi]) of the x axis of `q_world_frame` projected on the
/// horizontal plane; when that axis is within ~1 deg of vertical, the heading of its y axis minus pi/2.
double headingOf(const Quat& q_world_frame);
/// angle wrapped into (-pi, pi].
double wrapAngle(double angle_rad);

/// Rest geometry of one performer. All vectors are in metres, in the T-pose body frame.
class Skeleton {
 public:
  explicit Skeleton(const BodyProfile& profile);

  const BodyProfile& profile() const { return profile_; }

  /// From the parent's joint to this node's joint, in the parent's segment frame. For the pelvis: the hip-joint
  /// centre above the floor point between the feet, (0, 0, hip height).
  const Vec3& jointOffset(NodeId node) const { return joint_offset_[index(node)]; }
  /// The segment's free end (head top, toe tip, fingertip) from its joint, in its own frame; empty for segments
  /// whose end is a child's joint.
  const std::optional<Vec3>& endOffset(NodeId node) const { return end_offset_[index(node)]; }
  /// Foot contact points from the ankle, in the foot frame: the heel and the toe tip, at the sole.
  Vec3 heelOffset(Side side) const;
  Vec3 toeOffset(Side side) const;

  /// q_body_segment of a rest pose: identity for every segment in the T-pose; in the N-pose the arms, hands and
  /// fingers are turned down by 90 deg about the forward axis.
  static Quat restOrientation(RestPose pose, NodeId node);
  /// Rest orientation of a node relative to its parent: restOrientation(parent)^-1 * restOrientation(node).
  static Quat restRelative(RestPose pose, NodeId node);
  /// The axis of the joint between `node` and its parent when that joint is a hinge, as a unit vector of the
  /// T-pose segment frames (where the parent's and the node's coincide): the knees (node: a shank) about +y (to the
  /// left), the middle and end joints of the index to little fingers (node: their middle or distal phalanx) about
  /// +x (forward). Empty for every other joint (ball joints, the thumb, the knuckles, which also spread).
  static std::optional<Vec3> hingeAxis(NodeId node);

 private:
  BodyProfile profile_;
  std::array<Vec3, kNodeCount> joint_offset_{};
  std::array<std::optional<Vec3>, kNodeCount> end_offset_{};
};

}  // namespace imucap::body
