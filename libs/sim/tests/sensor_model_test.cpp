// The ICM-20948 / AK09916 model and the simple motion source.

#include "imucap/protocol/units.hpp"
#include "imucap/sim/motion.hpp"
#include "imucap/sim/sensor_model.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

namespace imucap::sim {
namespace {

constexpr double kOdr_hz = 1000.0;

Vec3 accG(const protocol::NodeSample& s, std::uint8_t fsr = 16) {
  const double k = protocol::accLsbPerG(fsr);
  return {s.acc[0] / k, s.acc[1] / k, s.acc[2] / k};
}

Vec3 gyrDps(const protocol::NodeSample& s) {
  const double k = protocol::gyrLsbPerDps(2000);
  return {s.gyr[0] / k, s.gyr[1] / k, s.gyr[2] / k};
}

/// The magnetometer reading in the sensor frame, uT.
Vec3 magSensor_uT(const protocol::NodeSample& s) {
  const auto v = protocol::magAxesToSensorFrame(
      {s.mag[0] * protocol::kMagUtPerLsb, s.mag[1] * protocol::kMagUtPerLsb, s.mag[2] * protocol::kMagUtPerLsb});
  return {v[0], v[1], v[2]};
}

TEST(EarthField, PointsNorthAndDown) {
  const Vec3 b = earthField_uT(EarthFieldParams{});
  EXPECT_NEAR(b.norm(), 49.0, 1e-9);
  EXPECT_NEAR(b.x(), 0.0, 1e-9);
  EXPECT_GT(b.y(), 0.0);
  EXPECT_LT(b.z(), 0.0);
  EXPECT_NEAR(std::atan2(-b.z(), b.y()) * kDegPerRad, 64.0, 1e-9);
}

TEST(Quantise, RoundsAndSaturates) {
  bool sat = false;
  EXPECT_EQ(quantise(1.0, 2048.0, -32768, 32767, sat), 2048);
  EXPECT_EQ(quantise(-0.49 / 2048.0, 2048.0, -32768, 32767, sat), 0);
  EXPECT_FALSE(sat);
  EXPECT_EQ(quantise(20.0, 2048.0, -32768, 32767, sat), 32767);
  EXPECT_TRUE(sat);
  sat = false;
  EXPECT_EQ(quantise(-20.0, 2048.0, -32768, 32767, sat), -32768);
  EXPECT_TRUE(sat);
  sat = false;
  EXPECT_EQ(quantise(std::numeric_limits<double>::quiet_NaN(), 1.0, -5, 5, sat), 0);
}

TEST(SimpleMotion, StillSensorsKeepTheirOwnOrientation) {
  SimpleMotion motion(SimpleMotionParams{false, 5.0, 30.0, 3});
  for (std::size_t c = 0; c < 47; ++c) {
    const auto k0 = motion.kinematics(c, 0.0);
    const auto k1 = motion.kinematics(c, 12.5);
    EXPECT_TRUE(k0.q_world_sensor.isApprox(k1.q_world_sensor));
    EXPECT_EQ(k1.angular_velocity_sensor_rad_s, Vec3::Zero());
  }
  EXPECT_GT(motion.baseOrientation(0).angleTo(motion.baseOrientation(1)), 1e-3) << "channels share an orientation";
}

TEST(SimpleMotion, RotatingSensorsTurnAboutTheirOwnAxisAt5To30DegPerSecond) {
  SimpleMotion motion(SimpleMotionParams{true, 5.0, 30.0, 3});
  for (std::size_t c = 0; c < 47; ++c) {
    const Vec3 w = motion.angularVelocity_rad_s(c);
    const double rate_deg_s = w.norm() * kDegPerRad;
    EXPECT_GE(rate_deg_s, 5.0);
    EXPECT_LE(rate_deg_s, 30.0);
    // Integrating the sensor-frame rate over 2 s gives the orientation change.
    const auto k0 = motion.kinematics(c, 1.0);
    const auto k1 = motion.kinematics(c, 3.0);
    const Quat predicted = k0.q_world_sensor * Quat::exp(k0.angular_velocity_sensor_rad_s * 2.0);
    EXPECT_TRUE(predicted.isApprox(k1.q_world_sensor, 1e-9));
  }
}

TEST(SimpleMotion, IsDeterministicInTheSeed) {
  SimpleMotion a(SimpleMotionParams{true, 5.0, 30.0, 11});
  SimpleMotion b(SimpleMotionParams{true, 5.0, 30.0, 11});
  SimpleMotion c(SimpleMotionParams{true, 5.0, 30.0, 12});
  EXPECT_TRUE(a.baseOrientation(4).isApprox(b.baseOrientation(4), 0.0));
  EXPECT_FALSE(a.baseOrientation(4).isApprox(c.baseOrientation(4), 1e-6));
}

TEST(Icm20948Model, AtRestReadsOneGAlongWorldUp) {
  SimpleMotion motion(SimpleMotionParams{false, 5.0, 30.0, 5});
  const Vec3 field = earthField_uT(EarthFieldParams{});
  for (std::size_t c = 0; c < 47; c += 7) {
    Icm20948Model model(Icm20948Params{}, 5, c);
    const auto truth = motion.kinematics(c, 0.0);
    Vec3 acc_sum = Vec3::Zero();
    const int n = 400;
    for (int i = 0; i < n; ++i) acc_sum += accG(model.read(truth, field, i * 1e-3, kOdr_hz, false).sample);
    // Back in the world frame, the mean specific force is +1 g up.
    const Vec3 acc_world = truth.q_world_sensor * (acc_sum / n);
    EXPECT_NEAR(acc_world.x(), 0.0, 0.003);
    EXPECT_NEAR(acc_world.y(), 0.0, 0.003);
    EXPECT_NEAR(acc_world.z(), 9.81 / 9.81, 0.003);
  }
}

TEST(Icm20948Model, MagnetometerSeesEarthsFieldInItsOwnAxes) {
  SimpleMotion motion(SimpleMotionParams{false, 5.0, 30.0, 5});
  const Vec3 field = earthField_uT(EarthFieldParams{});
  for (std::size_t c = 0; c < 47; c += 5) {
    Icm20948Model model(Icm20948Params{}, 5, c);
    const auto truth = motion.kinematics(c, 0.0);
    Vec3 sum = Vec3::Zero();
    const int n = 200;
    for (int i = 0; i < n; ++i) sum += magSensor_uT(model.read(truth, field, i * 0.01, kOdr_hz, true).sample);
    const Vec3 mag_world = truth.q_world_sensor * (sum / n);
    EXPECT_NEAR((mag_world - field).norm(), 0.0, 0.3) << "channel " << c;
  }
}

TEST(Icm20948Model, RepeatsTheMagnetometerBetweenItsSamples) {
  Icm20948Model model(Icm20948Params{}, 1, 0);
  const Vec3 field = earthField_uT(EarthFieldParams{});
  SensorKinematics truth;
  const auto first = model.read(truth, field, 0.0, kOdr_hz, true).sample;
  const auto repeat = model.read(truth, field, 0.001, kOdr_hz, false).sample;
  EXPECT_EQ(first.mag, repeat.mag);
  EXPECT_NE(first.acc, repeat.acc) << "accelerometer noise is fresh every sample";
}

TEST(Icm20948Model, NoiseMatchesTheDatasheetDensities) {
  Icm20948Params params;
  params.gyr_bias_max_dps = 0.0;
  Icm20948Model model(params, 9, 2);
  SensorKinematics truth;  // identity orientation: x and y read 0 g
  const Vec3 field = earthField_uT(EarthFieldParams{});
  const int n = 20000;
  double acc_sq = 0.0;
  double gyr_sq = 0.0;
  double mag_sq = 0.0;
  double mag_mean = 0.0;
  std::vector<double> mag_x;
  for (int i = 0; i < n; ++i) {
    const auto s = model.read(truth, field, i * 1e-3, kOdr_hz, true).sample;
    acc_sq += accG(s).x() * accG(s).x();
    gyr_sq += gyrDps(s).y() * gyrDps(s).y();
    mag_x.push_back(s.mag[0] * protocol::kMagUtPerLsb);
    mag_mean += mag_x.back();
  }
  mag_mean /= n;
  for (double v : mag_x) mag_sq += (v - mag_mean) * (v - mag_mean);
  const double acc_rms_g = std::sqrt(acc_sq / n);
  const double gyr_rms_dps = std::sqrt(gyr_sq / n);
  const double mag_rms_uT = std::sqrt(mag_sq / n);
  EXPECT_NEAR(acc_rms_g, 230e-6 * std::sqrt(500.0), 0.1 * 230e-6 * std::sqrt(500.0));
  EXPECT_NEAR(gyr_rms_dps, 0.015 * std::sqrt(500.0), 0.1 * 0.015 * std::sqrt(500.0));
  EXPECT_NEAR(mag_rms_uT, 0.6, 0.1);
}

TEST(Icm20948Model, GyroscopeReadsTheRotationPlusASmallConstantBias) {
  SimpleMotion motion(SimpleMotionParams{true, 5.0, 30.0, 8});
  const Vec3 field = earthField_uT(EarthFieldParams{});
  Icm20948Model model(Icm20948Params{}, 8, 6);
  const Vec3 bias = model.gyroBias_dps();
  EXPECT_LE(bias.cwiseAbs().maxCoeff(), 1.0);
  EXPECT_GT(bias.norm(), 0.0);
  Vec3 sum = Vec3::Zero();
  const int n = 1000;
  for (int i = 0; i < n; ++i) {
    const double t = i * 1e-3;
    sum += gyrDps(model.read(motion.kinematics(6, t), field, t, kOdr_hz, false).sample);
  }
  const Vec3 expected = motion.angularVelocity_rad_s(6) * kDegPerRad + bias;
  EXPECT_NEAR((sum / n - expected).norm(), 0.0, 0.05);
}

TEST(Icm20948Model, SaturatesAtFullScale) {
  Icm20948Model model(Icm20948Params{}, 1, 0);
  SensorKinematics truth;
  truth.linear_acceleration_world_m_s2 = Vec3(0.0, 0.0, 30.0 * 9.81);
  truth.angular_velocity_sensor_rad_s = Vec3(degToRad(2500.0), 0.0, 0.0);
  const auto r = model.read(truth, earthField_uT(EarthFieldParams{}), 0.0, kOdr_hz, true);
  EXPECT_TRUE(r.saturated);
  EXPECT_EQ(r.sample.acc[2], 32767);
  EXPECT_EQ(r.sample.gyr[0], 32767);
}

TEST(Icm20948Model, TemperatureSitsNear30DegreesAndDriftsSlowly) {
  Icm20948Model model(Icm20948Params{}, 4, 10);
  SensorKinematics truth;
  const Vec3 field = earthField_uT(EarthFieldParams{});
  for (double t : {0.0, 100.0, 300.0}) {
    const auto s = model.read(truth, field, t, kOdr_hz, false).sample;
    const double degC = s.temperature / protocol::kTempLsbPerDegC + protocol::kTempOffsetDegC;
    EXPECT_NEAR(degC, 30.0, 1.8);
    EXPECT_NEAR(degC, model.temperature_degC(t), 0.3);
  }
  EXPECT_NE(model.temperature_degC(0.0), model.temperature_degC(150.0));
  EXPECT_NEAR(model.temperature_degC(0.0), model.temperature_degC(0.1), 1e-3) << "the drift is slow";
}

TEST(Icm20948Model, IsDeterministicPerSeedAndChannel) {
  SensorKinematics truth;
  const Vec3 field = earthField_uT(EarthFieldParams{});
  Icm20948Model a(Icm20948Params{}, 21, 3);
  Icm20948Model b(Icm20948Params{}, 21, 3);
  Icm20948Model other(Icm20948Params{}, 21, 4);
  bool differs = false;
  for (int i = 0; i < 50; ++i) {
    const auto sa = a.read(truth, field, i * 1e-3, kOdr_hz, i % 10 == 0).sample;
    const auto sb = b.read(truth, field, i * 1e-3, kOdr_hz, i % 10 == 0).sample;
    const auto so = other.read(truth, field, i * 1e-3, kOdr_hz, i % 10 == 0).sample;
    ASSERT_EQ(sa, sb);
    differs = differs || !(sa == so);
  }
  EXPECT_TRUE(differs);
}

}  // namespace
}  // namespace imucap::sim
