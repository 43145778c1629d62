#pragma once
// The ICM-20948 driver: one sensor over an SpiBus. init() configures the chip and its AK09916 and reads back every
// register it writes; sample() reads one 23-byte burst (accelerometer 6, gyroscope 6, temperature 2, the AK09916's
// ST1..ST2 9 as the I2C master fetched them), scales it to SI units and keeps the sensor's health. A sensor that
// fails is probed again every `retry_every_reads` reads and re-initialised when it answers. docs/suit.md gives the
// register sequence, the timing and the health states.
//
// The sample path (sample()) allocates nothing and makes one transaction (two on the reads that run the identity
// check); init() and its report may allocate.

#include "imucap/core/math.hpp"
#include "imucap/core/result.hpp"
#include "imucap/icm20948/health.hpp"
#include "imucap/icm20948/registers.hpp"
#include "imucap/icm20948/spi_bus.hpp"

#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace imucap::icm20948 {

/// A signed permutation of axes: out[i] = sign[i] * in[source[i]].
struct AxisMap {
  std::array<std::uint8_t, 3> source{0, 1, 2};
  std::array<std::int8_t, 3> sign{1, 1, 1};
  friend bool operator==(const AxisMap&, const AxisMap&) = default;
};

/// The AK09916's axes in the accelerometer's frame as the datasheet draws them (DS-000189, "Orientation of axes"):
/// x along x, y and z opposite. The default, and what the host assumes of raw magnetometer values
/// (protocol::magAxesToSensorFrame).
inline constexpr AxisMap kMagAxesDatasheet{{0, 1, 2}, {1, -1, -1}};
/// x and y swapped, z opposite: the MPU-9250/AK8963 arrangement that some ICM-20948 drivers carry over.
inline constexpr AxisMap kMagAxesSwappedXY{{1, 0, 2}, {1, 1, -1}};
/// The AK09916's own axes, unchanged.
inline constexpr AxisMap kMagAxesAsIs{{0, 1, 2}, {1, 1, 1}};

struct DriverParams {
  std::uint16_t gyro_fsr_dps = 2000;   ///< 250, 500, 1000 or 2000
  std::uint8_t accel_fsr_g = 16;       ///< 2, 4, 8 or 16
  /// GYRO_DLPFCFG 0..7 (0: 196.6 Hz 3-dB bandwidth) and ACCEL_DLPFCFG 0..7 (0: 246 Hz): DS-000189 tables 16, 18.
  std::uint8_t gyro_dlpf_cfg = 0;
  std::uint8_t accel_dlpf_cfg = 0;
  /// Output data rates: gyroscope 1.1 kHz / (1 + div), accelerometer 1.125 kHz / (1 + div) (12 bits).
  std::uint8_t gyro_smplrt_div = 0;
  std::uint16_t accel_smplrt_div = 0;
  unsigned mag_rate_hz = 100;          ///< AK09916 continuous mode: 10, 20, 50 or 100 Hz
  AxisMap mag_axes = kMagAxesDatasheet;
  /// How often each register write is tried (written and read back) before init gives up.
  int write_attempts = 3;
  /// Polls of DEVICE_RESET and of an I2C master transaction before they count as failed, and the wait between.
  int poll_attempts = 20;
  std::uint32_t poll_wait_us = 1000;
  /// The rate the caller calls sample() at, Hz; the read counts below follow from it and the times.
  double read_rate_hz = 1000.0;
  double stuck_after_s = 0.1;          ///< identical data for this long: Stuck (a real chip's noise moves every read)
  double mag_timeout_s = 0.1;          ///< no new magnetometer sample for this long: MagLost
  double check_every_s = 0.1;          ///< the identity check (WHO_AM_I and the power and user registers)
  double retry_every_s = 1.0;          ///< a failed sensor (or its magnetometer) is re-initialised this often
  int clean_checks_to_clear = 10;      ///< BusErrors clears after this many identity checks in a row pass
  int changing_reads_to_clear = 10;    ///< Stuck clears after the data changed on this many reads in a row
};

/// The raw registers of one read, in the chips' own units and axes (the magnetometer in the AK09916's).
struct RawSample {
  std::array<std::int16_t, 3> acc{};
  std::array<std::int16_t, 3> gyr{};
  std::int16_t temperature = 0;
  std::array<std::int16_t, 3> mag{};
  std::uint8_t st1 = 0;
  std::uint8_t st2 = 0;
};

struct Sample {
  RawSample raw;
  bool valid = false;       ///< the accelerometer, gyroscope and temperature values below are this read's
  bool mag_valid = false;   ///< the magnetometer holds a measurement (not overflowed, the AK09916 set up)
  bool mag_new = false;     ///< a new magnetometer measurement arrived with this read
  Vec3 acc_m_s2 = Vec3::Zero();   ///< accelerometer frame
  Vec3 gyr_rad_s = Vec3::Zero();  ///< accelerometer frame
  Vec3 mag_uT = Vec3::Zero();     ///< mapped into the accelerometer frame by DriverParams::mag_axes
  double temperature_degC = 0.0;
};

/// One register write that did not read back as written on its first try.
struct Retry {
  const char* register_name = "";
  std::uint8_t wrote = 0;
  std::uint8_t read_back = 0;
  int attempt = 0;       ///< 1-based attempt that failed
  bool recovered = false;  ///< a later attempt read back right
};

struct InitReport {
  std::vector<Retry> retries;
  bool magnetometer_ok = false;
  std::string describe() const;  ///< one line per retry, "" when there was none
};

/// The scale factors of a configuration.
struct Scales {
  double acc_m_s2_per_lsb = 0.0;
  double gyr_rad_s_per_lsb = 0.0;
};
Scales scalesFor(std::uint8_t accel_fsr_g, std::uint16_t gyro_fsr_dps);
/// Raw -> SI as sample() does it (temperature: degC = TEMP_OUT / 333.87 + 21).
void toSi(const RawSample& raw, const Scales& scales, const AxisMap& mag_axes, Sample& out);

/// Checks a DriverParams: every field in its range, with a message naming the first that is not.
Status checkParams(const DriverParams& params);

class Icm20948 {
 public:
  /// `bus` must outlive the driver; params must pass checkParams (a bad one leaves the sensor ConfigFailed).
  Icm20948(SpiBus& bus, const DriverParams& params);

  /// Resets and configures the chip and its magnetometer. Fails (and sets health) when the chip is missing or a
  /// register does not keep its value after every attempt; a magnetometer that fails leaves the sensor usable
  /// (health MagLost) and the call succeeds.
  Status init();
  const InitReport& lastInitReport() const { return report_; }

  /// One read. Returns the sensor's health after it; `out.valid` says whether out's values are this read's.
  const Health& sample(Sample& out);

  /// The most severe condition present.
  const Health& health() const { return health_; }
  /// Each condition on its own: the chip (missing, config, stuck, bus errors), the magnetometer, the ranges.
  const Health& chipHealth() const { return chip_; }
  const Health& magHealth() const { return mag_; }
  const Health& rangeHealth() const { return range_; }
  /// How many times init() has succeeded (the first time and every re-initialisation).
  std::uint64_t initCount() const { return inits_; }
  const DriverParams& params() const { return params_; }

 private:
  Status transfer(std::span<const std::uint8_t> tx, std::span<std::uint8_t> rx);
  Status selectBank(std::uint8_t bank);
  Result<std::uint8_t> readRegister(const Register& r);
  Status writeRegister(const Register& r, std::uint8_t value);
  Status writeChecked(const Register& r, std::uint8_t value);
  Status probe();
  Status resetChip();
  Status configure();
  Status initMagnetometer();
  Status setUpMagnetometer();
  Result<std::uint8_t> magTransaction(std::uint8_t mag_register, bool read, std::uint8_t value);
  Status magReadExpect(const Register& r, std::uint8_t expected);
  void failChip(HealthState state, HealthReason reason, const char* name = "", std::uint8_t expected = 0,
                std::uint8_t actual = 0, std::uint32_t count = 0);
  void failMag(HealthReason reason, const char* name = "", std::uint8_t expected = 0, std::uint8_t actual = 0,
               std::uint32_t count = 0);
  void identityCheck();
  void updateHealth();
  void decode(const std::array<std::uint8_t, 24>& rx, Sample& out);
  void checkData(const std::array<std::uint8_t, 24>& rx, Sample& out);
  void checkMagnetometer(const std::array<std::uint8_t, 24>& rx, Sample& out);
  void checkRanges(const Sample& out);
  std::uint32_t readsFor(double seconds) const;

  SpiBus& bus_;
  DriverParams params_;
  Scales scales_;
  std::uint8_t gyro_config_1_ = 0;
  std::uint8_t accel_config_ = 0;
  std::uint8_t user_ctrl_ = 0;
  std::uint8_t mag_mode_ = 0;

  int bank_ = -1;  // the bank selected, -1 when unknown
  bool initialised_ = false;
  bool mag_ok_ = false;
  std::array<std::uint8_t, 14> last_data_{};
  bool have_last_data_ = false;
  std::uint32_t unchanged_reads_ = 0;
  std::uint32_t changing_reads_ = 0;
  bool mag_seen_ = false;  // a measurement arrived since the magnetometer was set up
  bool mag_primed_ = false;  // last_mag_bytes_ holds a read made since the set-up
  std::uint32_t reads_since_mag_ = 0;
  std::array<std::uint8_t, 6> last_mag_bytes_{};
  std::uint32_t reads_since_check_ = 0;
  std::uint32_t reads_since_retry_ = 0;
  std::uint32_t mag_reads_since_retry_ = 0;
  int clean_checks_ = 0;
  std::uint64_t inits_ = 0;

  Health chip_;
  Health mag_{HealthState::MagLost, HealthReason::NotInitialised, "", 0, 0, 0};
  Health range_ = kHealthOk;
  Health health_;
  InitReport report_;
};

}  // namespace imucap::icm20948
