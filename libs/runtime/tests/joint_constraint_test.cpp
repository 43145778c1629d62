// The hinge constraints (JointConstraintParams) on the simulated performer: the knees and the fingers' middle and end
// joints come closer to the truth than with each sensor's own heading, in a uniform field, in a field that changes
// across the room and with a magnet near the right hand, and the other joints and the segments lose nothing. Each
// case runs the whole calibration routine and the demo's actions through two solvers fed the same frames, one with
// the constraints and one without.

#include "sim_frames.hpp"

#include "imucap/body/skeleton.hpp"
#include "imucap/body/topology.hpp"
#include "imucap/runtime/solver.hpp"
#include "imucap/sim/performances.hpp"

#include <gtest/gtest.h>

#include <array>
#include <cstdio>
#include <memory>

namespace imucap::runtime {
namespace {

using testing::SimFrames;

constexpr std::uint16_t kRate = 100;

/// The demo with the disturbances of `field` from the end of its calibration routine on (the suit calibrated in a
/// clean spot).
std::shared_ptr<const sim::BodyMotion> demoIn(const sim::MagneticEnvironment& field) {
  sim::BodyMotionParams params;
  params.seed = 5;
  params.magnetic = field;
  params.magnetic.disturbed_from_s = params.calibration.motionStart_s();
  auto motion = sim::BodyMotion::fromSpec("builtin:demo", params);
  if (!motion) throw std::runtime_error(motion.error().describe());
  return std::make_shared<const sim::BodyMotion>(std::move(*motion));
}

struct JointErrors {
  double hinges_deg = 0.0;  ///< mean error of the hinge joints' relative orientation (knees, finger joints)
  double others_deg = 0.0;  ///< mean error of every other joint's relative orientation
  double segments_deg = 0.0;  ///< mean error of the segments' orientations
};

struct Pair {
  JointErrors with;
  JointErrors without;
};

Pair solveDemo(const sim::MagneticEnvironment& field) {
  SimFrames frames(demoIn(field), kRate);
  const auto& routine = frames.motion().calibrationRoutine();
  EXPECT_TRUE(routine);
  SolverParams p;
  p.sample_rate_hz = kRate;
  p.mag_rate_hz = 100;
  sim::CalibrationSchedule schedule;
  EXPECT_TRUE(sim::calibrationSchedule(*routine, p.gyro_calibration_s, p.mag_calibration_s, p.pose_calibration_s,
                                       schedule));
  std::array<std::unique_ptr<Solver>, 2> solvers;
  for (std::size_t k = 0; k < 2; ++k) {
    SolverParams pk = p;
    pk.joints.hinges = k == 0;
    auto s = Solver::create(pk);
    EXPECT_TRUE(s) << (s ? "" : s.error().describe());
    solvers[k] = std::move(*s);
  }
  std::array<Snapshot, 2> out;
  const auto runUntil = [&](double until_s) {
    while (frames.t_s() + 0.5 / kRate < until_s) {
      const protocol::DataFrame& frame = frames.next();
      for (std::size_t k = 0; k < 2; ++k) solvers[k]->solve(frame, out[k]);
    }
  };
  const auto step = [&](CalibrationStep s, double until_s) {
    for (auto& solver : solvers) EXPECT_TRUE(solver->apply(Calibrate{s}));
    runUntil(until_s);
    for (const Snapshot& o : out) EXPECT_EQ(o.calibration.phase, CalibrationPhase::Done) << o.calibration.message;
  };
  runUntil(schedule.gyro_start_s);
  step(CalibrationStep::Gyro, schedule.mag_start_s);
  step(CalibrationStep::Mag, schedule.pose_start_s);
  step(CalibrationStep::TPose, schedule.done_s);

  std::array<std::array<double, 3>, 2> sums{};
  std::array<std::array<std::size_t, 3>, 2> counts{};
  for (double t = schedule.done_s + 2.0; t < schedule.done_s + 20.0; t += 0.1) {
    runUntil(t);
    const sim::BodyTruth truth = frames.motion().truth(frames.t_s());
    for (std::size_t k = 0; k < 2; ++k) {
      for (std::size_t n = 0; n < kNodeCount; ++n) {
        const body::NodeId node = body::nodeAt(n);
        sums[k][2] += radToDeg(out[k].segments[n].q_world_segment.angleTo(truth.q_world_segment[n]));
        ++counts[k][2];
        const auto parent = body::parentOf(node);
        if (!parent) continue;
        const std::size_t pn = body::index(*parent);
        const Quat solved = out[k].segments[pn].q_world_segment.inverse() * out[k].segments[n].q_world_segment;
        const Quat true_local = truth.q_world_segment[pn].inverse() * truth.q_world_segment[n];
        const std::size_t kind = body::Skeleton::hingeAxis(node) ? 0 : 1;
        sums[k][kind] += radToDeg(solved.angleTo(true_local));
        ++counts[k][kind];
      }
    }
  }
  const auto mean = [&](std::size_t k, std::size_t kind) {
    return sums[k][kind] / static_cast<double>(counts[k][kind]);
  };
  return {{mean(0, 0), mean(0, 1), mean(0, 2)}, {mean(1, 0), mean(1, 1), mean(1, 2)}};
}

void print(const char* what, const Pair& r) {
  std::printf("%s: hinge joints %.2f / %.2f deg, other joints %.2f / %.2f, segments %.2f / %.2f (with / without)\n",
              what, r.with.hinges_deg, r.without.hinges_deg, r.with.others_deg, r.without.others_deg,
              r.with.segments_deg, r.without.segments_deg);
}

void expectHingesBetterAndTheRestNoWorse(const Pair& r) {
  EXPECT_LT(r.with.hinges_deg, r.without.hinges_deg - 0.2);
  EXPECT_LT(r.with.hinges_deg, 2.5);
  EXPECT_LT(r.with.others_deg, r.without.others_deg + 0.1);
  EXPECT_LT(r.with.segments_deg, r.without.segments_deg + 0.1);
}

TEST(JointConstraints, AFieldThatChangesAcrossTheRoomKeepsTheHingeJointsRight) {
  sim::MagneticEnvironment field;
  field.gradient_uT_per_m = sim::horizontalGradient(20.0, field.earth);
  const Pair r = solveDemo(field);
  print("20 %/m gradient", r);
  expectHingesBetterAndTheRestNoWorse(r);
}

TEST(JointConstraints, AMagnetNearTheRightHandKeepsTheHingeJointsRight) {
  // Where the right hand is, on average, during the scored actions; the magnet 10 cm below that.
  const auto plain = demoIn(sim::MagneticEnvironment{});
  const double done_s = plain->calibrationRoutine()->duration_s();
  Vec3 hand_m = Vec3::Zero();
  int n = 0;
  for (double t = done_s + 2.0; t < done_s + 20.0; t += 0.5, ++n) {
    hand_m += plain->truth(t).joints.joint_m[body::index(body::NodeId::RightHand)];
  }
  sim::MagneticEnvironment field;
  field.dipoles.push_back(sim::MagneticDipole{hand_m / n - Vec3(0.0, 0.0, 0.1), Vec3(0.0, 0.0, 1.0), 0.05});
  const Pair r = solveDemo(field);
  print("magnet near the right hand", r);
  expectHingesBetterAndTheRestNoWorse(r);
}

TEST(JointConstraints, InAUniformFieldTheHingeJointsComeCloser) {
  const Pair r = solveDemo(sim::MagneticEnvironment{});
  print("uniform field", r);
  expectHingesBetterAndTheRestNoWorse(r);
}

}  // namespace
}  // namespace imucap::runtime
