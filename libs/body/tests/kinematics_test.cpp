#include "imucap/body/floor_contact.hpp"
#include "imucap/body/kinematics.hpp"
#include "imucap/body/skeleton.hpp"

#include <gtest/gtest.h>

using namespace imucap;
using namespace imucap::body;

namespace {

BodyProfile profile175() { return BodyProfile::fromHeight(1.75).value(); }

SegmentOrientations allAt(const Quat& q) {
  SegmentOrientations s{};
  s.fill(q);
  return s;
}

void expectNear(const Vec3& a, const Vec3& b, double tol = 1e-12) {
  EXPECT_NEAR((a - b).norm(), 0.0, tol) << "got " << a.transpose() << ", want " << b.transpose();
}

const Quat kNorth = bodyToWorld(0.5 * kPi);

}  // namespace

TEST(Skeleton, TPoseGeometry) {
  const BodyProfile p = profile175();
  const Skeleton s(p);
  const auto j = forwardKinematics(s, allAt(Quat::identity()), Vec3(0, 0, p.hipHeight_m()));
  // Facing east (heading 0), upright: the left side is +y.
  expectNear(j.joint_m[index(NodeId::Head)], Vec3(0, 0, p.hipHeight_m() + p.pelvis_length_m + p.chest_length_m));
  expectNear(*j.end_m[index(NodeId::Head)], Vec3(0, 0, p.height_m), 1e-12);
  expectNear(j.joint_m[index(NodeId::LeftUpperArm)],
             Vec3(0, 0.5 * p.shoulder_width_m, p.hipHeight_m() + p.pelvis_length_m + p.chest_length_m));
  EXPECT_NEAR(j.left_heel_m.z(), 0.0, 1e-12) << "standing on the floor";
  EXPECT_NEAR(j.right_toe_m.z(), 0.0, 1e-12);
  EXPECT_NEAR(j.right_toe_m.x() - j.right_heel_m.x(), p.foot_length_m, 1e-12);
  // Fingertips: the middle finger reaches one hand length beyond the wrist, along the arm.
  const Vec3 wrist = j.joint_m[index(NodeId::LeftHand)];
  EXPECT_NEAR(j.fingertip(Side::Left, Finger::Middle).y() - wrist.y(), p.left_hand.length_m, 1e-12);
  EXPECT_NEAR(wrist.y() - j.fingertip(Side::Right, Finger::Middle).y(),
              2 * wrist.y() + p.right_hand.length_m, 1e-12);
  EXPECT_GT(j.fingertip(Side::Left, Finger::Thumb).x(), wrist.x() + 0.03) << "thumbs point forward";
}

TEST(ForwardKinematics, HandComputedPoses) {
  const BodyProfile p = profile175();
  const Skeleton s(p);
  const Vec3 root(1.0, 2.0, 0.9);
  const double shoulder_z = p.pelvis_length_m + p.chest_length_m;

  // Facing north, T-pose: the left arm points west (-x).
  auto q = allAt(kNorth);
  auto j = forwardKinematics(s, q, root);
  expectNear(j.joint_m[index(NodeId::LeftHand)],
             root + Vec3(-(0.5 * p.shoulder_width_m + p.upper_arm_length_m + p.forearm_length_m), 0, shoulder_z));

  // Left elbow bent 90 deg so that the forearm points forward (north): q_body_forearm = Rz(-90 deg).
  q[index(NodeId::LeftForearm)] = kNorth * Quat::fromAxisAngle(Vec3::UnitZ(), -0.5 * kPi);
  j = forwardKinematics(s, q, root);
  const Vec3 elbow = root + Vec3(-(0.5 * p.shoulder_width_m + p.upper_arm_length_m), 0, shoulder_z);
  expectNear(j.joint_m[index(NodeId::LeftForearm)], elbow);
  expectNear(j.joint_m[index(NodeId::LeftHand)], elbow + Vec3(0, p.forearm_length_m, 0));

  // Right thigh raised 90 deg forward (as when sitting): the knee is one thigh length north of the hip.
  q[index(NodeId::RightThigh)] = kNorth * Quat::fromAxisAngle(Vec3::UnitY(), -0.5 * kPi);
  j = forwardKinematics(s, q, root);
  const Vec3 right_hip = root + Vec3(0.5 * p.hip_width_m, 0, 0);  // facing north, right is east
  expectNear(j.joint_m[index(NodeId::RightThigh)], right_hip);
  expectNear(j.joint_m[index(NodeId::RightShank)], right_hip + Vec3(0, p.thigh_length_m, 0));
  // The shank still hangs straight down from the knee (its own orientation is still the rest one).
  expectNear(j.joint_m[index(NodeId::RightFoot)], right_hip + Vec3(0, p.thigh_length_m, -p.shank_length_m));

  // A curled index finger: each phalanx flexed 90 deg more than its parent about the flexion axis (forward, +x in
  // the body frame for the left hand, facing east).
  q = allAt(Quat::identity());
  const Quat flex = Quat::fromAxisAngle(Vec3::UnitX(), -0.5 * kPi);  // +y (along) -> -z (palmar)
  q[index(NodeId::LeftIndexMiddle)] = flex;
  j = forwardKinematics(s, q, Vec3::Zero());
  const Vec3 pip = j.joint_m[index(NodeId::LeftIndexMiddle)];
  expectNear(j.joint_m[index(NodeId::LeftIndexDistal)], pip + Vec3(0, 0, -p.left_hand.phalanx_m[1][1]));
}

TEST(ForwardKinematics, HandAnchorsPlaceFloatingGloves) {
  const Skeleton s(profile175());
  HandAnchors anchors;
  anchors.right_wrist_m = Vec3(0.3, -0.2, 1.1);
  const auto j = forwardKinematics(s, allAt(Quat::identity()), Vec3::Zero(), anchors);
  expectNear(j.joint_m[index(NodeId::RightHand)], *anchors.right_wrist_m);
  EXPECT_NEAR((j.fingertip(Side::Right, Finger::Middle) - *anchors.right_wrist_m).norm(),
              s.profile().right_hand.length_m, 1e-12);
}

TEST(HandPlacement, GlovesWithoutArmsGoToTheirPlaceOrTheTrackersPose) {
  const Skeleton s(profile175());
  // Gloves only: the body stands neutral facing north, the gloves are turned by their sensors.
  PartialOrientations driven{};
  const Quat left_hand = Quat::fromAxisAngle(Vec3(1, 2, 3), 0.7);
  driven[index(NodeId::LeftHand)] = left_hand;
  driven[index(NodeId::LeftIndexMiddle)] = left_hand * Quat::fromAxisAngle(Vec3::UnitX(), -0.6);
  driven[index(NodeId::RightHand)] = Quat::fromAxisAngle(Vec3(0, 1, 0), -0.4);
  SegmentOrientations q = completeOrientations(driven);
  const Vec3 root(0.5, -1.0, 0.93);
  HandPlacementParams params;
  params.wrist_m[1] = Vec3(0.2, 0.4, 1.2);  // the right wrist at a fixed place, the left at the default one
  HandPlacementInput input;
  input.glove_worn = {true, true};
  HandAnchors anchors;
  const SegmentOrientations before = q;
  const auto placed = placeHands(params, input, root, q, anchors);
  EXPECT_EQ(placed[0], HandPlacement::Place);
  EXPECT_EQ(placed[1], HandPlacement::Place);
  // Facing north, the left side is west (-x): 0.35 m north, 0.18 m west, 0.20 m up from the pelvis joint.
  ASSERT_TRUE(anchors.left_wrist_m);
  expectNear(*anchors.left_wrist_m, root + Vec3(-0.18, 0.35, 0.20), 1e-12);
  ASSERT_TRUE(anchors.right_wrist_m);
  expectNear(*anchors.right_wrist_m, Vec3(0.2, 0.4, 1.2));
  for (std::size_t n = 0; n < kNodeCount; ++n) EXPECT_TRUE(q[n].isApprox(before[n], 0.0)) << n;  // orientations kept

  // A tracker pose with an orientation: the wrist at its position, the hand turned to it, the fingers along.
  HandPose tracker;
  tracker.wrist_m = Vec3(-0.1, 0.6, 1.4);
  tracker.q_world_hand = Quat::fromAxisAngle(Vec3(0, 0, 1), 1.2) * Quat::fromAxisAngle(Vec3(1, 0, 0), 0.3);
  input.trackers[0] = tracker;
  HandAnchors tracked_anchors;
  q = before;
  const auto tracked = placeHands(params, input, root, q, tracked_anchors);
  EXPECT_EQ(tracked[0], HandPlacement::Tracker);
  EXPECT_EQ(tracked[1], HandPlacement::Place);
  expectNear(*tracked_anchors.left_wrist_m, tracker.wrist_m);
  const std::size_t lh = index(NodeId::LeftHand);
  EXPECT_TRUE(q[lh].isApprox(*tracker.q_world_hand, 1e-12));
  for (std::size_t f = 0; f < kFingerCount; ++f) {
    for (std::size_t p = 0; p < kPhalanxCount; ++p) {
      const std::size_t n = index(fingerNode(Side::Left, static_cast<Finger>(f), p));
      const std::size_t parent = index(*parentOf(nodeAt(n)));
      EXPECT_TRUE((q[parent].inverse() * q[n]).isApprox(before[parent].inverse() * before[n], 1e-12)) << n;
    }
  }
  const std::size_t rh = index(NodeId::RightHand);
  EXPECT_TRUE(q[rh].isApprox(before[rh], 0.0)) << "the other hand is not touched";
  const auto joints = forwardKinematics(s, q, root, tracked_anchors);
  expectNear(joints.joint_m[lh], tracker.wrist_m);
  EXPECT_NEAR((joints.fingertip(Side::Left, Finger::Middle) - tracker.wrist_m).norm(),
              (forwardKinematics(s, before, root, anchors).fingertip(Side::Left, Finger::Middle) -
               *anchors.left_wrist_m).norm(),
              1e-12)
      << "the hand keeps its shape";

  // A tracked arm keeps its hand at the end of the forearm, tracker or not; no glove and no tracker: the arm.
  input.arm_tracked = {true, false};
  input.glove_worn = {true, false};
  input.trackers = {};
  input.trackers[0] = tracker;
  HandAnchors none;
  q = before;
  const auto arm = placeHands(params, input, root, q, none);
  EXPECT_EQ(arm[0], HandPlacement::Arm);
  EXPECT_EQ(arm[1], HandPlacement::Arm);
  EXPECT_FALSE(none.left_wrist_m);
  EXPECT_FALSE(none.right_wrist_m);
  EXPECT_TRUE(q[lh].isApprox(before[lh], 0.0));
}

TEST(Undriven, SegmentsWithoutSensorFollowTheirParentNeutrally) {
  PartialOrientations driven{};
  const Quat chest = bodyToWorld(0.3) * Quat::fromAxisAngle(Vec3::UnitY(), 0.2);  // bent forward, heading 0.3
  driven[index(NodeId::Chest)] = chest;
  const Quat hand = Quat::fromAxisAngle(Vec3(1, 2, 3), 0.7);
  driven[index(NodeId::LeftHand)] = hand;
  const auto q = completeOrientations(driven);  // default: N-pose neutral
  EXPECT_TRUE(q[index(NodeId::Chest)].isApprox(chest));
  EXPECT_TRUE(q[index(NodeId::Head)].isApprox(chest)) << "head neutral on the chest";
  EXPECT_TRUE(q[index(NodeId::Pelvis)].isApprox(bodyToWorld(0.3), 1e-9)) << "pelvis upright, chest heading";
  EXPECT_TRUE(q[index(NodeId::LeftThigh)].isApprox(q[index(NodeId::Pelvis)]));
  EXPECT_TRUE(q[index(NodeId::LeftUpperArm)].isApprox(chest * Skeleton::restOrientation(RestPose::NPose,
                                                                                        NodeId::LeftUpperArm)))
      << "arms hang";
  EXPECT_TRUE(q[index(NodeId::LeftIndexDistal)].isApprox(hand)) << "fingers straight on their hand";

  UndrivenParams tpose;
  tpose.neutral_pose = RestPose::TPose;
  tpose.pelvis_heading_rad = -1.0;
  const auto none = completeOrientations(PartialOrientations{}, tpose);
  for (const Quat& qi : none) EXPECT_TRUE(qi.isApprox(bodyToWorld(-1.0), 1e-12));
}

TEST(Undriven, AHeldSegmentFollowsItsParentAtItsLastRotationAndReturnsSmoothly) {
  PartialOrientations driven{};
  for (std::size_t i = 0; i < kNodeCount; ++i) driven[i] = Quat::fromAxisAngle(Vec3(1.0, 0.5, 0.2), 0.1 * double(i));
  const std::size_t upper = index(NodeId::LeftUpperArm);
  const std::size_t forearm = index(NodeId::LeftForearm);
  const std::size_t hand = index(NodeId::LeftHand);
  const Quat bent = Quat::fromAxisAngle(Vec3::UnitY(), 1.2);  // the forearm's last rotation on the upper arm
  HeldSegments held;
  held.local[forearm] = bent;
  driven[forearm].reset();
  driven[hand].reset();
  auto q = completeOrientations(driven, held);
  EXPECT_TRUE(q[forearm].isApprox(q[upper] * bent, 1e-12)) << "held on its parent, not dropped to neutral";
  EXPECT_TRUE(q[hand].isApprox(q[forearm] * Skeleton::restRelative(RestPose::NPose, NodeId::LeftHand), 1e-12))
      << "an undriven child hangs from the held segment";
  EXPECT_TRUE(q[upper].isApprox(*driven[upper], 1e-12));

  // The sensor is back: a quarter of the way from the held pose to the driven one, then the driven one alone.
  const Quat back = Quat::fromAxisAngle(Vec3::UnitZ(), 0.8);
  driven[forearm] = back;
  held.return_weight[forearm] = 0.25;
  q = completeOrientations(driven, held);
  EXPECT_TRUE(q[forearm].isApprox(Quat::slerp(q[upper] * bent, back, 0.25), 1e-12));
  EXPECT_NEAR(q[forearm].angleTo(q[upper] * bent), 0.25 * (q[upper] * bent).angleTo(back), 1e-9);
  held.return_weight[forearm] = 1.0;
  q = completeOrientations(driven, held);
  EXPECT_TRUE(q[forearm].isApprox(back, 1e-12));
  // The pelvis is held in the world.
  HeldSegments root;
  root.local[index(NodeId::Pelvis)] = bent;
  EXPECT_TRUE(completeOrientations(PartialOrientations{}, root)[index(NodeId::Pelvis)].isApprox(bent, 1e-12));
}

namespace {

/// A straight leg turned by `pitch` about the body's left axis (positive: foot behind), foot kept flat.
void straightLeg(SegmentOrientations& q, Side side, double pitch) {
  const bool left = side == Side::Left;
  const Quat r = kNorth * Quat::fromAxisAngle(Vec3::UnitY(), pitch);
  q[index(left ? NodeId::LeftThigh : NodeId::RightThigh)] = r;
  q[index(left ? NodeId::LeftShank : NodeId::RightShank)] = r;
  q[index(left ? NodeId::LeftFoot : NodeId::RightFoot)] = kNorth;
}
/// A swinging leg: thigh forward 30 deg, knee bent 60 deg: the foot is off the floor.
void liftedLeg(SegmentOrientations& q, Side side) {
  const bool left = side == Side::Left;
  q[index(left ? NodeId::LeftThigh : NodeId::RightThigh)] = kNorth * Quat::fromAxisAngle(Vec3::UnitY(), -0.5236);
  q[index(left ? NodeId::LeftShank : NodeId::RightShank)] = kNorth * Quat::fromAxisAngle(Vec3::UnitY(), 0.5236);
  q[index(left ? NodeId::LeftFoot : NodeId::RightFoot)] = kNorth;
}

}  // namespace

TEST(FloorContact, TheStanceFootStaysStillOverASyntheticStep) {
  const BodyProfile p = profile175();
  const Skeleton s(p);
  const double leg = p.thigh_length_m + p.shank_length_m;
  const double swing = degToRad(15.0);
  FloorContact contact;
  constexpr int kSteps = 50;

  // Step 1: left foot planted, the left leg sweeps from 15 deg forward to 15 deg back; the right leg swings.
  Vec3 heel_start;
  Vec3 root_start;
  for (int k = 0; k <= kSteps; ++k) {
    const double pitch = -swing + 2.0 * swing * k / kSteps;
    auto q = allAt(kNorth);
    straightLeg(q, Side::Left, pitch);
    liftedLeg(q, Side::Right);
    const auto r = contact.update(s, q);
    const auto j = forwardKinematics(s, q, r.root_m);
    if (k == 0) {
      heel_start = j.left_heel_m;
      root_start = r.root_m;
    }
    EXPECT_TRUE(r.contact == ContactPoint::LeftHeel || r.contact == ContactPoint::LeftToe);
    expectNear(j.left_heel_m, heel_start, 1e-9);
    EXPECT_NEAR(r.root_m.z(), p.ankle_height_m + leg * std::cos(pitch), 1e-9) << "pelvis height follows the leg";
  }
  EXPECT_NEAR(heel_start.z(), 0.0, 1e-12);
  const Vec3 root_after_step1 = contact.update(s, [&] {
    auto q = allAt(kNorth);
    straightLeg(q, Side::Left, swing);
    liftedLeg(q, Side::Right);
    return q;
  }()).root_m;
  EXPECT_NEAR(root_after_step1.y() - root_start.y(), 2.0 * leg * std::sin(swing), 1e-9) << "walked one step north";
  EXPECT_NEAR(root_after_step1.x() - root_start.x(), 0.0, 1e-9);

  // Step 2: the right foot comes down in front and takes over; the left leg swings.
  Vec3 right_heel_start;
  for (int k = 0; k <= kSteps; ++k) {
    const double pitch = -swing + 2.0 * swing * k / kSteps;
    auto q = allAt(kNorth);
    straightLeg(q, Side::Right, pitch);
    liftedLeg(q, Side::Left);
    const auto r = contact.update(s, q);
    const auto j = forwardKinematics(s, q, r.root_m);
    EXPECT_TRUE(r.contact == ContactPoint::RightHeel || r.contact == ContactPoint::RightToe) << k;
    if (k == 0) {
      EXPECT_TRUE(r.changed);
      right_heel_start = j.right_heel_m;
    }
    EXPECT_NEAR(j.right_heel_m.x() - right_heel_start.x(), 0.0, 1e-9);
    EXPECT_NEAR(j.right_heel_m.y() - right_heel_start.y(), 0.0, 1e-9);
    EXPECT_NEAR(j.right_heel_m.z(), 0.0, 1e-9);
  }
  EXPECT_EQ(contact.state().contact_changes, 1U);

  // The state can be saved and restored: the same input then gives the same output.
  const FloorContactState saved = contact.state();
  auto q = allAt(kNorth);
  straightLeg(q, Side::Right, 0.0);
  liftedLeg(q, Side::Left);
  const Vec3 a = contact.update(s, q).root_m;
  contact.restore(saved);
  const Vec3 b = contact.update(s, q).root_m;
  expectNear(a, b, 0.0);
}
