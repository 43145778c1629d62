#include "imucap/body/alignment.hpp"
#include "imucap/body/configuration.hpp"
#include "imucap/body/kinematics.hpp"

#include <gtest/gtest.h>

#include <cstdint>

using namespace imucap;
using namespace imucap::body;

namespace {

/// Deterministic uniform numbers in [-1, 1] (splitmix64), the same on every platform.
class Rng {
 public:
  explicit Rng(std::uint64_t seed) : s_(seed) {}
  double uniform() {
    std::uint64_t z = (s_ += 0x9E3779B97F4A7C15ULL);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
    z ^= z >> 31;
    return static_cast<double>(z >> 11) / static_cast<double>(1ULL << 52) - 1.0;
  }
  Vec3 vec() { return Vec3(uniform(), uniform(), uniform()); }

 private:
  std::uint64_t s_;
};

constexpr double kHeading = 1.2;  // the performer faces 1.2 rad counter-clockwise from east

/// Mounting rotations: up to `tilt_deg` about random horizontal-ish axes and `yaw_deg` about z.
std::array<Quat, kNodeCount> mounts(Rng& rng, double tilt_deg, double yaw_deg) {
  std::array<Quat, kNodeCount> m{};
  for (auto& q : m) {
    const Vec3 axis(rng.uniform(), rng.uniform(), 0.0);
    q = Quat::fromAxisAngle(Vec3::UnitZ(), degToRad(yaw_deg) * rng.uniform()) *
        Quat::fromAxisAngle(axis, degToRad(tilt_deg) * std::abs(rng.uniform()));
  }
  return m;
}

/// Two seconds at 100 Hz of a pose held still with sensor noise (0.2 deg jitter, 0.01 rad/s gyro).
StillPoseRecorder holdPose(RestPose pose, const std::array<Quat, kNodeCount>& q_segment_sensor, Rng& rng,
                           const NodeMask& nodes = allNodesMask()) {
  StillPoseRecorder rec;
  for (int k = 0; k < 200; ++k) {
    for (std::size_t i = 0; i < kNodeCount; ++i) {
      if (!nodes.test(i)) continue;
      const Quat q_world_segment = bodyToWorld(kHeading) * Skeleton::restOrientation(pose, nodeAt(i));
      const Quat jitter = Quat::exp(degToRad(0.2) * rng.vec());
      rec.add(nodeAt(i), q_world_segment * q_segment_sensor[i] * jitter, 0.01 * rng.vec());
    }
  }
  return rec;
}

}  // namespace

TEST(MeanOrientation, AveragesAndIgnoresSign) {
  const Quat a = Quat::fromAxisAngle(Vec3::UnitZ(), 0.1);
  const Quat b = Quat::fromAxisAngle(Vec3::UnitZ(), 0.3);
  const Quat b_neg(-b.w(), -b.x(), -b.y(), -b.z());
  const std::array<Quat, 2> qs{a, b_neg};
  auto m = meanOrientation(qs);
  ASSERT_TRUE(m);
  EXPECT_TRUE(m->isApprox(Quat::fromAxisAngle(Vec3::UnitZ(), 0.2), 1e-9));
  EXPECT_FALSE(meanOrientation({}));
}

TEST(Alignment, RecoversKnownMountingsWithAGivenForward) {
  for (const RestPose pose : {RestPose::TPose, RestPose::NPose}) {
    Rng rng(7);
    const auto truth = mounts(rng, 25.0, 20.0);
    auto still = holdPose(pose, truth, rng).finish();
    ASSERT_TRUE(still) << still.error().describe();
    AlignmentParams params;
    params.pose = pose;
    params.heading_source = HeadingSource::Given;
    params.forward_heading_rad = kHeading;
    auto a = align(*still, params);
    ASSERT_TRUE(a) << a.error().describe();
    EXPECT_TRUE(a->aligned().all());
    for (std::size_t i = 0; i < kNodeCount; ++i) {
      EXPECT_LT(radToDeg(a->q_segment_sensor[i]->angleTo(truth[i])), 0.1) << nodeName(nodeAt(i));
    }
  }
}

TEST(Alignment, HeadingFromPelvisAndChestBringsAllSensorsToOneForward) {
  Rng rng(11);
  auto truth = mounts(rng, 20.0, 0.0);  // tilts only: the trunk sensors' heading is the body's
  // ... plus an extra mounting turn about the segment's vertical axis on a few limbs, which alignment must measure.
  truth[index(NodeId::LeftForearm)] = Quat::fromAxisAngle(Vec3::UnitZ(), 0.5) * truth[index(NodeId::LeftForearm)];
  truth[index(NodeId::RightShank)] = Quat::fromAxisAngle(Vec3::UnitZ(), -0.6) * truth[index(NodeId::RightShank)];
  auto still = holdPose(RestPose::TPose, truth, rng).finish();
  ASSERT_TRUE(still);
  AlignmentParams params;
  params.heading_source = HeadingSource::PelvisAndChest;
  params.max_heading_error_rad = degToRad(40.0);
  auto a = align(*still, params);
  ASSERT_TRUE(a) << a.error().describe();
  EXPECT_LT(std::abs(radToDeg(wrapAngle(a->forward_heading_rad - kHeading))), 0.1);
  for (std::size_t i = 0; i < kNodeCount; ++i) {
    EXPECT_LT(radToDeg(a->q_segment_sensor[i]->angleTo(truth[i])), 0.1) << nodeName(nodeAt(i));
  }
  // Solving a later frame: the segment orientation comes back from the sensor's.
  const Quat q_world_segment = Quat::fromAxisAngle(Vec3(0.3, -1, 0.2), 0.9);
  const Quat q_world_sensor = q_world_segment * truth[index(NodeId::LeftForearm)];
  EXPECT_LT(radToDeg(a->segmentOrientation(NodeId::LeftForearm, q_world_sensor)->angleTo(q_world_segment)), 0.1);
}

TEST(Alignment, TrunkMountYawShiftsEverySensorAlike) {
  // A yawed pelvis/chest mount shifts the forward estimate; every segment then turns by the same heading, so the
  // pose stays consistent (no joint angles appear).
  Rng rng(3);
  auto truth = mounts(rng, 15.0, 0.0);
  truth[index(NodeId::Pelvis)] = Quat::fromAxisAngle(Vec3::UnitZ(), degToRad(8.0)) * truth[index(NodeId::Pelvis)];
  truth[index(NodeId::Chest)] = Quat::fromAxisAngle(Vec3::UnitZ(), degToRad(4.0)) * truth[index(NodeId::Chest)];
  auto still = holdPose(RestPose::TPose, truth, rng).finish();
  ASSERT_TRUE(still);
  AlignmentParams params;
  params.heading_source = HeadingSource::PelvisAndChest;
  auto a = align(*still, params);
  ASSERT_TRUE(a) << a.error().describe();
  EXPECT_NEAR(radToDeg(wrapAngle(a->forward_heading_rad - kHeading)), 6.0, 0.1);
  const Quat common = *a->q_segment_sensor[0] * truth[0].inverse();
  for (std::size_t i = 0; i < kNodeCount; ++i) {
    EXPECT_LT(radToDeg((*a->q_segment_sensor[i] * truth[i].inverse()).angleTo(common)), 0.1);
  }
}

TEST(Alignment, EverySensorVotesForTheForwardHeadingByDefault) {
  // Every strap sits turned by up to 15 deg about the vertical, the trunk's both by +12 deg: the trunk alone would
  // put the body 12 deg off; the vote of all 47 sensors lands within a few degrees. Two sensors turned 60 deg
  // (a strap on the wrong way) are left out of the vote instead of pulling it.
  Rng rng(21);
  auto truth = mounts(rng, 15.0, 15.0);
  for (const NodeId n : {NodeId::Pelvis, NodeId::Chest}) {
    truth[index(n)] = Quat::fromAxisAngle(Vec3::UnitZ(), degToRad(12.0)) * mounts(rng, 15.0, 0.0)[0];
  }
  for (const NodeId n : {NodeId::LeftThigh, NodeId::RightShank}) {
    truth[index(n)] = Quat::fromAxisAngle(Vec3::UnitZ(), degToRad(60.0)) * truth[index(n)];
  }
  auto still = holdPose(RestPose::TPose, truth, rng).finish();
  ASSERT_TRUE(still);
  AlignmentParams params;
  params.max_heading_error_rad = kPi;  // the two turned straps would be refused otherwise
  auto all = align(*still, params);
  ASSERT_TRUE(all) << all.error().describe();
  params.heading_source = HeadingSource::PelvisAndChest;
  auto trunk = align(*still, params);
  ASSERT_TRUE(trunk) << trunk.error().describe();
  EXPECT_NEAR(radToDeg(wrapAngle(trunk->forward_heading_rad - kHeading)), 12.0, 0.2);
  EXPECT_LT(std::abs(radToDeg(wrapAngle(all->forward_heading_rad - kHeading))), 3.0);
  // Without the second pass the two turned straps alone would move the mean by about 2.5 deg.
  params.heading_source = HeadingSource::AllSensors;
  params.heading_outlier_rad = kPi;
  auto no_rejection = align(*still, params);
  ASSERT_TRUE(no_rejection);
  EXPECT_GT(std::abs(wrapAngle(no_rejection->forward_heading_rad - all->forward_heading_rad)), degToRad(1.5));
}

TEST(Alignment, WorksOnAPartialSuit) {
  Rng rng(5);
  const auto truth = mounts(rng, 10.0, 5.0);
  const NodeMask gloves = gloveNodesMask(Side::Left) | gloveNodesMask(Side::Right);
  auto still = holdPose(RestPose::TPose, truth, rng, gloves).finish();
  ASSERT_TRUE(still);
  auto a = align(*still);
  ASSERT_TRUE(a) << a.error().describe();
  EXPECT_EQ(a->aligned(), gloves);
  EXPECT_FALSE(a->segmentOrientation(NodeId::Pelvis, Quat::identity()));
  EXPECT_LT(std::abs(radToDeg(wrapAngle(a->forward_heading_rad - kHeading))), 5.0);
}

TEST(Alignment, RefusesAPoseThatWasNotHeldStill) {
  Rng rng(9);
  const auto truth = mounts(rng, 10.0, 10.0);
  StillPoseRecorder rec = holdPose(RestPose::TPose, truth, rng, allNodesMask());
  rec.clear();
  for (int k = 0; k < 200; ++k) {
    for (std::size_t i = 0; i < kNodeCount; ++i) {
      Quat q = bodyToWorld(kHeading) * truth[i];
      Vec3 gyro = Vec3::Zero();
      if (nodeAt(i) == NodeId::LeftForearm) {  // the left forearm swings 20 deg during the hold
        q = q * Quat::fromAxisAngle(Vec3::UnitX(), degToRad(20.0) * k / 200.0);
        gyro = Vec3(degToRad(20.0) / 2.0, 0, 0);
      }
      rec.add(nodeAt(i), q, gyro);
    }
  }
  const SensorMap map = SensorMap::defaultMap();
  auto still = rec.finish({}, &map);
  ASSERT_FALSE(still);
  EXPECT_NE(still.error().message.find("not held still"), std::string::npos) << still.error().message;
  EXPECT_NE(still.error().message.find("left_forearm (channel 5)"), std::string::npos) << still.error().message;

  StillPoseRecorder short_hold;
  for (int k = 0; k < 5; ++k) short_hold.add(NodeId::Head, Quat::identity(), Vec3::Zero());
  auto too_short = short_hold.finish();
  ASSERT_FALSE(too_short);
  EXPECT_NE(too_short.error().message.find("hold the pose longer"), std::string::npos);
}

TEST(Alignment, RefusesASensorThatDisagrees) {
  Rng rng(13);
  auto truth = mounts(rng, 5.0, 5.0);
  // The right upper arm's sensor is strapped on upside down (or on the wrong segment).
  truth[index(NodeId::RightUpperArm)] = Quat::fromAxisAngle(Vec3::UnitX(), kPi) * truth[index(NodeId::RightUpperArm)];
  auto still = holdPose(RestPose::TPose, truth, rng).finish();
  ASSERT_TRUE(still);
  const SensorMap map = SensorMap::defaultMap();
  auto a = align(*still, {}, &map);
  ASSERT_FALSE(a);
  EXPECT_NE(a.error().message.find("right_upper_arm (channel 7) disagrees with the T-pose"), std::string::npos)
      << a.error().message;

  // A thigh sensor whose heading is 70 deg off (a magnetic disturbance).
  truth = mounts(rng, 5.0, 5.0);
  truth[index(NodeId::LeftThigh)] = Quat::fromAxisAngle(Vec3::UnitZ(), degToRad(70.0)) * truth[index(NodeId::LeftThigh)];
  still = holdPose(RestPose::TPose, truth, rng).finish();
  ASSERT_TRUE(still);
  a = align(*still);
  ASSERT_FALSE(a);
  EXPECT_NE(a.error().message.find("left_thigh points "), std::string::npos) << a.error().message;
  EXPECT_NE(a.error().message.find("forward heading"), std::string::npos) << a.error().message;

  // The same data in an N-pose check: the arms disagree with the pose.
  truth = mounts(rng, 5.0, 5.0);
  still = holdPose(RestPose::TPose, truth, rng).finish();
  AlignmentParams npose;
  npose.pose = RestPose::NPose;
  a = align(*still, npose);
  ASSERT_FALSE(a);
  EXPECT_NE(a.error().message.find("disagrees with the N-pose"), std::string::npos) << a.error().message;
}

namespace {

/// The knee axes as the Mag step measures them: the segment's lateral axis in each leg sensor's frame, turned
/// outwards by `toe_out_deg` (mirrored on the right).
HingeAxes kneeAxesOf(const std::array<Quat, kNodeCount>& q_segment_sensor, double toe_out_deg = 0.0) {
  HingeAxes knees;
  for (const Side side : {Side::Left, Side::Right}) {
    const NodeId thigh = side == Side::Left ? NodeId::LeftThigh : NodeId::RightThigh;
    const NodeId shank = side == Side::Left ? NodeId::LeftShank : NodeId::RightShank;
    const double out = degToRad(side == Side::Left ? toe_out_deg : -toe_out_deg);
    const Vec3 axis = Quat::fromAxisAngle(Vec3::UnitZ(), out) * Vec3::UnitY();
    knees.by_child[index(shank)] =
        MeasuredHinge{q_segment_sensor[index(thigh)].inverse() * axis, q_segment_sensor[index(shank)].inverse() * axis};
  }
  return knees;
}

}  // namespace

TEST(Alignment, KneeAxesGiveTheLegsTheHeadingWhateverTheStraps) {
  // GIVEN legs only (7 sensors) whose straps all sit turned 10..25 deg the same way about the vertical: their own
  // headings vote the body 10+ deg off,
  Rng rng(17);
  auto truth = mounts(rng, 10.0, 0.0);
  for (std::size_t i = 0; i < kNodeCount; ++i) {
    const double turn = degToRad(17.5 + 7.5 * rng.uniform());
    truth[i] = Quat::fromAxisAngle(Vec3::UnitZ(), turn) * truth[i];
  }
  const NodeMask legs = nodesOf(SuitConfiguration::Lower);
  auto still = holdPose(RestPose::TPose, truth, rng, legs).finish();
  ASSERT_TRUE(still);
  auto straps = align(*still);
  ASSERT_TRUE(straps) << straps.error().describe();
  EXPECT_GT(std::abs(radToDeg(wrapAngle(straps->forward_heading_rad - kHeading))), 10.0);
  EXPECT_EQ(straps->heading_from_hinges, 0u);

  // WHEN both knees' hinge axes are known, THEN the heading comes from them: within the pose's jitter, and every
  // sensor's mounting is then found, turn included.
  const HingeAxes knees = kneeAxesOf(truth);
  auto a = align(*still, {}, nullptr, &knees);
  ASSERT_TRUE(a) << a.error().describe();
  EXPECT_EQ(a->heading_from_hinges, 4u);
  EXPECT_LT(std::abs(radToDeg(wrapAngle(a->forward_heading_rad - kHeading))), 0.3);
  for (std::size_t i = 0; i < kNodeCount; ++i) {
    if (!legs.test(i)) continue;
    EXPECT_LT(radToDeg(a->q_segment_sensor[i]->angleTo(truth[i])), 0.3) << nodeName(nodeAt(i));
  }

  // A symmetric toe-out (both knee axes turned 6 deg outwards, mirrored) cancels between the legs.
  const HingeAxes toe_out = kneeAxesOf(truth, 6.0);
  auto splayed = align(*still, {}, nullptr, &toe_out);
  ASSERT_TRUE(splayed);
  EXPECT_LT(std::abs(radToDeg(wrapAngle(splayed->forward_heading_rad - kHeading))), 0.3);

  // One knee alone does not decide the heading (its toe-out would be the body's): the straps vote again; nor does
  // a given heading give way to the knees.
  HingeAxes one = knees;
  one.by_child[index(NodeId::RightShank)].reset();
  auto single = align(*still, {}, nullptr, &one);
  ASSERT_TRUE(single);
  EXPECT_EQ(single->heading_from_hinges, 0u);
  EXPECT_NEAR(single->forward_heading_rad, straps->forward_heading_rad, 1e-12);
  AlignmentParams given;
  given.heading_source = HeadingSource::Given;
  given.forward_heading_rad = kHeading + 0.1;
  given.max_heading_error_rad = kPi;
  auto fixed = align(*still, given, nullptr, &knees);
  ASSERT_TRUE(fixed);
  EXPECT_NEAR(fixed->forward_heading_rad, kHeading + 0.1, 1e-12);
}

TEST(Alignment, OneGlovesFingerJointsGiveTheHeading) {
  // GIVEN the left glove alone, every strap turned 10..25 deg the same way about the vertical,
  Rng rng(29);
  auto truth = mounts(rng, 8.0, 0.0);
  for (auto& q : truth) q = Quat::fromAxisAngle(Vec3::UnitZ(), degToRad(17.5 + 7.5 * rng.uniform())) * q;
  const NodeMask glove = gloveNodesMask(Side::Left);
  auto still = holdPose(RestPose::TPose, truth, rng, glove).finish();
  ASSERT_TRUE(still);
  auto straps = align(*still);
  ASSERT_TRUE(straps);
  EXPECT_GT(std::abs(radToDeg(wrapAngle(straps->forward_heading_rad - kHeading))), 10.0);

  // WHEN the four fingers' middle and end joints have measured axes (forward, +x of their segments),
  HingeAxes fingers;
  for (const NodeId child : {NodeId::LeftIndexMiddle, NodeId::LeftIndexDistal, NodeId::LeftMiddleMiddle,
                             NodeId::LeftMiddleDistal, NodeId::LeftRingMiddle, NodeId::LeftRingDistal,
                             NodeId::LeftLittleMiddle, NodeId::LeftLittleDistal}) {
    ASSERT_TRUE(Skeleton::hingeAxis(child)) << nodeName(child);
    const NodeId parent = *parentOf(child);
    fingers.by_child[index(child)] =
        MeasuredHinge{truth[index(parent)].inverse() * Vec3::UnitX(), truth[index(child)].inverse() * Vec3::UnitX()};
  }
  // THEN they give the heading (two votes a joint), in the N-pose too, where the fingers point down.
  auto a = align(*still, {}, nullptr, &fingers);
  ASSERT_TRUE(a) << a.error().describe();
  EXPECT_EQ(a->heading_from_hinges, 16u);
  EXPECT_LT(std::abs(radToDeg(wrapAngle(a->forward_heading_rad - kHeading))), 0.3);
  auto n_still = holdPose(RestPose::NPose, truth, rng, glove).finish();
  ASSERT_TRUE(n_still);
  AlignmentParams n_pose;
  n_pose.pose = RestPose::NPose;
  auto n = align(*n_still, n_pose, nullptr, &fingers);
  ASSERT_TRUE(n) << n.error().describe();
  EXPECT_EQ(n->heading_from_hinges, 16u);
  EXPECT_LT(std::abs(radToDeg(wrapAngle(n->forward_heading_rad - kHeading))), 0.3);
  // The thumb and the knuckles are not hinges here: they spread as well as bend.
  EXPECT_FALSE(Skeleton::hingeAxis(NodeId::LeftThumbDistal));
  EXPECT_FALSE(Skeleton::hingeAxis(NodeId::LeftIndexProximal));
  EXPECT_FALSE(Skeleton::hingeAxis(NodeId::LeftForearm));
}

TEST(Alignment, ASensorWithoutAHeadingNeitherVotesNorIsChecked) {
  // GIVEN a suit whose left thigh sensor has no magnetometer calibration: its filter's heading is wherever it
  // started, here 70 deg off,
  Rng rng(31);
  auto truth = mounts(rng, 5.0, 5.0);
  truth[index(NodeId::LeftThigh)] = Quat::fromAxisAngle(Vec3::UnitZ(), degToRad(70.0)) * truth[index(NodeId::LeftThigh)];
  StillPoseRecorder rec = holdPose(RestPose::TPose, truth, rng);
  auto nine_axis = rec.finish();
  ASSERT_TRUE(nine_axis);
  ASSERT_FALSE(align(*nine_axis));  // as a 9-axis sensor it "points 70 deg away"
  // One sample of it without a heading (the pose step passes the filter's state on) marks the node.
  rec.add(NodeId::LeftThigh, nine_axis->nodes[index(NodeId::LeftThigh)]->q_world_sensor, Vec3::Zero(), false);
  auto still = rec.finish();
  ASSERT_TRUE(still);
  EXPECT_FALSE(still->nodes[index(NodeId::LeftThigh)]->heading_known);
  EXPECT_TRUE(still->nodes[index(NodeId::RightThigh)]->heading_known);

  // WHEN the suit is aligned, THEN the sensor is aligned on its tilt alone, and the body's heading is the one the
  // other sensors give without it.
  auto a = align(*still);
  ASSERT_TRUE(a) << a.error().describe();
  StillPose without = *still;
  without.nodes[index(NodeId::LeftThigh)].reset();
  auto others = align(without);
  ASSERT_TRUE(others);
  EXPECT_NEAR(a->forward_heading_rad, others->forward_heading_rad, 1e-12);
  EXPECT_LT(std::abs(radToDeg(wrapAngle(a->forward_heading_rad - kHeading))), 3.0);
  EXPECT_TRUE(a->q_segment_sensor[index(NodeId::LeftThigh)].has_value());
  EXPECT_LT(radToDeg(a->tilt_error_rad[index(NodeId::LeftThigh)]), 10.0);

  // Its hinge axis does not vote either: the left knee keeps the shank's vote only.
  const HingeAxes knees = kneeAxesOf(truth);
  auto hinged = align(*still, {}, nullptr, &knees);
  ASSERT_TRUE(hinged) << hinged.error().describe();
  EXPECT_EQ(hinged->heading_from_hinges, 3u);
  EXPECT_LT(std::abs(radToDeg(wrapAngle(hinged->forward_heading_rad - kHeading))), 0.3);
}
