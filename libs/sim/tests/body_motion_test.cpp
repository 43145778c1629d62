// The body-driven motion source: sensors on a moving skeleton, their rates, specific forces and mountings.

#include "imucap/sim/body_motion.hpp"

#include "body_tracks.hpp"

#include "imucap/body/bvh.hpp"
#include "imucap/body/bvh_export.hpp"
#include "imucap/body/kinematics.hpp"
#include "imucap/protocol/units.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <memory>
#include <unistd.h>
#include <vector>

namespace imucap::sim {
namespace {

constexpr std::size_t kChannels = body::kChannelCount;

std::filesystem::path cmuWalk() {
  return std::filesystem::path(IMUCAP_MOTION_DATA_DIR) / "cmu_01_01_walk.bvh";
}

BodyMotion builtin(std::string_view name, BodyMotionParams params = {}) {
  auto m = BodyMotion::builtin(name, params);
  EXPECT_TRUE(m) << m.error().describe();
  return std::move(m).value();
}

/// Integrates every channel's angular velocity (trapezoid rule on the rotation vector) from t0 over duration at
/// rate_hz, starting from the true orientation; returns the largest angle to the true orientation at the end, deg.
double worstGyroIntegrationError_deg(const BodyMotion& motion, double t0_s, double duration_s, double rate_hz) {
  std::array<SensorKinematics, kChannels> k{};
  motion.sampleAll(t0_s, k);
  std::array<Quat, kChannels> q{};
  std::array<Vec3, kChannels> w_prev{};
  for (std::size_t c = 0; c < kChannels; ++c) {
    q[c] = k[c].q_world_sensor;
    w_prev[c] = k[c].angular_velocity_sensor_rad_s;
  }
  const double dt = 1.0 / rate_hz;
  const auto steps = static_cast<int>(std::lround(duration_s * rate_hz));
  for (int i = 1; i <= steps; ++i) {
    motion.sampleAll(t0_s + i * dt, k);
    for (std::size_t c = 0; c < kChannels; ++c) {
      q[c] = q[c] * Quat::exp(0.5 * (w_prev[c] + k[c].angular_velocity_sensor_rad_s) * dt);
      w_prev[c] = k[c].angular_velocity_sensor_rad_s;
    }
  }
  double worst_deg = 0.0;
  for (std::size_t c = 0; c < kChannels; ++c) {
    worst_deg = std::max(worst_deg, radToDeg(q[c].angleTo(k[c].q_world_sensor)));
  }
  return worst_deg;
}

/// Every segment still at the identity (facing east, T-pose), root at 1 m.
class StillTrack final : public BodyTrack {
 public:
  BodyPose pose(double) const override {
    BodyPose p;
    p.root_m = Vec3(0.0, 0.0, 1.0);
    return p;
  }
  body::NodeMask driven() const override { return body::allNodesMask(); }
};

TEST(ClipFlips, AFlipThatTurnsBackIsMendedAndARealTurnOrALastingJumpIsNot) {
  // 120 frames/s: node 1 turns steadily (3 deg per frame, 360 deg/s), node 2 flips 175 deg for 8 frames and back,
  // node 3 jumps 150 deg and stays there.
  constexpr double kFrame_s = 1.0 / 120.0;
  std::vector<BodyPose> frames(200);
  for (std::size_t f = 0; f < frames.size(); ++f) {
    const double t = static_cast<double>(f);
    frames[f].q_world_segment[1] = Quat::fromAxisAngle(Vec3::UnitZ(), degToRad(3.0 * t));
    const Quat wave = Quat::fromAxisAngle(Vec3::UnitX(), degToRad(20.0 * std::sin(t / 30.0)));
    const bool flipped = f >= 50 && f < 58;
    frames[f].q_world_segment[2] = flipped ? wave * Quat::fromAxisAngle(Vec3::UnitY(), degToRad(175.0)) : wave;
    frames[f].q_world_segment[3] = Quat::fromAxisAngle(Vec3::UnitY(), f >= 100 ? degToRad(150.0) : 0.0);
  }
  const std::vector<BodyPose> before = frames;
  body::NodeMask driven;
  driven.set(1).set(2).set(3);
  EXPECT_EQ(repairFlips(frames, driven, kFrame_s), 1u);
  double largest_step_deg = 0.0;
  for (std::size_t f = 1; f < frames.size(); ++f) {
    largest_step_deg = std::max(largest_step_deg,
                                radToDeg(frames[f - 1].q_world_segment[2].angleTo(frames[f].q_world_segment[2])));
    EXPECT_TRUE(frames[f].q_world_segment[1].isApprox(before[f].q_world_segment[1])) << f;
    EXPECT_TRUE(frames[f].q_world_segment[3].isApprox(before[f].q_world_segment[3])) << f;
    if (f < 50 || f >= 58) {
      EXPECT_TRUE(frames[f].q_world_segment[2].isApprox(before[f].q_world_segment[2])) << f;
    }
  }
  EXPECT_LT(largest_step_deg, 2.0);  // through the mended stretch as smoothly as the motion around it
}

TEST(BodyMotion, GyroscopeIntegratesBackToTheTrueOrientationInIdle) {
  BodyMotionParams cycle;
  cycle.finger_motion = FingerMotion::Cycle;
  const BodyMotion motion = builtin("idle", cycle);
  // Arms swing, head turns and fingers close and open over these 4 s; every sensor moves.
  EXPECT_LT(worstGyroIntegrationError_deg(motion, 1.0, 4.0, 200.0), 0.01);
  // With the gestures the fingers move faster (0.4 s from one shape to the next).
  EXPECT_LT(worstGyroIntegrationError_deg(builtin("idle"), 1.0, 4.0, 200.0), 0.1);
}

TEST(BodyMotion, GyroscopeIntegratesBackToTheTrueOrientationOnTheWalkClip) {
  if (!std::filesystem::exists(cmuWalk())) GTEST_SKIP() << "no " << cmuWalk();
  auto motion = BodyMotion::fromSpec(cmuWalk().string(), BodyMotionParams{});
  ASSERT_TRUE(motion) << motion.error().describe();
  // 4 s of forward jumps with landings, then 2 s across the loop seam (the end pose blends into the start).
  EXPECT_LT(worstGyroIntegrationError_deg(*motion, 5.0, 4.0, 200.0), 0.2);
  EXPECT_LT(worstGyroIntegrationError_deg(*motion, 22.0, 2.0, 200.0), 0.2);
}

TEST(BodyMotion, AtRestInTheTPoseEverySensorFeelsGravityUp) {
  const BodyMotion motion = builtin("tpose");
  const BodyTruth truth = motion.truth(3.7);
  for (std::size_t c = 0; c < kChannels; ++c) {
    const SensorTruth& s = truth.sensors[c];
    ASSERT_TRUE(s.node);
    const Vec3 up_sensor = s.q_world_sensor.inverse() * Vec3::UnitZ();
    EXPECT_LT((s.specific_force_sensor_m_s2 - kModelGravity_m_s2 * up_sensor).norm(), 1e-6) << "channel " << c;
    EXPECT_LT(s.angular_velocity_sensor_rad_s.norm(), 1e-9) << "channel " << c;
    // Every segment stands upright (the T-pose only turns about the vertical), so in the sensor frame "up" is
    // the segment's z axis seen through the mounting.
    const Vec3 want = motion.mounting(c)->q_segment_sensor.inverse() * Vec3(0.0, 0.0, kModelGravity_m_s2);
    EXPECT_LT((s.specific_force_sensor_m_s2 - want).norm(), 1e-6) << "channel " << c;
  }
}

TEST(BodyMotion, ASensorOnACircleFeelsTheCentripetalAcceleration) {
  // builtin:spin turns the T-pose about the vertical through the pelvis joint at kSpinRate_rad_s: every sensor
  // moves on a horizontal circle about that axis, so a = -w^2 r (towards the axis) and w_world = (0, 0, w).
  const BodyMotion motion = builtin("spin");
  const BodyTruth truth = motion.truth(1.3);
  const double w = kSpinRate_rad_s;
  double largest_m_s2 = 0.0;
  for (std::size_t c = 0; c < kChannels; ++c) {
    const SensorTruth& s = truth.sensors[c];
    const Vec3 radial(s.position_m.x(), s.position_m.y(), 0.0);
    const Vec3 want_world = -w * w * radial + Vec3(0.0, 0.0, kModelGravity_m_s2);
    const Vec3 got_world = s.q_world_sensor * s.specific_force_sensor_m_s2;
    EXPECT_LT((got_world - want_world).norm(), 1e-3) << "channel " << c;
    EXPECT_LT((s.q_world_sensor * s.angular_velocity_sensor_rad_s - Vec3(0.0, 0.0, w)).norm(), 1e-6);
    largest_m_s2 = std::max(largest_m_s2, w * w * radial.norm());
  }
  // The fingertips of the outstretched arms are about 0.9 m out: about 2.2 m/s^2, well above the tolerance.
  EXPECT_GT(largest_m_s2, 1.5);
}

TEST(BodyMotion, TheSensorOrientationIsTheSegmentTimesTheMounting) {
  BodyMotionParams params;
  params.seed = 7;
  const BodyMotion idle = builtin("idle", params);
  const BodyTruth truth = idle.truth(2.2);
  for (std::size_t c = 0; c < kChannels; ++c) {
    const auto& m = idle.mounting(c);
    ASSERT_TRUE(m);
    EXPECT_EQ(m->node, body::nodeAt(c)) << "the default map puts node c on channel c";
    const double off_deg = radToDeg(m->q_segment_sensor.angle());
    EXPECT_GE(off_deg, 3.0 - 1e-9);
    EXPECT_LE(off_deg, 25.0 + 1e-9);
    const Quat want = truth.q_world_segment[c] * m->q_segment_sensor;
    EXPECT_TRUE(truth.sensors[c].q_world_sensor.isApprox(want, 1e-12)) << "channel " << c;
    const Vec3 want_p = truth.joints.joint_m[c] + truth.q_world_segment[c] * m->offset_segment_m;
    EXPECT_LT((truth.sensors[c].position_m - want_p).norm(), 1e-12);
  }
  // With every segment at the identity the sensor's world orientation is its mounting itself.
  auto still = BodyMotion::fromTrack(std::make_shared<StillTrack>(), params);
  ASSERT_TRUE(still) << still.error().describe();
  for (std::size_t c = 0; c < kChannels; ++c) {
    EXPECT_TRUE(still->kinematics(c, 0.5).q_world_sensor.isApprox(still->mounting(c)->q_segment_sensor, 1e-12));
  }
  // Mountings differ between sensors and follow the seed.
  EXPECT_GT(idle.mounting(0)->q_segment_sensor.angleTo(idle.mounting(1)->q_segment_sensor), 1e-3);
  const BodyMotion other = builtin("idle", BodyMotionParams{});
  EXPECT_GT(idle.mounting(0)->q_segment_sensor.angleTo(other.mounting(0)->q_segment_sensor), 1e-3);
}

TEST(BodyMotion, TheSensorMapPutsNodesOnChannels) {
  auto map = body::SensorMap::fromJson(R"({"channels": {"4": "left_forearm", "5": "left_upper_arm", "46": null}})");
  ASSERT_TRUE(map) << map.error().describe();
  BodyMotionParams params;
  params.sensor_map = *map;
  const BodyMotion motion = builtin("idle", params);
  EXPECT_EQ(motion.mounting(4)->node, body::NodeId::LeftForearm);
  EXPECT_EQ(motion.mounting(5)->node, body::NodeId::LeftUpperArm);
  EXPECT_FALSE(motion.mounting(46));
  const BodyTruth truth = motion.truth(1.0);
  EXPECT_TRUE(truth.sensors[4].q_world_sensor.isApprox(
      truth.q_world_segment[body::index(body::NodeId::LeftForearm)] * motion.mounting(4)->q_segment_sensor, 1e-12));
  EXPECT_FALSE(truth.sensors[46].node);
}

TEST(BodyMotion, FingersCloseIntoAFistAndOpenAgain) {
  BodyMotionParams cycle;
  cycle.finger_motion = FingerMotion::Cycle;
  const BodyMotion motion = builtin("idle", cycle);
  const double period = FingerCycleParams{}.period_s;
  const auto hand = body::index(body::NodeId::LeftHand);
  const auto tip_in_hand = [&](double t) {
    const BodyTruth truth = motion.truth(t);
    const Vec3 tip = truth.joints.fingertip(body::Side::Left, body::Finger::Index);
    return Vec3(truth.q_world_segment[hand].inverse() * (tip - truth.joints.joint_m[hand]));
  };
  const Vec3 open = tip_in_hand(0.0);
  const Vec3 fist = tip_in_hand(0.5 * period);
  const Vec3 open_again = tip_in_hand(period);
  // Open: the finger straight along the hand (+y for the left hand); fist: the tip curled towards the palm (-z).
  EXPECT_NEAR(open.z(), 0.0, 1e-9);
  EXPECT_LT(fist.z(), -0.03);
  EXPECT_LT(fist.y(), open.y() - 0.03);
  EXPECT_LT((open_again - open).norm(), 1e-9);
  const BodyTruth at_fist = motion.truth(0.5 * period);
  const auto prox = body::index(body::NodeId::LeftIndexProximal);
  EXPECT_NEAR(radToDeg(at_fist.q_world_segment[hand].angleTo(at_fist.q_world_segment[prox])),
              FingerCycleParams{}.finger_max_deg[0], 1e-6);
}

TEST(BodyMotion, TheWalkClipLoopsWithoutJumps) {
  if (!std::filesystem::exists(cmuWalk())) GTEST_SKIP() << "no " << cmuWalk();
  auto motion = BodyMotion::fromSpec(cmuWalk().string(), BodyMotionParams{});
  ASSERT_TRUE(motion) << motion.error().describe();
  // Around the seam (without its rest frame 0 the clip lasts 22.92 s, then blends back for 0.5 s and starts
  // again), sampled at 200 Hz. Inside the clip the landings of its jumps reach up to about 9 g at the feet.
  double peak_acc = 0.0;
  double peak_rate = 0.0;
  double peak_step = 0.0;
  Vec3 last_pelvis = motion->truth(22.7).joints.joint_m[0];
  for (int i = 1; i <= 260; ++i) {
    const double t = 22.7 + 0.005 * i;
    const BodyTruth truth = motion->truth(t);
    for (const auto& s : truth.sensors) {
      // a = q_world_sensor * f + g
      const Vec3 a = s.q_world_sensor * s.specific_force_sensor_m_s2 - Vec3(0.0, 0.0, kModelGravity_m_s2);
      peak_acc = std::max(peak_acc, a.norm());
      peak_rate = std::max(peak_rate, s.angular_velocity_sensor_rad_s.norm());
    }
    const Vec3 pelvis = truth.joints.joint_m[0];
    peak_step = std::max(peak_step, (pelvis - last_pelvis).norm());
    last_pelvis = pelvis;
  }
  EXPECT_LT(peak_acc, 40.0) << "m/s^2";
  EXPECT_LT(radToDeg(peak_rate), 1500.0) << "deg/s";
  EXPECT_LT(peak_step, 0.02) << "the pelvis moved more than 2 cm in 5 ms (4 m/s)";
}

TEST(BodyMotion, AClipThatCarriesFingersShowsThemAndNoNamedGestures) {
  // A clip of our own skeleton (as a solved session exports it), with every finger curled by 40 deg at each joint:
  // the fingers follow the clip, and the truth claims no named gesture for hands it does not shape.
  const body::Skeleton skeleton(*body::BodyProfile::fromHeight(1.75));
  body::BvhWriter writer(skeleton);
  const Quat q_world_body = body::bodyToWorld(0.5 * kPi);
  body::SegmentOrientations q{};
  for (std::size_t n = 0; n < body::kNodeCount; ++n) {
    const body::NodeId node = body::nodeAt(n);
    const Quat rest = body::Skeleton::restOrientation(body::RestPose::TPose, node);
    if (body::kindOf(node) != body::SegmentKind::Phalanx) {
      q[n] = q_world_body * rest;
      continue;
    }
    const body::NodeId parent = *body::parentOf(node);
    const Quat rest_parent = body::Skeleton::restOrientation(body::RestPose::TPose, parent);
    q[n] = q[body::index(parent)] * rest_parent.inverse() * rest * Quat::fromAxisAngle(Vec3::UnitX(), degToRad(40.0));
  }
  for (int k = 0; k < 60; ++k) writer.addFrame(q, Vec3(0.0, 0.0, 1.0));
  auto text = body::formatBvh(writer.clip());
  ASSERT_TRUE(text) << text.error().message;
  auto motion = BodyMotion::fromBvhText(*text, BodyMotionParams{});
  ASSERT_TRUE(motion) << motion.error().message;
  const BodyTruth truth = motion->truth(1.0);
  EXPECT_FALSE(truth.gestures[0].has_value());
  EXPECT_FALSE(truth.gestures[1].has_value());
  // Each finger joint is bent as the clip says: the relative turn of a middle phalanx to its proximal is 40 deg.
  for (const body::Side side : {body::Side::Left, body::Side::Right}) {
    const std::size_t proximal = body::index(body::fingerNode(side, body::Finger::Index, 0));
    const std::size_t middle = body::index(body::fingerNode(side, body::Finger::Index, 1));
    const double bend = radToDeg(truth.q_world_segment[proximal].angleTo(truth.q_world_segment[middle]));
    EXPECT_NEAR(bend, 40.0, 1.0);
  }
}

TEST(BodyMotion, BadSpecsGiveClearErrors) {
  auto missing = BodyMotion::fromSpec("/nonexistent/walk.bvh", BodyMotionParams{});
  ASSERT_FALSE(missing);
  EXPECT_EQ(missing.error().code, ErrorCode::NotFound);
  EXPECT_NE(missing.error().message.find("/nonexistent/walk.bvh"), std::string::npos);

  const auto path = std::filesystem::temp_directory_path() / ("imucap_sim_bad_" + std::to_string(::getpid()) + ".bvh");
  {
    std::ofstream out(path);
    out << "HIERARCHY\nROOT Hips\n{\n\tOFFSET 0 0 0\n\tCHANNELS 3 Xrotation Yrotation Zrotation\n";
  }
  auto malformed = BodyMotion::fromSpec(path.string(), BodyMotionParams{});
  std::filesystem::remove(path);
  ASSERT_FALSE(malformed);
  EXPECT_NE(malformed.error().message.find("motion file"), std::string::npos) << malformed.error().message;
  EXPECT_NE(malformed.error().message.find("truncated"), std::string::npos) << malformed.error().message;

  auto unknown = BodyMotion::fromSpec("builtin:moonwalk", BodyMotionParams{});
  ASSERT_FALSE(unknown);
  EXPECT_NE(unknown.error().message.find("builtin:idle"), std::string::npos) << unknown.error().message;

  BodyMotionParams tiny;
  tiny.height_m = 0.2;
  EXPECT_FALSE(BodyMotion::builtin("tpose", tiny));
}

TEST(BodyMotion, TheSensorModelReadsOneGAtRest) {
  const BodyMotion motion = builtin("tpose");
  Icm20948Params p;
  p.error_model = ErrorModel::Off;
  Icm20948Model model(p, 1, 0);
  const SensorKinematics k = motion.kinematics(0, 1.0);
  const SensorReading r = model.read(k, 1.0, 200.0, true);
  const double lsb = protocol::accLsbPerG(p.ranges.acc_fsr_g);
  const Vec3 acc_g(r.sample.acc[0] / lsb, r.sample.acc[1] / lsb, r.sample.acc[2] / lsb);
  const Vec3 up_sensor = k.q_world_sensor.inverse() * Vec3::UnitZ();
  EXPECT_LT((acc_g - up_sensor).norm(), 2e-3);
}

}  // namespace
}  // namespace imucap::sim
