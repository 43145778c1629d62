// Suit configurations end to end: the simulated suit with only a configuration's channels present, through the
// solver's calibration steps and solve, scored against the truth (the path of `imucap eval sim --config`). The
// driven segments must be as accurate as the same segments in the full suit; the undriven ones follow the rule.

#include "sim_eval.hpp"

#include "imucap/body/configuration.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <optional>
#include <string>

namespace imucap::app {
namespace {

using body::SuitConfiguration;

std::string motionSpec() {
  const std::filesystem::path walk = std::filesystem::path(IMUCAP_MOTION_DATA_DIR) / "cmu_01_01_walk.bvh";
  return std::filesystem::exists(walk) ? walk.string() : std::string("builtin:demo");
}

SimEvalOptions optionsFor(SuitConfiguration config) {
  SimEvalOptions o;
  o.motion = motionSpec();
  o.seed = 1;
  o.duration_s = 10.0;
  o.nodes = body::nodesOf(config);
  o.config = std::string(body::toString(config));
  return o;
}

/// The RMS over a set of segments, from their per-segment RMS (every segment has the same number of frames).
double pooledRms(const SimEvalReport& r, const body::NodeMask& nodes) {
  double sq = 0.0;
  for (std::size_t n = 0; n < body::kNodeCount; ++n) {
    if (nodes.test(n)) sq += r.segment_rms_deg[n] * r.segment_rms_deg[n];
  }
  return nodes.none() ? 0.0 : std::sqrt(sq / static_cast<double>(nodes.count()));
}

class SimEvalConfigurations : public ::testing::TestWithParam<SuitConfiguration> {
 protected:
  static void SetUpTestSuite() {
    auto full = runSimEval(optionsFor(SuitConfiguration::Full));
    ASSERT_TRUE(full) << full.error().message;
    full_ = std::move(full).value();
  }
  static void TearDownTestSuite() { full_.reset(); }

  static std::optional<SimEvalReport> full_;
};

std::optional<SimEvalReport> SimEvalConfigurations::full_;

TEST_P(SimEvalConfigurations, CalibratesSolvesAndMatchesTheFullSuitOnItsSegments) {
  ASSERT_TRUE(full_);
  const SuitConfiguration config = GetParam();
  const body::NodeMask nodes = body::nodesOf(config);
  // GIVEN the suit with only this configuration's sensors, WHEN it runs the calibration routine and the motion,
  auto run = runSimEval(optionsFor(config));
  ASSERT_TRUE(run) << run.error().message;
  const SimEvalReport& r = *run;

  // THEN every calibration step succeeds,
  ASSERT_EQ(r.calibration.size(), 3u);
  const char* const names[] = {"gyro", "mag", "tpose"};
  for (std::size_t i = 0; i < 3; ++i) {
    EXPECT_EQ(r.calibration[i].step, names[i]);
    EXPECT_TRUE(r.calibration[i].ok) << r.calibration[i].step << ": " << r.calibration[i].message;
  }
  // the Mag step measures the hinge joints the configuration has (knees, fingers) and the T-pose takes the body's
  // heading from them,
  EXPECT_NE(r.calibration[1].message.find("hinge axes of"), std::string::npos) << r.calibration[1].message;
  EXPECT_NE(r.calibration[2].message.find("hinge axes"), std::string::npos) << r.calibration[2].message;
  // the frames solve and exactly the driven segments are scored,
  EXPECT_EQ(r.frames, full_->frames);
  EXPECT_GT(r.frames, 1000u);
  EXPECT_EQ(r.driven, nodes);
  EXPECT_EQ(r.scored_segments, nodes.count());
  EXPECT_EQ(r.config, body::toString(config));
  struct Expected {
    std::size_t joints, tips, hands;
    bool root;
  };
  Expected e{};
  switch (config) {
    case SuitConfiguration::Full: e = {46, 10, 2, true}; break;
    case SuitConfiguration::Upper: e = {40, 10, 2, false}; break;
    case SuitConfiguration::Lower: e = {6, 0, 0, true}; break;
    case SuitConfiguration::Hands: e = {30, 10, 0, false}; break;
    case SuitConfiguration::LeftHand:
    case SuitConfiguration::RightHand: e = {15, 5, 0, false}; break;
  }
  EXPECT_EQ(r.scored_joints, e.joints);
  EXPECT_EQ(r.scored_fingertips, e.tips);
  EXPECT_EQ(r.scored_hands, e.hands);
  EXPECT_EQ(r.root_scored, e.root);
  if (e.tips == 0) {
    EXPECT_EQ(r.fingertip_rms_mm, 0.0);
  }

  // the driven segments are as accurate as the same segments of the full suit (same seed),
  const double partial = pooledRms(r, nodes);
  const double full = pooledRms(*full_, nodes);
  // (Each configuration with both legs takes the body's heading from the knees' hinge axes, found during the
  // calibration moves: `lower` with its 7 sensors no longer averages fewer strap turns into a worse heading.)
  const double tolerance_deg = 0.5;
  EXPECT_LE(std::abs(partial - full), tolerance_deg)
      << "driven segments " << partial << " deg RMS, full suit " << full;
  EXPECT_GT(partial, 0.0);
  for (std::size_t n = 0; n < body::kNodeCount; ++n) {
    if (!nodes.test(n)) {
      EXPECT_EQ(r.segment_rms_deg[n], 0.0) << "undriven " << body::nodeName(body::nodeAt(n));
    }
  }

  // and every undriven segment holds the neutral pose relative to its parent (body::UndrivenParams).
  EXPECT_LT(r.undriven_max_deviation_deg, 0.01);
  if (config == SuitConfiguration::Full) {
    EXPECT_EQ(r.undriven_max_deviation_deg, 0.0);
  }
  std::printf("[ figures  ] %-10s segments %2zu: %.2f deg RMS (full suit on them %.2f); body %.2f, fingers %.2f, "
              "finger joints %.2f deg, fingertips %.1f mm\n",
              r.config.c_str(), r.scored_segments, partial, full, r.body_segment_rms_deg, r.finger_segment_rms_deg,
              r.finger_joint_rms_deg, r.fingertip_rms_mm);
}

// A clip on which the Mag step fits only 9 of the 16 finger hinges (seed 1), one of them with one side's axis the
// other way round: the solver's hinge constraints turned that finger half a turn (finger joints 38.5 deg RMS, 3.55
// without the constraints) before they took an axis for a line.
TEST(SimEvalClips, AHingeAxisFittedTheOtherWayRoundTurnsNoFinger) {
  const std::filesystem::path clip = std::filesystem::path(IMUCAP_MOTION_DATA_DIR) / "cmu" / "60_10_daz_scaled.bvh";
  if (!std::filesystem::exists(clip)) GTEST_SKIP() << clip << " is not there (README, \"Data sets\")";
  SimEvalOptions o;
  o.motion = clip.string();
  o.seed = 1;
  o.duration_s = 10.0;
  auto with = runSimEval(o);
  ASSERT_TRUE(with) << with.error().message;
  o.hinge_constraints = false;
  auto without = runSimEval(o);
  ASSERT_TRUE(without) << without.error().message;
  std::printf("[ figures  ] 60_10 seed 1: finger joints %.2f deg RMS with the hinge constraints, %.2f without\n",
              with->finger_joint_rms_deg, without->finger_joint_rms_deg);
  EXPECT_LT(with->finger_joint_rms_deg, without->finger_joint_rms_deg + 0.3);
  for (std::size_t n = 0; n < body::kNodeCount; ++n) {
    if (with->joint_scored[n]) {
      EXPECT_LT(with->joint_rms_deg[n], 15.0) << body::nodeName(body::nodeAt(n));
    }
  }
}

INSTANTIATE_TEST_SUITE_P(Named, SimEvalConfigurations, ::testing::ValuesIn(body::kSuitConfigurations),
                         [](const ::testing::TestParamInfo<SuitConfiguration>& param_info) {
                           std::string name(body::toString(param_info.param));
                           std::erase(name, '-');
                           return name;
                         });

}  // namespace
}  // namespace imucap::app
