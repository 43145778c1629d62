// The ICM-20948 / AK09916 model and the simple motion source.

#include "imucap/protocol/units.hpp"
#include "imucap/sim/motion.hpp"
#include "imucap/sim/magnetic_field.hpp"
#include "imucap/sim/sensor_model.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>

namespace imucap::sim {
namespace {

constexpr double kOdr_hz = 1000.0;

SimpleMotionParams simple(bool rotate, double min_rate_deg_s, double max_rate_deg_s, std::uint64_t seed) {
  SimpleMotionParams p;
  p.rotate = rotate;
  p.min_rate_deg_s = min_rate_deg_s;
  p.max_rate_deg_s = max_rate_deg_s;
  p.seed = seed;
  return p;
}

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
  SimpleMotion motion(simple(false, 5.0, 30.0, 3));
  for (std::size_t c = 0; c < 47; ++c) {
    const auto k0 = motion.kinematics(c, 0.0);
    const auto k1 = motion.kinematics(c, 12.5);
    EXPECT_TRUE(k0.q_world_sensor.isApprox(k1.q_world_sensor));
    EXPECT_EQ(k1.angular_velocity_sensor_rad_s, Vec3::Zero());
  }
  EXPECT_GT(motion.baseOrientation(0).angleTo(motion.baseOrientation(1)), 1e-3) << "channels share an orientation";
}

TEST(SimpleMotion, RotatingSensorsTurnAboutTheirOwnAxisAt5To30DegPerSecond) {
  SimpleMotion motion(simple(true, 5.0, 30.0, 3));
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
  SimpleMotion a(simple(true, 5.0, 30.0, 11));
  SimpleMotion b(simple(true, 5.0, 30.0, 11));
  SimpleMotion c(simple(true, 5.0, 30.0, 12));
  EXPECT_TRUE(a.baseOrientation(4).isApprox(b.baseOrientation(4), 0.0));
  EXPECT_FALSE(a.baseOrientation(4).isApprox(c.baseOrientation(4), 1e-6));
}

/// Every error term off but white noise (the densities and the magnetometer's noise stay).
Icm20948Params noiseOnly() {
  Icm20948Params p;
  p.gyro = GyroErrorParams{p.gyro.noise_density_dps_rtHz, 0.0, 0.0, 0.0, 0.0, 0.0};
  p.accel = AccelErrorParams{p.accel.noise_density_ug_rtHz, 0.0, 0.0, 0.0, 0.0};
  p.mag = MagErrorParams{p.mag.noise_uT, 0.0, 0.0, 0.0};
  return p;
}

Icm20948Params ideal() {
  Icm20948Params p;
  p.error_model = ErrorModel::Off;
  return p;
}

/// Standard deviation of one axis over n samples at odr_hz.
template <typename Axis>
double stdOf(Icm20948Model& model, const SensorKinematics& truth, double odr_hz, int n, Axis axis) {
  double sum = 0.0;
  double sq = 0.0;
  for (int i = 0; i < n; ++i) {
    const double v = axis(model.read(truth, i / odr_hz, odr_hz, true).sample);
    sum += v;
    sq += v * v;
  }
  const double mean = sum / n;
  return std::sqrt(sq / n - mean * mean);
}

TEST(Icm20948Model, AnIdealSensorAtRestReadsGravityUpAndTheFieldExactly) {
  SimpleMotion motion(simple(false, 5.0, 30.0, 5));
  for (std::size_t c = 0; c < 47; c += 3) {
    Icm20948Model model(ideal(), 5, c);
    const auto truth = motion.kinematics(c, 0.0);
    const auto s = model.read(truth, 0.0, kOdr_hz, true).sample;
    // Within half an LSB of the quantisation: 1/4096 g, 0.075 uT.
    EXPECT_LT((truth.q_world_sensor * accG(s) - Vec3::UnitZ()).norm(), std::sqrt(3.0) * 0.5 / 2048.0 + 1e-12);
    EXPECT_LT((truth.q_world_sensor * magSensor_uT(s) - earthField_uT({})).norm(), 0.075 * std::sqrt(3.0) + 1e-9);
    EXPECT_EQ(gyrDps(s), Vec3::Zero());
  }
}

TEST(Icm20948Model, AtRestTheAccelerometerReadsGravityThroughItsDrawnErrors) {
  SimpleMotion motion(simple(false, 5.0, 30.0, 5));
  const Icm20948Params p;
  for (std::size_t c = 0; c < 47; c += 7) {
    Icm20948Model model(p, 5, c);
    const auto truth = motion.kinematics(c, 0.0);
    Vec3 sum = Vec3::Zero();
    const int n = 400;
    for (int i = 0; i < n; ++i) sum += accG(model.read(truth, i * 1e-3, kOdr_hz, false).sample);
    const SensorErrors& e = model.errors();
    const Vec3 up_sensor = truth.q_world_sensor.inverse() * Vec3::UnitZ();
    // The temperature term is below 1 mg (0.8 mg/degC over a 0.5 degC drift).
    EXPECT_LT((sum / n - (e.acc_sensitivity * up_sensor + e.acc_bias_g)).norm(), 0.002) << "channel " << c;
    // The errors stay within the datasheet figures.
    EXPECT_LE(e.acc_bias_g.cwiseAbs().maxCoeff(), 0.025);
    EXPECT_LE((e.acc_sensitivity - Mat3::Identity()).diagonal().cwiseAbs().maxCoeff(), 0.005);
    EXPECT_GT(e.acc_bias_g.norm(), 0.0);
  }
}

TEST(Icm20948Model, NoiseHasTheConfiguredDensityAtEveryRate) {
  SensorKinematics truth;  // identity orientation: x and y read 0 g
  truth.field_world_uT = earthField_uT({});
  for (const double odr_hz : {200.0, 1000.0}) {
    Icm20948Model model(noiseOnly(), 9, 2);
    const int n = 20000;
    const double bw_hz = 0.5 * odr_hz;
    const double acc_g = stdOf(model, truth, odr_hz, n, [](const auto& s) { return accG(s).x(); });
    const double gyr_dps = stdOf(model, truth, odr_hz, n, [](const auto& s) { return gyrDps(s).y(); });
    const double mag_uT = stdOf(model, truth, odr_hz, n, [](const auto& s) { return magSensor_uT(s).z(); });
    EXPECT_NEAR(acc_g, 230e-6 * std::sqrt(bw_hz), 0.05 * 230e-6 * std::sqrt(bw_hz)) << odr_hz << " Hz";
    EXPECT_NEAR(gyr_dps, 0.015 * std::sqrt(bw_hz), 0.05 * 0.015 * std::sqrt(bw_hz)) << odr_hz << " Hz";
    EXPECT_NEAR(mag_uT, 0.6, 0.05);
  }
}

TEST(Icm20948Model, AnIdealGyroscopeIntegratesBackToTheTrueOrientation) {
  SimpleMotion motion(simple(true, 20.0, 30.0, 8));
  const double odr_hz = 1000.0;
  for (std::size_t c = 0; c < 47; c += 9) {
    Icm20948Model model(ideal(), 8, c);
    Quat q = motion.kinematics(c, 0.0).q_world_sensor;
    const int n = 4000;
    for (int i = 0; i < n; ++i) {
      const double t = i / odr_hz;
      const Vec3 w_rad_s = gyrDps(model.read(motion.kinematics(c, t), t, odr_hz, false).sample) * kRadPerDeg;
      q = q * Quat::exp(w_rad_s / odr_hz);
    }
    // 4 s at 20..30 deg/s; the 16-bit rounding (0.061 deg/s steps at 2000 deg/s) is all that is left.
    EXPECT_LT(radToDeg(q.angleTo(motion.kinematics(c, n / odr_hz).q_world_sensor)), 0.15) << "channel " << c;
  }
}

TEST(Icm20948Model, TheGyroscopeReadsTheRateThroughItsScaleCrossAxisAndBias) {
  SimpleMotion motion(simple(true, 25.0, 30.0, 8));
  Icm20948Params p;
  p.gyro.bias_walk_dps_rts = 0.0;
  p.gyro.bias_tempco_dps_degC = 0.0;
  Icm20948Model model(p, 8, 6);
  const SensorErrors& e = model.errors();
  EXPECT_LE(e.gyr_bias_dps.cwiseAbs().maxCoeff(), 1.0);
  const Mat3 off = e.gyr_sensitivity - Mat3::Identity();
  EXPECT_LE(off.diagonal().cwiseAbs().maxCoeff(), 0.015);
  EXPECT_LE((off - Mat3(off.diagonal().asDiagonal())).cwiseAbs().maxCoeff(), 0.02);
  EXPECT_GT((off - Mat3(off.diagonal().asDiagonal())).cwiseAbs().maxCoeff(), 0.0);
  Vec3 sum = Vec3::Zero();
  const int n = 2000;
  for (int i = 0; i < n; ++i) {
    const double t = i * 1e-3;
    sum += gyrDps(model.read(motion.kinematics(6, t), t, kOdr_hz, false).sample);
  }
  const Vec3 expected = e.gyr_sensitivity * (motion.angularVelocity_rad_s(6) * kDegPerRad) + e.gyr_bias_dps;
  EXPECT_NEAR((sum / n - expected).norm(), 0.0, 0.03);
}

TEST(Icm20948Model, HardAndSoftIronMakeTheConfiguredEllipsoid) {
  Icm20948Params p = noiseOnly();
  p.mag = MagErrorParams{0.0, 80.0, 0.05, 0.03};
  Icm20948Model model(p, 3, 12);
  const SensorErrors& e = model.errors();
  const Vec3 field_world = earthField_uT({});
  EXPECT_LE(e.mag_hard_iron_uT.cwiseAbs().maxCoeff(), 80.0);
  EXPECT_GT(e.mag_hard_iron_uT.norm(), 1.0);
  EXPECT_TRUE(e.mag_soft_iron.isApprox(e.mag_soft_iron.transpose(), 0.0)) << "soft iron is symmetric";
  SimpleMotion motion(simple(true, 25.0, 30.0, 1));
  Vec3 sum = Vec3::Zero();  // of the raw readings
  const Mat3 inverse = e.mag_soft_iron.inverse();
  const int n = 3000;
  double worst = 0.0;
  for (int i = 0; i < n; ++i) {
    // Orientations spread over the sphere: every channel's base orientation, turning.
    const SensorKinematics k = motion.kinematics(static_cast<std::size_t>(i) % 47, i * 0.37);
    const Vec3 m = magSensor_uT(model.read(k, i * 1e-3, kOdr_hz, true).sample);
    sum += m;
    // Undoing hard then soft iron lands on the sphere of the field's magnitude (within the 0.15 uT LSB).
    worst = std::max(worst, std::abs((inverse * (m - e.mag_hard_iron_uT)).norm() - field_world.norm()));
    const Vec3 expected = e.mag_soft_iron * (k.q_world_sensor.inverse() * field_world) + e.mag_hard_iron_uT;
    ASSERT_LT((m - expected).cwiseAbs().maxCoeff(), 0.075 + 1e-9);
  }
  EXPECT_LT(worst, 0.2);
  // The raw readings are far off the Earth's sphere: the hard iron moves its centre.
  EXPECT_GT((sum / n).norm(), 0.5 * e.mag_hard_iron_uT.norm());
}

TEST(Icm20948Model, TheGyroBiasRandomWalkGrowsAsTheSquareRootOfTime) {
  Icm20948Params p;
  p.gyro.bias_walk_dps_rts = 1e-3;
  SensorKinematics truth;
  const std::size_t models = 300;
  const double rate_hz = 50.0;
  double sq_16 = 0.0;
  double sq_64 = 0.0;
  for (std::size_t c = 0; c < models; ++c) {
    Icm20948Model model(p, 77, c);
    const Vec3 start = model.gyroBias_dps();
    for (int i = 0; i <= static_cast<int>(64 * rate_hz); ++i) {
      model.read(truth, i / rate_hz, rate_hz, false);
      if (i == static_cast<int>(16 * rate_hz)) sq_16 += (model.gyroBias_dps() - start).squaredNorm() / 3.0;
    }
    sq_64 += (model.gyroBias_dps() - start).squaredNorm() / 3.0;
  }
  const double sigma_16 = std::sqrt(sq_16 / models);
  const double sigma_64 = std::sqrt(sq_64 / models);
  EXPECT_NEAR(sigma_16, 1e-3 * 4.0, 0.1 * 1e-3 * 4.0);
  EXPECT_NEAR(sigma_64, 1e-3 * 8.0, 0.1 * 1e-3 * 8.0);
  EXPECT_NEAR(sigma_64 / sigma_16, 2.0, 0.25);
}

TEST(Icm20948Model, RepeatsTheMagnetometerBetweenItsSamples) {
  Icm20948Model model(Icm20948Params{}, 1, 0);
  SensorKinematics truth;
  truth.field_world_uT = earthField_uT({});
  const auto first = model.read(truth, 0.0, kOdr_hz, true).sample;
  const auto repeat = model.read(truth, 0.001, kOdr_hz, false).sample;
  EXPECT_EQ(first.mag, repeat.mag);
  EXPECT_NE(first.acc, repeat.acc) << "accelerometer noise is fresh every sample";
}

TEST(Icm20948Model, SaturatesAtFullScale) {
  Icm20948Model model(Icm20948Params{}, 1, 0);
  SensorKinematics truth;
  truth.linear_acceleration_world_m_s2 = Vec3(0.0, 0.0, 30.0 * 9.81);
  truth.angular_velocity_sensor_rad_s = Vec3(degToRad(2500.0), 0.0, 0.0);
  const auto r = model.read(truth, 0.0, kOdr_hz, true);
  EXPECT_TRUE(r.saturated);
  EXPECT_EQ(r.sample.acc[2], 32767);
  EXPECT_EQ(r.sample.gyr[0], 32767);
  // A smaller range saturates earlier: 8 g reads its limit at 10 g.
  Icm20948Params p = ideal();
  p.ranges.acc_fsr_g = 8;
  Icm20948Model small(p, 1, 0);
  truth.linear_acceleration_world_m_s2 = Vec3(0.0, 0.0, 9.0 * 9.81);
  truth.angular_velocity_sensor_rad_s = Vec3::Zero();
  const auto s = small.read(truth, 0.0, kOdr_hz, true);
  EXPECT_TRUE(s.saturated);
  EXPECT_EQ(s.sample.acc[2], 32767);
}

TEST(Icm20948Model, TemperatureSitsNear30DegreesAndDriftsSlowly) {
  Icm20948Model model(Icm20948Params{}, 4, 10);
  SensorKinematics truth;
  for (double t : {0.0, 100.0, 300.0}) {
    const auto s = model.read(truth, t, kOdr_hz, false).sample;
    const double degC = s.temperature / protocol::kTempLsbPerDegC + protocol::kTempOffsetDegC;
    EXPECT_NEAR(degC, 30.0, 1.8);
    EXPECT_NEAR(degC, model.temperature_degC(t), 0.3);
  }
  EXPECT_NE(model.temperature_degC(0.0), model.temperature_degC(150.0));
  EXPECT_NEAR(model.temperature_degC(0.0), model.temperature_degC(0.1), 1e-3) << "the drift is slow";
}

TEST(Icm20948Model, TheBiasesFollowTheTemperature) {
  Icm20948Params p;
  p.gyro.bias_walk_dps_rts = 0.0;
  p.temperature.drift_amplitude_degC = 5.0;
  p.temperature.drift_period_s = 100.0;
  Icm20948Model model(p, 4, 10);
  SensorKinematics truth;
  const SensorErrors& e = model.errors();
  auto meanGyro = [&](double t0) {
    Vec3 sum = Vec3::Zero();
    for (int i = 0; i < 400; ++i) sum += gyrDps(model.read(truth, t0 + i * 1e-4, kOdr_hz, false).sample);
    return Vec3(sum / 400.0);
  };
  for (const double t : {0.0, 25.0, 50.0, 75.0}) {
    const double delta = model.temperature_degC(t) - (p.temperature.base_degC + e.temp_offset_degC);
    EXPECT_LT((meanGyro(t) - (e.gyr_bias_dps + delta * e.gyr_tempco_dps_degC)).norm(), 0.04) << "t " << t;
  }
}

TEST(Icm20948Model, IsDeterministicPerSeedAndChannel) {
  SensorKinematics truth;
  truth.field_world_uT = earthField_uT({});
  Icm20948Model a(Icm20948Params{}, 21, 3);
  Icm20948Model b(Icm20948Params{}, 21, 3);
  Icm20948Model other(Icm20948Params{}, 21, 4);
  bool differs = false;
  for (int i = 0; i < 50; ++i) {
    const auto sa = a.read(truth, i * 1e-3, kOdr_hz, i % 10 == 0).sample;
    const auto sb = b.read(truth, i * 1e-3, kOdr_hz, i % 10 == 0).sample;
    const auto so = other.read(truth, i * 1e-3, kOdr_hz, i % 10 == 0).sample;
    ASSERT_EQ(sa, sb);
    differs = differs || !(sa == so);
  }
  EXPECT_TRUE(differs);
  EXPECT_EQ(a.errors().mag_hard_iron_uT, b.errors().mag_hard_iron_uT);
}

TEST(MagneticField, AHorizontalGradientTurnsTheHeadingBetweenPointsApartAndHasNoSources) {
  MagneticEnvironment env;
  env.gradient_uT_per_m = horizontalGradient(20.0, env.earth);
  env.gradient_origin_m = Vec3(1.0, 2.0, 0.0);
  const Mat3& g = env.gradient_uT_per_m;
  EXPECT_NEAR(g.trace(), 0.0, 1e-12);                   // no divergence
  EXPECT_NEAR((g - g.transpose()).norm(), 0.0, 1e-12);  // no curl
  const Vec3 earth = earthField_uT(env.earth);
  EXPECT_NEAR((magneticField_uT(env, env.gradient_origin_m) - earth).norm(), 0.0, 1e-12);
  const auto heading_deg = [](const Vec3& b) { return kDegPerRad * std::atan2(b.x(), b.y()); };
  double largest_turn_deg = 0.0;
  for (int k = 0; k < 8; ++k) {
    // 20 cm from the origin in any horizontal direction: the field changes by 20 % of 49 uT per metre.
    const double a = k * kPi / 4.0;
    const Vec3 p = env.gradient_origin_m + 0.2 * Vec3(std::cos(a), std::sin(a), 0.0);
    const Vec3 b = magneticField_uT(env, p);
    EXPECT_NEAR((b - earth).norm(), 0.2 * 0.2 * env.earth.total_uT, 1e-9) << k;
    EXPECT_NEAR(b.z(), earth.z(), 1e-12);
    largest_turn_deg = std::max(largest_turn_deg, std::abs(heading_deg(b) - heading_deg(earth)));
  }
  EXPECT_GT(largest_turn_deg, 4.0);
  EXPECT_LT(largest_turn_deg, 5.5);
}

TEST(MagneticField, ADipoleAddsItsFieldNearItAndLittleFarAway) {
  MagneticEnvironment env;
  env.dipoles.push_back(MagneticDipole{Vec3(1.0, 0.0, 1.0), Vec3(0.0, 0.0, 1.0), 0.05});
  const Vec3 earth = earthField_uT(env.earth);
  // On the axis at 30 cm: mu0/4pi * 2m / r^3 = 0.1 * 2 / 0.027 = 7.41 uT along the moment.
  const Vec3 on_axis = magneticField_uT(env, Vec3(1.0, 0.0, 1.3)) - earth;
  EXPECT_NEAR(on_axis.z(), 0.2 / 0.027, 1e-6);
  EXPECT_NEAR(on_axis.head<2>().norm(), 0.0, 1e-9);
  // Beside it (equator), half as strong and opposite.
  const Vec3 beside = magneticField_uT(env, Vec3(1.3, 0.0, 1.0)) - earth;
  EXPECT_NEAR(beside.z(), -0.1 / 0.027, 1e-6);
  // At 3 m it is under 0.01 uT; inside the core it stays finite.
  EXPECT_LT((magneticField_uT(env, Vec3(4.0, 0.0, 1.0)) - earth).norm(), 0.01);
  EXPECT_TRUE(magneticField_uT(env, Vec3(1.0, 0.0, 1.0)).allFinite());
}

}  // namespace
}  // namespace imucap::sim
