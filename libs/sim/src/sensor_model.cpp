#include "imucap/sim/sensor_model.hpp"

#include "imucap/protocol/units.hpp"
#include "seeded_rng.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace imucap::sim {

Vec3 earthField_uT(const EarthFieldParams& params) {
  const double dip = degToRad(params.dip_deg);
  const double decl = degToRad(params.declination_deg);
  const double horizontal = params.total_uT * std::cos(dip);
  // ENU: north is +y, east is +x, down is -z.
  return {horizontal * std::sin(decl), horizontal * std::cos(decl), -params.total_uT * std::sin(dip)};
}

Vec3 specificForce_sensor_m_s2(const SensorKinematics& truth) {
  // The accelerometer feels the acceleration minus gravity; gravity points down, so at rest it reads +g up.
  const Vec3 specific_force_world = truth.linear_acceleration_world_m_s2 + Vec3(0.0, 0.0, kModelGravity_m_s2);
  return truth.q_world_sensor.inverse() * specific_force_world;
}

std::int16_t quantise(double value, double lsb_per_unit, std::int16_t min_lsb, std::int16_t max_lsb,
                      bool& saturated) noexcept {
  const double lsb = std::round(value * lsb_per_unit);
  if (std::isnan(lsb)) return 0;
  if (lsb <= static_cast<double>(min_lsb)) {
    saturated = true;
    return min_lsb;
  }
  if (lsb >= static_cast<double>(max_lsb)) {
    saturated = true;
    return max_lsb;
  }
  return static_cast<std::int16_t>(lsb);
}

Icm20948Model::Icm20948Model(const Icm20948Params& params, std::uint64_t seed, std::size_t channel)
    : params_(params), rng_(makeRng(seed, RngStream::Sensor, channel)) {
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  for (int i = 0; i < 3; ++i) gyr_bias_dps_[i] = params_.gyr_bias_max_dps * unit(rng_);
  temp_offset_degC_ = params_.temp_spread_degC * unit(rng_);
  temp_phase_rad_ = kPi * unit(rng_);
}

double Icm20948Model::temperature_degC(double t_s) const {
  const double period = params_.temp_drift_period_s > 0.0 ? params_.temp_drift_period_s : 1.0;
  return params_.temp_base_degC + temp_offset_degC_ +
         params_.temp_drift_amplitude_degC * std::sin(2.0 * kPi * t_s / period + temp_phase_rad_);
}

SensorReading Icm20948Model::read(const SensorKinematics& truth, const Vec3& field_world_uT, double t_s,
                                  double odr_hz, bool new_mag) {
  constexpr std::int16_t kMin = std::numeric_limits<std::int16_t>::min();
  constexpr std::int16_t kMax = std::numeric_limits<std::int16_t>::max();
  SensorReading out;
  const Quat q_sensor_world = truth.q_world_sensor.inverse();
  const double bandwidth_hz = std::max(odr_hz, 1.0) / 2.0;

  const Vec3 acc_g = specificForce_sensor_m_s2(truth) / kModelGravity_m_s2;
  const double acc_sigma_g = params_.acc_noise_density_ug_rtHz * 1e-6 * std::sqrt(bandwidth_hz);
  const double acc_lsb_per_g = protocol::accLsbPerG(params_.ranges.acc_fsr_g);

  const Vec3 gyr_dps = truth.angular_velocity_sensor_rad_s * kDegPerRad + gyr_bias_dps_;
  const double gyr_sigma_dps = params_.gyr_noise_density_dps_rtHz * std::sqrt(bandwidth_hz);
  const double gyr_lsb_per_dps = protocol::gyrLsbPerDps(params_.ranges.gyr_fsr_dps);

  for (int i = 0; i < 3; ++i) {
    const auto k = static_cast<std::size_t>(i);
    out.sample.acc[k] = quantise(acc_g[i] + acc_sigma_g * normal_(rng_), acc_lsb_per_g, kMin, kMax, out.saturated);
    out.sample.gyr[k] =
        quantise(gyr_dps[i] + gyr_sigma_dps * normal_(rng_), gyr_lsb_per_dps, kMin, kMax, out.saturated);
  }

  if (new_mag) {
    const Vec3 field_sensor_uT = q_sensor_world * field_world_uT;
    // magAxesToSensorFrame negates y and z, so it is its own inverse.
    const auto chip = protocol::magAxesToSensorFrame({field_sensor_uT.x(), field_sensor_uT.y(), field_sensor_uT.z()});
    bool mag_saturated = false;
    for (std::size_t k = 0; k < 3; ++k) {
      last_mag_[k] = quantise(chip[k] + params_.mag_noise_uT * normal_(rng_), 1.0 / protocol::kMagUtPerLsb,
                              static_cast<std::int16_t>(-protocol::kMagMaxLsb), protocol::kMagMaxLsb,
                              mag_saturated);
    }
    last_mag_saturated_ = mag_saturated;
  }
  out.sample.mag = last_mag_;
  out.saturated = out.saturated || last_mag_saturated_;

  const double temp_degC = temperature_degC(t_s) + params_.temp_noise_degC * normal_(rng_);
  bool temp_saturated = false;
  out.sample.temperature =
      quantise(temp_degC - protocol::kTempOffsetDegC, protocol::kTempLsbPerDegC, kMin, kMax, temp_saturated);
  return out;
}

}  // namespace imucap::sim
