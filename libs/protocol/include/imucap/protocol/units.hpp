#pragma once
// Conversions from the chips' raw units and axes to SI units in the sensor frame (the ICM-20948's accelerometer and
// gyroscope axes). Facts from the ICM-20948 and AK09916 datasheets.

#include "imucap/protocol/messages.hpp"

#include <array>
#include <cstdint>

namespace imucap::protocol {

/// Accelerometer sensitivity, LSB per g, for a full-scale range of 2, 4, 8 or 16 g (0 for any other value).
constexpr double accLsbPerG(std::uint8_t fsr_g) {
  switch (fsr_g) {
    case 2: return 16384.0;
    case 4: return 8192.0;
    case 8: return 4096.0;
    case 16: return 2048.0;
    default: return 0.0;
  }
}

/// Gyroscope sensitivity, LSB per deg/s, for a full-scale range of 250, 500, 1000 or 2000 deg/s (0 otherwise).
constexpr double gyrLsbPerDps(std::uint16_t fsr_dps) {
  switch (fsr_dps) {
    case 250: return 131.0;
    case 500: return 65.5;
    case 1000: return 32.8;
    case 2000: return 16.4;
    default: return 0.0;
  }
}

/// AK09916: 0.15 uT per LSB, measurement range +-4912 uT.
inline constexpr double kMagUtPerLsb = 0.15;
inline constexpr std::int16_t kMagMaxLsb = 32752;
/// ICM-20948 temperature: degC = (TEMP_OUT - 0) / 333.87 + 21.
inline constexpr double kTempLsbPerDegC = 333.87;
inline constexpr double kTempOffsetDegC = 21.0;

constexpr bool isValidRanges(const SensorRanges& r) {
  return accLsbPerG(r.acc_fsr_g) > 0.0 && gyrLsbPerDps(r.gyr_fsr_dps) > 0.0;
}

/// The AK09916 sits in the ICM-20948 package with its y and z axes opposite to the accelerometer's:
/// sensor-frame field = (mag_x, -mag_y, -mag_z).
constexpr std::array<double, 3> magAxesToSensorFrame(const std::array<double, 3>& chip) {
  return {chip[0], -chip[1], -chip[2]};
}

}  // namespace imucap::protocol
