#pragma once
// One calibrated IMU sample in SI units, in the sensor frame.

#include "imucap/core/math.hpp"

namespace imucap::fusion {

struct ImuSample {
  Vec3 gyr_rad_s = Vec3::Zero();  ///< angular rate, rad/s
  Vec3 acc_m_s2 = Vec3::Zero();   ///< specific force, m/s^2 (reads +g upwards when still)
  Vec3 mag_uT = Vec3::Zero();     ///< magnetic field, uT (any consistent unit works)
  bool has_mag = true;            ///< false when the magnetometer had no new sample (or in 6-axis use)
};

}  // namespace imucap::fusion
