#include "imucap/fusion/metric.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

namespace imucap::fusion {
namespace {

const Quat kRef = Quat::fromAxisAngle(Vec3(0.3, -0.5, 0.8), 1.1);

TEST(Metric, PureHeadingErrorIsAllHeading) {
  const Quat est = Quat::fromAxisAngle(Vec3::UnitZ(), degToRad(10.0)) * kRef;
  const OrientationError e = orientationError(est, kRef);
  EXPECT_NEAR(radToDeg(e.total_rad), 10.0, 1e-9);
  EXPECT_NEAR(radToDeg(e.heading_rad), 10.0, 1e-9);
  EXPECT_NEAR(radToDeg(e.inclination_rad), 0.0, 1e-6);
  EXPECT_NEAR(radToDeg(signedHeadingError(est, kRef)), 10.0, 1e-9);
}

TEST(Metric, PureTiltErrorIsAllInclination) {
  const Quat est = Quat::fromAxisAngle(Vec3::UnitX(), degToRad(-5.0)) * kRef;
  const OrientationError e = orientationError(est, kRef);
  EXPECT_NEAR(radToDeg(e.total_rad), 5.0, 1e-9);
  EXPECT_NEAR(radToDeg(e.heading_rad), 0.0, 1e-6);
  EXPECT_NEAR(radToDeg(e.inclination_rad), 5.0, 1e-9);
}

TEST(Metric, SignOfTheQuaternionDoesNotMatter) {
  const Quat est = Quat::fromAxisAngle(Vec3::UnitY(), degToRad(3.0)) * kRef;
  const RawQuat flipped{-kRef.w(), -kRef.x(), -kRef.y(), -kRef.z()};
  const std::vector<Quat> e{est};
  const std::vector<RawQuat> r{flipped};
  const std::vector<std::uint8_t> use{1};
  const TrialScore s = scoreTrial(e, r, use, false);
  EXPECT_NEAR(s.total_deg, 3.0, 1e-9);
}

TEST(Metric, ScoresOnlyMovementSamplesWithAReference) {
  const double nan = std::nan("");
  const Quat off = Quat::fromAxisAngle(Vec3::UnitZ(), degToRad(4.0)) * kRef;
  const std::vector<Quat> est{off, off, Quat::fromAxisAngle(Vec3::UnitZ(), 2.0) * kRef, off};
  const RawQuat r{kRef.w(), kRef.x(), kRef.y(), kRef.z()};
  const std::vector<RawQuat> ref{r, {nan, nan, nan, nan}, r, r};
  const std::vector<std::uint8_t> use{1, 1, 0, 1};
  const TrialScore s = scoreTrial(est, ref, use, false);
  EXPECT_EQ(s.scored_samples, 2u);
  EXPECT_NEAR(s.total_deg, 4.0, 1e-9);
  EXPECT_NEAR(s.heading_deg, 4.0, 1e-9);
}

TEST(Metric, RmsOverSamples) {
  const std::vector<Quat> est{Quat::fromAxisAngle(Vec3::UnitX(), degToRad(3.0)) * kRef,
                              Quat::fromAxisAngle(Vec3::UnitX(), degToRad(4.0)) * kRef};
  const std::vector<Quat> ref{kRef, kRef};
  const std::vector<std::uint8_t> use{1, 1};
  EXPECT_NEAR(scoreTrial(est, ref, use, false).inclination_deg, std::sqrt((9.0 + 16.0) / 2.0), 1e-9);
}

TEST(Metric, SixAxisRemovesTheCircularMeanHeading) {
  // A constant 170 deg heading offset plus +-10 deg: the circular mean is 170, what remains is 10 deg RMS.
  std::vector<Quat> est;
  std::vector<Quat> ref;
  std::vector<std::uint8_t> use;
  for (int i = 0; i < 100; ++i) {
    const double h = degToRad(170.0 + (i % 2 == 0 ? 10.0 : -10.0));
    est.push_back(Quat::fromAxisAngle(Vec3::UnitZ(), h) * kRef);
    ref.push_back(kRef);
    use.push_back(1);
  }
  const TrialScore nine = scoreTrial(est, ref, use, false);
  const TrialScore six = scoreTrial(est, ref, use, true);
  EXPECT_GT(nine.heading_deg, 150.0);
  EXPECT_NEAR(six.heading_deg, 10.0, 1e-6);
  EXPECT_NEAR(six.removed_heading_offset_deg, 170.0, 1e-6);
  EXPECT_NEAR(six.inclination_deg, 0.0, 1e-6);
}

}  // namespace
}  // namespace imucap::fusion
