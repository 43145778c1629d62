#include "../src/fast_math.hpp"

#include <gtest/gtest.h>

#include <cmath>

namespace imucap::fusion::detail {
namespace {

TEST(FastMath, Atan2IsAccurateEverywhere) {
  double worst = 0.0;
  for (int i = 0; i < 20000; ++i) {
    const double a = 2.0 * kPi * i / 20000.0 - kPi;
    for (double r : {1e-6, 0.3, 1.0, 50.0}) {
      const double y = r * std::sin(a), x = r * std::cos(a);
      worst = std::max(worst, std::abs(fastAtan2(y, x) - std::atan2(y, x)));
    }
  }
  EXPECT_LT(worst, 2e-6);
  EXPECT_EQ(fastAtan2(0.0, 0.0), 0.0);
}

TEST(FastMath, SinIsAccurateOnTheDipRange) {
  for (int i = -1000; i <= 1000; ++i) {
    const double x = 0.5 * kPi * i / 1000.0;
    EXPECT_NEAR(fastSin(x), std::sin(x), 1e-7);
  }
}

TEST(FastMath, SmallAtan2IsAccurate) {
  double worst = 0.0;
  for (int i = 0; i < 20000; ++i) {
    const double a = 2.0 * kPi * i / 20000.0 - kPi;
    const double y = 3.0 * std::sin(a), x = 3.0 * std::cos(a);
    worst = std::max(worst, std::abs(smallAtan2(y, x) - std::atan2(y, x)));
  }
  EXPECT_LT(worst, 1e-5);
}

TEST(FastMath, ExpMatchesTheExactRotation) {
  for (const Vec3& v : {Vec3(1e-9, 0.0, 0.0), Vec3(0.01, -0.02, 0.005), Vec3(0.05, 0.03, -0.04), Vec3(0.5, 1.0, -2.0)}) {
    const Quat4 q = expRot(v);
    const Quat exact = Quat::exp(v);
    EXPECT_NEAR(q.w, exact.w(), 1e-12);
    EXPECT_NEAR(q.x, exact.x(), 1e-12);
    EXPECT_NEAR(q.y, exact.y(), 1e-12);
    EXPECT_NEAR(q.z, exact.z(), 1e-12);
  }
}

TEST(FastMath, RotateAndMultiplyAgreeWithEigen) {
  const Quat a = Quat::fromAxisAngle(Vec3(1.0, 2.0, 3.0), 0.7), b = Quat::fromAxisAngle(Vec3(-1.0, 0.5, 0.2), 2.0);
  const Vec3 v(0.3, -1.2, 4.0);
  EXPECT_LT((rotate(Quat4::from(a), v) - a * v).norm(), 1e-12);
  EXPECT_LT((rotateInv(Quat4::from(a), v) - a.inverse() * v).norm(), 1e-12);
  const Quat4 ab = mul(Quat4::from(a), Quat4::from(b));
  EXPECT_TRUE(ab.toQuat().isApprox(a * b, 1e-12));
}

TEST(FastMath, ButterworthHasUnitDcGain) {
  const Biquad f = Biquad::butterworth(0.075, 1.0 / 285.714);
  EXPECT_NEAR((f.b0 + f.b1 + f.b2) / (1.0 + f.a1 + f.a2), 1.0, 1e-9);
}

}  // namespace
}  // namespace imucap::fusion::detail
