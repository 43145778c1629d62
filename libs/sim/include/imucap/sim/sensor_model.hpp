#pragma once
// A model of one ICM-20948 (accelerometer, gyroscope, temperature) with its AK09916 magnetometer: true kinematics
// in, raw int16 registers out, in the chips' own units and axes (protocol/units.hpp).
//
// Noise figures (defaults), all white and Gaussian:
//   accelerometer 230 ug/sqrt(Hz)    ICM-20948 datasheet, "noise power spectral density" (typical)
//   gyroscope     0.015 dps/sqrt(Hz) ICM-20948 datasheet, "rate noise spectral density" (typical)
//   magnetometer  0.6 uT rms / axis  a datasheet-like figure for the AK09916 (4 LSB of 0.15 uT)
//   temperature   0.05 degC rms
// The accelerometer and gyroscope densities are integrated over a noise bandwidth of half the output data rate,
// so at 1000 Hz the accelerometer shows about 5.1 mg rms and the gyroscope about 0.34 dps rms per axis.
// The gyroscope also has a constant per-node bias (the datasheet's initial zero-rate offset is up to +-5 dps;
// the default here is a small +-1 dps, as after the suit's factory trim).

#include "imucap/core/math.hpp"
#include "imucap/protocol/messages.hpp"
#include "imucap/sim/motion.hpp"

#include <array>
#include <cstddef>
#include <cstdint>
#include <random>

namespace imucap::sim {

/// Earth's magnetic field. Defaults: a mid-latitude European site, 49 uT total, dip 64 deg (pointing down), no
/// declination (magnetic north = world y).
struct EarthFieldParams {
  double total_uT = 49.0;
  double dip_deg = 64.0;          ///< inclination below the horizontal
  double declination_deg = 0.0;   ///< magnetic north east of world north
};
/// The field in the ENU world frame, uT.
Vec3 earthField_uT(const EarthFieldParams& params);

struct Icm20948Params {
  protocol::SensorRanges ranges;
  double acc_noise_density_ug_rtHz = 230.0;
  double gyr_noise_density_dps_rtHz = 0.015;
  double mag_noise_uT = 0.6;            ///< rms per axis, per magnetometer sample
  double gyr_bias_max_dps = 1.0;        ///< per-axis constant bias drawn uniformly in [-max, max]
  double temp_base_degC = 30.0;         ///< die temperature of a warmed-up node
  double temp_spread_degC = 1.0;        ///< per-node offset drawn uniformly in [-spread, spread]
  double temp_drift_amplitude_degC = 0.5;
  double temp_drift_period_s = 600.0;   ///< the slow drift is a sine of this period with a per-node phase
  double temp_noise_degC = 0.05;
};

/// Standard gravity as the model uses it.
inline constexpr double kModelGravity_m_s2 = 9.81;

/// What an ideal accelerometer feels: the specific force a - g in the sensor frame, with g = (0, 0, -9.81) ENU,
/// so a sensor at rest reads +9.81 m/s^2 along world up.
Vec3 specificForce_sensor_m_s2(const SensorKinematics& truth);

struct SensorReading {
  protocol::NodeSample sample;
  bool saturated = false;  ///< an accelerometer, gyroscope or magnetometer axis sat at its limit
};

/// Rounds value * lsb_per_unit to the nearest integer and clamps it to [min_lsb, max_lsb]; sets `saturated` when it
/// had to clamp (a NaN reads as 0).
std::int16_t quantise(double value, double lsb_per_unit, std::int16_t min_lsb, std::int16_t max_lsb,
                      bool& saturated) noexcept;

class Icm20948Model {
 public:
  /// `seed` and `channel` fix this node's bias, temperature offset and noise sequence.
  Icm20948Model(const Icm20948Params& params, std::uint64_t seed, std::size_t channel);

  /// One sample at device time `t_s`, output data rate `odr_hz`. The magnetometer is measured only when
  /// `new_mag` is set; otherwise the previous magnetometer value is repeated (zero before the first one).
  SensorReading read(const SensorKinematics& truth, const Vec3& field_world_uT, double t_s, double odr_hz,
                     bool new_mag);

  const Vec3& gyroBias_dps() const { return gyr_bias_dps_; }
  /// The die temperature without noise at t_s, degC.
  double temperature_degC(double t_s) const;

 private:
  Icm20948Params params_;
  std::mt19937_64 rng_;
  std::normal_distribution<double> normal_{0.0, 1.0};
  Vec3 gyr_bias_dps_ = Vec3::Zero();
  double temp_offset_degC_ = 0.0;
  double temp_phase_rad_ = 0.0;
  std::array<std::int16_t, 3> last_mag_{};
  bool last_mag_saturated_ = false;
};

}  // namespace imucap::sim
