#pragma once
// From sensor orientations to segment orientations (with the rule for segments without a sensor), and forward
// kinematics from segment orientations to joint positions in the world frame.

#include "imucap/body/skeleton.hpp"
#include "imucap/body/topology.hpp"
#include "imucap/core/math.hpp"

#include <array>
#include <cstdint>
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

/// Segments whose sensor is fitted but has no data this frame (a dropout, a lost link), and ones whose data has just
/// come back; the runtime keeps them (docs/runtime.md, "Faults").
struct HeldSegments {
  /// The rotation relative to the parent (the pelvis: in the world) of the segment's last driven frame. A segment
  /// that is not driven but has one is held there, so it follows its parent and does not fall to the neutral pose.
  PartialOrientations local{};
  /// A driven segment with a `local` too is on its way back: its orientation turns from parent * local (where it
  /// was held) to the driven one; this is the driven one's weight, 0..1 (1: driven alone).
  std::array<double, kNodeCount> return_weight{};
};

/// As above, with held and returning segments: per segment in tree order, driven (blended with its held pose while
/// it returns), else held relative to its parent, else the UndrivenParams rule.
SegmentOrientations completeOrientations(const PartialOrientations& driven, const HeldSegments& held,
                                         const UndrivenParams& params = {});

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

// ---- Hands without arms (gloves only, one glove; docs/body.md "Hands without arms") --------------------------

/// A hand's pose from another tracker (a VR controller, a camera): where its wrist is (the hand segment's joint),
/// world ENU metres, and optionally how the hand is turned (q_world_hand: the hand segment's frame, which is the
/// body frame x forward, y left, z up when the performer stands in the T-pose).
struct HandPose {
  Vec3 wrist_m = Vec3::Zero();
  std::optional<Quat> q_world_hand;
};

/// Where a glove goes when its arm carries no sensor.
struct HandPlacementParams {
  /// A fixed place for each wrist, world ENU metres ([0] left, [1] right); empty: the default place below.
  std::array<std::optional<Vec3>, 2> wrist_m{};
  /// The default place of the left wrist, from the pelvis joint in the pelvis' heading frame (x forward, y left,
  /// z up), metres; the right wrist mirrors it (y negated). Default: 0.35 m forward, 0.18 m to the side, 0.20 m up
  /// (about elbow height, as if the forearms pointed forward), so it follows the body when the trunk is tracked.
  Vec3 default_offset_m{0.35, 0.18, 0.20};
};

/// How a hand was placed in a frame.
enum class HandPlacement : std::uint8_t {
  Arm,      ///< at the end of its forearm (its arm is tracked, or nothing places it)
  Place,    ///< at its fixed or default place (HandPlacementParams)
  Tracker,  ///< at the tracker's wrist position (HandPose), turned to its orientation when it has one
};

/// What placeHands needs to know about one side ([0] left, [1] right).
struct HandPlacementInput {
  std::array<bool, 2> arm_tracked{};  ///< a sensor of the shoulder, upper arm or forearm has delivered data
  std::array<bool, 2> glove_worn{};   ///< the back-of-hand sensor has delivered data
  std::array<std::optional<HandPose>, 2> trackers{};
};

/// Places the hands whose arm is not tracked, for one frame. Per side, when the arm is tracked: nothing (Arm).
/// Otherwise, with a tracker pose: the wrist goes to its position; with its orientation too, the hand takes that
/// orientation and every phalanx of the glove turns by the same correction q_tracker * q_hand^-1, so the fingers
/// keep their angles relative to the hand (Tracker). Without a tracker, a worn glove's wrist goes to its place: the
/// fixed one, else root_m + Rz(heading of the pelvis) * default offset (Place). Neither: Arm (the undriven rule
/// hangs the hand from the neutral arm). `q` is changed in place; the wrists go into `anchors`.
std::array<HandPlacement, 2> placeHands(const HandPlacementParams& params, const HandPlacementInput& input,
                                        const Vec3& root_m, SegmentOrientations& q, HandAnchors& anchors);

}  // namespace imucap::body
