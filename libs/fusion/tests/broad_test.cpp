// The evaluation on real data: one BROAD trial (CC BY 4.0, Laidig et al. 2021) from ../shared/data/broad.
// Bounds sit a little above the measured values, so that an accuracy regression fails.

#include "imucap/fusion_eval/broad.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include <unistd.h>

namespace imucap::fusion_eval {
namespace {

const std::string kDir = IMUCAP_BROAD_DIR;
const std::string kTrial = kDir + "/05_undisturbed_slow_rotation_with_breaks_B.hdf5";
const std::string kDisturbed = kDir + "/31_disturbed_stationary_magnet_D.hdf5";

TEST(Broad, ReadsATrial) {
  if (!std::filesystem::exists(kTrial)) GTEST_SKIP() << "BROAD data not found in " << kDir;
  const auto t = readBroadTrial(kTrial);
  ASSERT_TRUE(t) << t.error().describe();
  EXPECT_NEAR(t->sample_rate_hz, 285.714, 0.01);
  EXPECT_GT(t->samples.size(), 10000u);
  EXPECT_EQ(t->reference.size(), t->samples.size());
  // Still at the start: gravity on the accelerometer, a plausible earth field.
  EXPECT_NEAR(t->samples[0].acc_m_s2.norm(), 9.81, 0.3);
  EXPECT_GT(t->samples[0].mag_uT.norm(), 20.0);
  EXPECT_LT(t->samples[0].mag_uT.norm(), 70.0);
}

TEST(Broad, FilterErrorsStayBelowTheirBounds) {
  if (!std::filesystem::exists(kTrial)) GTEST_SKIP() << "BROAD data not found in " << kDir;
  const auto t = readBroadTrial(kTrial);
  ASSERT_TRUE(t);
  // Measured: main 1.00 deg (VQF 0.99), offline 0.64, paper 1.77, main 6-axis 0.64.
  EXPECT_LT(evaluateTrial(*t, fusion::FilterKind::Main, false).score.total_deg, 1.1);
  EXPECT_LT(evaluateTrial(*t, fusion::FilterKind::Offline, false).score.total_deg, 0.75);
  EXPECT_LT(evaluateTrial(*t, fusion::FilterKind::Paper, false).score.total_deg, 2.0);
  EXPECT_LT(evaluateTrial(*t, fusion::FilterKind::Main, true).score.total_deg, 0.75);
}

TEST(Broad, DisturbedTrialStaysBelowItsBound) {
  if (!std::filesystem::exists(kDisturbed)) GTEST_SKIP() << "BROAD data not found in " << kDir;
  const auto t = readBroadTrial(kDisturbed);
  ASSERT_TRUE(t);
  // Measured: main 1.56 deg (VQF 3.21).
  EXPECT_LT(evaluateTrial(*t, fusion::FilterKind::Main, false).score.total_deg, 1.8);
}

TEST(Broad, ClearErrorsForBadInput) {
  const auto missing = readBroadTrial("/nonexistent/trial.hdf5");
  ASSERT_FALSE(missing);
  EXPECT_EQ(missing.error().code, ErrorCode::NotFound);

  const auto tmp = std::filesystem::temp_directory_path() / ("imucap_broad_test_" + std::to_string(::getpid()));
  std::filesystem::create_directories(tmp);
  const auto text = tmp / "not_hdf5.hdf5";
  std::ofstream(text) << "this is not HDF5\n";
  const auto bad = readBroadTrial(text.string());
  ASSERT_FALSE(bad);
  EXPECT_EQ(bad.error().code, ErrorCode::Corrupt);
  EXPECT_NE(bad.error().message.find("not an HDF5 file"), std::string::npos);

  const auto empty_dir = listBroadTrials((tmp / "none").string());
  EXPECT_FALSE(empty_dir);
  std::filesystem::remove_all(tmp);
}

}  // namespace
}  // namespace imucap::fusion_eval
