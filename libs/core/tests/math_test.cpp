#include "imucap/core/math.hpp"

#include <gtest/gtest.h>

namespace imucap {
namespace {

TEST(Quat, ConstructorNormalises) {
  const Quat q(2.0, 0.0, 0.0, 0.0);
  EXPECT_DOUBLE_EQ(q.w(), 1.0);
  const Quat zero(0.0, 0.0, 0.0, 0.0);
  EXPECT_TRUE(zero.isApprox(Quat::identity()));
}

TEST(Quat, RotatesEastToNorthAboutUp) {
  const Quat q_world_sensor = Quat::fromAxisAngle(Vec3::UnitZ(), degToRad(90.0));
  const Vec3 v = q_world_sensor * Vec3::UnitX();
  EXPECT_NEAR(v.x(), 0.0, 1e-12);
  EXPECT_NEAR(v.y(), 1.0, 1e-12);
  EXPECT_NEAR(v.z(), 0.0, 1e-12);
}

TEST(Quat, ExpAndLogAreInverse) {
  for (const Vec3& v : {Vec3(0.1, -0.2, 0.3), Vec3(1e-10, 0.0, 0.0), Vec3(0.0, 3.0, 0.0), Vec3::Zero().eval()}) {
    const Vec3 back = Quat::exp(v).log();
    EXPECT_NEAR((back - v).norm(), 0.0, 1e-9) << v.transpose();
  }
}

TEST(Quat, AngleToIsSymmetricAndIgnoresSign) {
  const Quat a = Quat::fromAxisAngle(Vec3(1, 2, 3), 0.7);
  const Quat b = Quat::fromAxisAngle(Vec3(-1, 0, 2), 1.1);
  EXPECT_NEAR(a.angleTo(b), b.angleTo(a), 1e-12);
  const Quat neg(-a.w(), -a.x(), -a.y(), -a.z());
  EXPECT_NEAR(a.angleTo(neg), 0.0, 1e-7);
}

TEST(Quat, SlerpHalfwayHalvesTheAngle) {
  const Quat a = Quat::identity();
  const Quat b = Quat::fromAxisAngle(Vec3::UnitY(), 1.2);
  const Quat m = Quat::slerp(a, b, 0.5);
  EXPECT_NEAR(m.angle(), 0.6, 1e-12);
  EXPECT_TRUE(Quat::slerp(a, b, 1.0).isApprox(b, 1e-12));
}

TEST(Quat, CompositionOrderMatchesFrames) {
  // q_world_a * q_a_b = q_world_b: rotate about sensor x after a heading of 90 deg.
  const Quat q_world_a = Quat::fromAxisAngle(Vec3::UnitZ(), degToRad(90.0));
  const Quat q_a_b = Quat::fromAxisAngle(Vec3::UnitX(), degToRad(90.0));
  const Vec3 v = (q_world_a * q_a_b) * Vec3::UnitY();  // b's y -> a's z -> world z
  EXPECT_NEAR(v.z(), 1.0, 1e-12);
}

}  // namespace
}  // namespace imucap
