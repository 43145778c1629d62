#pragma once
// Synthetic IMU data with known truth for the filter tests: a motion given by its angular rate in the sensor frame,
// an ideal sensor plus optional bias, noise, magnetic disturbance and linear acceleration.

#include "imucap/core/math.hpp"
#include "imucap/fusion/sample.hpp"

#include <cmath>
#include <functional>
#include <random>
#include <vector>

namespace imucap::fusion::testing {

struct Scenario {
  double rate_hz = 200.0;
  double duration_s = 60.0;
  Quat q_start;                                            ///< q_world_sensor at t = 0
  std::function<Vec3(double)> omega_sensor = [](double) -> Vec3 { return Vec3::Zero(); };  ///< rad/s at time t
  Vec3 gyro_bias_rad_s = Vec3::Zero();
  double gyro_noise_rad_s = 0.002;
  double acc_noise_m_s2 = 0.02;
  double mag_noise_uT = 0.2;
  /// Earth field in ENU, uT: 20 uT north, 44 uT down (dip ~ 65 deg).
  Vec3 field_world_uT = Vec3(0.0, 20.0, -44.0);
  /// Extra world-frame field at time t (a disturbance), uT.
  std::function<Vec3(double)> disturbance_world_uT = [](double) -> Vec3 { return Vec3::Zero(); };
  /// Linear acceleration of the sensor in the world frame at time t, m/s^2.
  std::function<Vec3(double)> lin_acc_world = [](double) -> Vec3 { return Vec3::Zero(); };
  unsigned seed = 1;
};

struct Recording {
  std::vector<ImuSample> samples;
  std::vector<Quat> truth;  ///< q_world_sensor per sample
};

inline Recording simulate(const Scenario& sc) {
  Recording r;
  std::mt19937 rng(sc.seed);
  std::normal_distribution<double> n01(0.0, 1.0);
  auto noise = [&](double s) -> Vec3 {
    const double x = n01(rng), y = n01(rng), z = n01(rng);  // sequenced, so the data is the same everywhere
    return Vec3(x, y, z) * s;
  };
  const double dt = 1.0 / sc.rate_hz;
  const auto n = static_cast<std::size_t>(sc.duration_s * sc.rate_hz);
  Quat q = sc.q_start;
  constexpr int kSub = 8;  // sub-steps of the true motion between samples
  for (std::size_t i = 0; i < n; ++i) {
    const double t = static_cast<double>(i) * dt;
    if (i > 0) {
      for (int k = 0; k < kSub; ++k) {
        const double tm = t - dt + (k + 0.5) * dt / kSub;
        q = q * Quat::exp(sc.omega_sensor(tm) * (dt / kSub));
      }
    }
    // The gyroscope reports the rate over the last interval (its mean, here at the midpoint).
    const Vec3 w = sc.omega_sensor(i > 0 ? t - 0.5 * dt : t);
    ImuSample s;
    s.gyr_rad_s = w + sc.gyro_bias_rad_s + noise(sc.gyro_noise_rad_s);
    const Vec3 f_world = Vec3(0.0, 0.0, kStandardGravity_m_s2) + sc.lin_acc_world(t);
    s.acc_m_s2 = q.inverse() * f_world + noise(sc.acc_noise_m_s2);
    s.mag_uT = q.inverse() * (sc.field_world_uT + sc.disturbance_world_uT(t)) + noise(sc.mag_noise_uT);
    r.samples.push_back(s);
    r.truth.push_back(q);
  }
  return r;
}

/// A varied motion: rotation about all axes, with pauses.
inline Vec3 wobble(double t) {
  const double on = std::fmod(t, 20.0) < 15.0 ? 1.0 : 0.0;
  return on * Vec3(0.8 * std::sin(0.7 * t), 0.6 * std::sin(0.43 * t + 1.0), 0.9 * std::cos(0.31 * t));
}

}  // namespace imucap::fusion::testing
