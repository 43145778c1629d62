#include "imucap/icm20948/driver.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include <fmt/format.h>

namespace imucap::icm20948 {
namespace {

constexpr Register kBankSel{0xFF, reg::kBankSelAddress, "REG_BANK_SEL"};
constexpr std::uint8_t kBurstLength = 23;  // accel 6 + gyro 6 + temp 2 + EXT_SLV_SENS_DATA 9
constexpr std::uint8_t kCheckLength = 8;   // 0x00..0x07: WHO_AM_I .. PWR_MGMT_2
constexpr double kTempLsbPerDegC = 333.87;
constexpr double kTempOffsetDegC = 21.0;

std::uint8_t fsSelGyro(std::uint16_t dps) {
  switch (dps) {
    case 250: return 0;
    case 500: return 1;
    case 1000: return 2;
    default: return 3;
  }
}

std::uint8_t fsSelAccel(std::uint8_t g) {
  switch (g) {
    case 2: return 0;
    case 4: return 1;
    case 8: return 2;
    default: return 3;
  }
}

std::int16_t bigEndian(const std::uint8_t* p) {
  return static_cast<std::int16_t>(static_cast<std::uint16_t>((p[0] << 8) | p[1]));
}

std::int16_t littleEndian(const std::uint8_t* p) {
  return static_cast<std::int16_t>(static_cast<std::uint16_t>((p[1] << 8) | p[0]));
}

bool atLimit(std::int16_t v) {
  return v == std::numeric_limits<std::int16_t>::max() || v == std::numeric_limits<std::int16_t>::min();
}

}  // namespace

Scales scalesFor(std::uint8_t accel_fsr_g, std::uint16_t gyro_fsr_dps) {
  // DS-000189 tables 1 and 2: 16384 LSB/g at +-2 g (halving per range step), 131 LSB/dps at +-250 dps (65.5, 32.8,
  // 16.4 for the larger ranges).
  double acc_lsb_per_g = 2048.0;
  switch (accel_fsr_g) {
    case 2: acc_lsb_per_g = 16384.0; break;
    case 4: acc_lsb_per_g = 8192.0; break;
    case 8: acc_lsb_per_g = 4096.0; break;
    default: break;
  }
  double gyr_lsb_per_dps = 16.4;
  switch (gyro_fsr_dps) {
    case 250: gyr_lsb_per_dps = 131.0; break;
    case 500: gyr_lsb_per_dps = 65.5; break;
    case 1000: gyr_lsb_per_dps = 32.8; break;
    default: break;
  }
  return {kStandardGravity_m_s2 / acc_lsb_per_g, kRadPerDeg / gyr_lsb_per_dps};
}

void toSi(const RawSample& raw, const Scales& scales, const AxisMap& mag_axes, Sample& out) {
  for (int i = 0; i < 3; ++i) {
    const auto k = static_cast<std::size_t>(i);
    out.acc_m_s2[i] = raw.acc[k] * scales.acc_m_s2_per_lsb;
    out.gyr_rad_s[i] = raw.gyr[k] * scales.gyr_rad_s_per_lsb;
    out.mag_uT[i] = mag_axes.sign[k] * raw.mag[mag_axes.source[k]] * ak09916::kUtPerLsb;
  }
  out.temperature_degC = raw.temperature / kTempLsbPerDegC + kTempOffsetDegC;
}

Status checkParams(const DriverParams& p) {
  auto bad = [](std::string what) { return makeError(ErrorCode::InvalidArgument, std::move(what)); };
  if (p.gyro_fsr_dps != 250 && p.gyro_fsr_dps != 500 && p.gyro_fsr_dps != 1000 && p.gyro_fsr_dps != 2000)
    return bad(fmt::format("gyro_fsr_dps {} is not 250, 500, 1000 or 2000", p.gyro_fsr_dps));
  if (p.accel_fsr_g != 2 && p.accel_fsr_g != 4 && p.accel_fsr_g != 8 && p.accel_fsr_g != 16)
    return bad(fmt::format("accel_fsr_g {} is not 2, 4, 8 or 16", p.accel_fsr_g));
  if (p.gyro_dlpf_cfg > 7 || p.accel_dlpf_cfg > 7) return bad("gyro_dlpf_cfg and accel_dlpf_cfg must be 0..7");
  if (p.accel_smplrt_div > 0x0FFF) return bad(fmt::format("accel_smplrt_div {} exceeds 4095", p.accel_smplrt_div));
  if (ak09916::continuousMode(p.mag_rate_hz) == 0)
    return bad(fmt::format("mag_rate_hz {} is not 10, 20, 50 or 100", p.mag_rate_hz));
  for (std::size_t i = 0; i < 3; ++i) {
    if (p.mag_axes.source[i] > 2 || (p.mag_axes.sign[i] != 1 && p.mag_axes.sign[i] != -1))
      return bad("mag_axes: every source must be 0..2 and every sign +1 or -1");
  }
  if (p.write_attempts < 1 || p.poll_attempts < 1) return bad("write_attempts and poll_attempts must be at least 1");
  if (!(p.read_rate_hz > 0.0) || !(p.stuck_after_s > 0.0) || !(p.mag_timeout_s > 0.0) ||
      !(p.check_every_s > 0.0) || !(p.retry_every_s > 0.0))
    return bad("read_rate_hz and the times must be positive");
  if (p.clean_checks_to_clear < 1 || p.changing_reads_to_clear < 1)
    return bad("clean_checks_to_clear and changing_reads_to_clear must be at least 1");
  return ok();
}

std::string InitReport::describe() const {
  std::string out;
  for (const Retry& r : retries) {
    out += fmt::format("{} read back 0x{:02X} after writing 0x{:02X} (attempt {}){}\n", r.register_name,
                       r.read_back, r.wrote, r.attempt, r.recovered ? "; a later attempt held" : "");
  }
  return out;
}

// ---- bus primitives --------------------------------------------------------------------------------------------

Icm20948::Icm20948(SpiBus& bus, const DriverParams& params) : bus_(bus), params_(params) {
  scales_ = scalesFor(params_.accel_fsr_g, params_.gyro_fsr_dps);
  gyro_config_1_ = static_cast<std::uint8_t>((params_.gyro_dlpf_cfg & 0x07) << 3 |
                                             fsSelGyro(params_.gyro_fsr_dps) << 1 | reg::kFchoice);
  accel_config_ = static_cast<std::uint8_t>((params_.accel_dlpf_cfg & 0x07) << 3 |
                                            fsSelAccel(params_.accel_fsr_g) << 1 | reg::kFchoice);
  user_ctrl_ = reg::kI2cIfDis | reg::kI2cMstEn;
  mag_mode_ = ak09916::continuousMode(params_.mag_rate_hz);
  updateHealth();
}

std::uint32_t Icm20948::readsFor(double seconds) const {
  return static_cast<std::uint32_t>(std::max(1.0, std::ceil(seconds * params_.read_rate_hz)));
}

Status Icm20948::transfer(std::span<const std::uint8_t> tx, std::span<std::uint8_t> rx) {
  Status s = bus_.transfer(tx, rx);
  if (!s) {
    bank_ = -1;
    failChip(HealthState::Missing, HealthReason::BusFailed);
  }
  return s;
}

Status Icm20948::selectBank(std::uint8_t bank) {
  if (bank_ == bank) return ok();
  bank_ = -1;
  const auto value = static_cast<std::uint8_t>(bank << 4);
  for (int attempt = 1; attempt <= params_.write_attempts; ++attempt) {
    const std::array<std::uint8_t, 2> w{reg::kBankSelAddress, value};
    std::array<std::uint8_t, 2> rx{};
    if (Status s = transfer(w, rx); !s) return s;
    const std::array<std::uint8_t, 2> r{static_cast<std::uint8_t>(reg::kBankSelAddress | reg::kReadBit), 0};
    if (Status s = transfer(r, rx); !s) return s;
    if (rx[1] == value) {
      bank_ = bank;
      for (Retry& retry : report_.retries)
        if (retry.register_name == kBankSel.name && retry.wrote == value) retry.recovered = true;
      return ok();
    }
    report_.retries.push_back({kBankSel.name, value, rx[1], attempt, false});
    if (attempt == params_.write_attempts) {
      failChip(HealthState::ConfigFailed, HealthReason::ReadBackMismatch, kBankSel.name, value, rx[1]);
    }
  }
  return makeError(ErrorCode::Io, "REG_BANK_SEL did not hold");
}

Result<std::uint8_t> Icm20948::readRegister(const Register& r) {
  if (Status s = selectBank(r.bank); !s) return s.error();
  const std::array<std::uint8_t, 2> tx{static_cast<std::uint8_t>(r.address | reg::kReadBit), 0};
  std::array<std::uint8_t, 2> rx{};
  if (Status s = transfer(tx, rx); !s) return s.error();
  return rx[1];
}

Status Icm20948::writeRegister(const Register& r, std::uint8_t value) {
  if (Status s = selectBank(r.bank); !s) return s;
  const std::array<std::uint8_t, 2> tx{r.address, value};
  std::array<std::uint8_t, 2> rx{};
  return transfer(tx, rx);
}

Status Icm20948::writeChecked(const Register& r, std::uint8_t value) {
  for (int attempt = 1; attempt <= params_.write_attempts; ++attempt) {
    if (Status s = writeRegister(r, value); !s) return s;
    Result<std::uint8_t> back = readRegister(r);
    if (!back) return back.error();
    if (*back == value) {
      for (Retry& retry : report_.retries)
        if (retry.register_name == r.name && retry.wrote == value) retry.recovered = true;
      return ok();
    }
    report_.retries.push_back({r.name, value, *back, attempt, false});
    if (attempt == params_.write_attempts) {
      failChip(HealthState::ConfigFailed, HealthReason::ReadBackMismatch, r.name, value, *back);
      return makeError(ErrorCode::Io, fmt::format("{} did not hold", r.name));
    }
  }
  return makeError(ErrorCode::Internal, "write_attempts < 1");
}

// ---- init ------------------------------------------------------------------------------------------------------

Status Icm20948::probe() {
  // The bank is unknown: select bank 0 without a read-back (an absent chip would fail it as a config fault).
  std::uint8_t who = 0xFF;
  for (int attempt = 1; attempt <= params_.write_attempts; ++attempt) {
    const std::array<std::uint8_t, 2> sel{reg::kBankSelAddress, 0x00};
    std::array<std::uint8_t, 2> rx{};
    if (Status s = transfer(sel, rx); !s) return s;
    const std::array<std::uint8_t, 2> tx{static_cast<std::uint8_t>(reg::kWhoAmI.address | reg::kReadBit), 0};
    if (Status s = transfer(tx, rx); !s) return s;
    who = rx[1];
    if (who == reg::kWhoAmIValue) {
      bank_ = 0;
      return ok();
    }
  }
  if (who == 0xFF) {
    failChip(HealthState::Missing, HealthReason::NoAnswer, reg::kWhoAmI.name, reg::kWhoAmIValue, who);
  } else {
    failChip(HealthState::Missing, HealthReason::WrongId, reg::kWhoAmI.name, reg::kWhoAmIValue, who);
  }
  return makeError(ErrorCode::NotFound, "no ICM-20948 answers");
}

Status Icm20948::resetChip() {
  if (Status s = writeRegister(reg::kPwrMgmt1, reg::kDeviceReset); !s) return s;
  bank_ = 0;  // DEVICE_RESET selects bank 0
  for (int poll = 0; poll < params_.poll_attempts; ++poll) {
    bus_.wait(std::chrono::microseconds(params_.poll_wait_us));
    Result<std::uint8_t> pwr = readRegister(reg::kPwrMgmt1);
    if (!pwr) return pwr.error();
    Result<std::uint8_t> who = readRegister(reg::kWhoAmI);
    if (!who) return who.error();
    if ((*pwr & reg::kDeviceReset) == 0 && *who == reg::kWhoAmIValue) return ok();
  }
  failChip(HealthState::Missing, HealthReason::ResetTimeout, reg::kPwrMgmt1.name, 0x41, 0);
  return makeError(ErrorCode::Timeout, "DEVICE_RESET did not finish");
}

Status Icm20948::configure() {
  // Wake with the auto clock, then everything on; SPI only, I2C master on.
  if (Status s = writeChecked(reg::kPwrMgmt1, reg::kClkAuto); !s) return s;
  bus_.wait(std::chrono::microseconds(params_.poll_wait_us));
  if (Status s = writeChecked(reg::kPwrMgmt2, 0x00); !s) return s;
  if (Status s = writeChecked(reg::kUserCtrl, user_ctrl_); !s) return s;
  if (Status s = writeChecked(reg::kGyroSmplrtDiv, params_.gyro_smplrt_div); !s) return s;
  if (Status s = writeChecked(reg::kGyroConfig1, gyro_config_1_); !s) return s;
  if (Status s = writeChecked(reg::kAccelSmplrtDiv1, static_cast<std::uint8_t>(params_.accel_smplrt_div >> 8)); !s)
    return s;
  if (Status s = writeChecked(reg::kAccelSmplrtDiv2, static_cast<std::uint8_t>(params_.accel_smplrt_div & 0xFF));
      !s)
    return s;
  if (Status s = writeChecked(reg::kAccelConfig, accel_config_); !s) return s;
  return writeChecked(reg::kI2cMstCtrl, reg::kI2cMstClk);
}

Result<std::uint8_t> Icm20948::magTransaction(std::uint8_t mag_register, bool read, std::uint8_t value) {
  if (Result<std::uint8_t> stale = readRegister(reg::kI2cMstStatus); !stale) return stale.error();  // clears it
  const auto addr = static_cast<std::uint8_t>((read ? reg::kSlvRnw : 0) | ak09916::kAddress);
  if (Status s = writeChecked(reg::kI2cSlv4Addr, addr); !s) return s.error();
  if (Status s = writeChecked(reg::kI2cSlv4Reg, mag_register); !s) return s.error();
  if (!read) {
    if (Status s = writeChecked(reg::kI2cSlv4Do, value); !s) return s.error();
  }
  if (Status s = writeRegister(reg::kI2cSlv4Ctrl, reg::kSlvEn); !s) return s.error();  // EN clears itself
  for (int poll = 0; poll < params_.poll_attempts; ++poll) {
    Result<std::uint8_t> status = readRegister(reg::kI2cMstStatus);
    if (!status) return status.error();
    if (*status & reg::kSlv4Done) {
      if (*status & reg::kSlv4Nack) {
        failMag(HealthReason::MagNack, reg::kI2cMstStatus.name, reg::kSlv4Done, *status);
        return makeError(ErrorCode::NotFound, "the AK09916 does not acknowledge");
      }
      if (!read) return std::uint8_t{0};
      return readRegister(reg::kI2cSlv4Di);
    }
    bus_.wait(std::chrono::microseconds(params_.poll_wait_us));
  }
  failMag(HealthReason::MagTimeout, reg::kI2cSlv4Ctrl.name);
  return makeError(ErrorCode::Timeout, "an I2C master transaction did not finish");
}

Status Icm20948::magReadExpect(const Register& r, std::uint8_t expected) {
  Result<std::uint8_t> v = magTransaction(r.address, true, 0);
  if (!v) return v.error();
  if (*v != expected) {
    failMag(HealthReason::MagWrongId, r.name, expected, *v);
    return makeError(ErrorCode::NotFound, fmt::format("{} reads 0x{:02X}", r.name, *v));
  }
  return ok();
}

Status Icm20948::initMagnetometer() {
  // A register of the I2C master that does not hold is the magnetometer's failure here, not the chip's.
  const Health chip_before = chip_;
  Status s = setUpMagnetometer();
  if (!s && mag_.state != HealthState::MagLost) {
    failMag(HealthReason::ReadBackMismatch, chip_.register_name, chip_.expected, chip_.actual);
  }
  if (chip_.state == HealthState::ConfigFailed || chip_.state == HealthState::Missing) {
    if (chip_.reason != HealthReason::BusFailed) chip_ = chip_before;
  }
  updateHealth();
  return s;
}

Status Icm20948::setUpMagnetometer() {
  mag_ok_ = false;
  mag_seen_ = false;
  mag_primed_ = false;
  reads_since_mag_ = 0;
  mag_reads_since_retry_ = 0;
  // SLV0 off while SLV4 works, identify, soft reset, continuous mode (read back), then SLV0 reads ST1..ST2.
  if (Status s = writeChecked(reg::kI2cSlv0Ctrl, 0x00); !s) return s;
  if (Status s = magReadExpect(ak09916::kWia1, ak09916::kWia1Value); !s) return s;
  if (Status s = magReadExpect(ak09916::kWia2, ak09916::kWia2Value); !s) return s;
  if (Result<std::uint8_t> s = magTransaction(ak09916::kCntl3.address, false, ak09916::kSrst); !s) return s.error();
  bus_.wait(std::chrono::microseconds(params_.poll_wait_us));
  std::uint8_t mode = 0;
  for (int attempt = 1; attempt <= params_.write_attempts; ++attempt) {
    if (Result<std::uint8_t> s = magTransaction(ak09916::kCntl2.address, false, mag_mode_); !s) return s.error();
    Result<std::uint8_t> back = magTransaction(ak09916::kCntl2.address, true, 0);
    if (!back) return back.error();
    mode = *back;
    if (mode == mag_mode_) break;
    report_.retries.push_back({ak09916::kCntl2.name, mag_mode_, mode, attempt, false});
  }
  if (mode != mag_mode_) {
    failMag(HealthReason::MagModeNotHeld, ak09916::kCntl2.name, mag_mode_, mode);
    return makeError(ErrorCode::Io, "AK09916 CNTL2 did not hold");
  }
  for (Retry& retry : report_.retries)
    if (retry.register_name == ak09916::kCntl2.name) retry.recovered = true;
  if (Status s = writeChecked(reg::kI2cSlv0Addr, reg::kSlvRnw | ak09916::kAddress); !s) return s;
  if (Status s = writeChecked(reg::kI2cSlv0Reg, ak09916::kSt1.address); !s) return s;
  if (Status s = writeChecked(reg::kI2cSlv0Ctrl, reg::kSlvEn | ak09916::kBlockLength); !s) return s;
  mag_ok_ = true;
  mag_ = kHealthOk;
  return ok();
}

Status Icm20948::init() {
  report_ = InitReport{};
  initialised_ = false;
  bank_ = -1;
  if (Status s = checkParams(params_); !s) {
    failChip(HealthState::ConfigFailed, HealthReason::ReadBackMismatch, "DriverParams");
    return s;
  }
  Status s = probe();
  if (s) s = resetChip();
  if (s) s = configure();
  if (!s) {
    updateHealth();
    return s;
  }
  const Status mag = initMagnetometer();
  report_.magnetometer_ok = mag.hasValue();
  if (Status b = selectBank(0); !b) {
    updateHealth();
    return b;
  }
  initialised_ = true;
  ++inits_;
  // Stuck stays until the data moves again; every other chip condition ended with this init.
  if (chip_.state != HealthState::Stuck) chip_ = kHealthOk;
  range_ = kHealthOk;
  reads_since_check_ = 0;
  reads_since_retry_ = 0;
  clean_checks_ = 0;
  updateHealth();
  return ok();
}

// ---- health ----------------------------------------------------------------------------------------------------

void Icm20948::failChip(HealthState state, HealthReason reason, const char* name, std::uint8_t expected,
                        std::uint8_t actual, std::uint32_t count) {
  chip_ = Health{state, reason, name, expected, actual, count};
  updateHealth();
}

void Icm20948::failMag(HealthReason reason, const char* name, std::uint8_t expected, std::uint8_t actual,
                       std::uint32_t count) {
  mag_ok_ = false;
  mag_ = Health{HealthState::MagLost, reason, name, expected, actual, count};
  updateHealth();
}

void Icm20948::updateHealth() {
  health_ = chip_;
  if (mag_.state > health_.state) health_ = mag_;
  if (range_.state > health_.state) health_ = range_;
}

// ---- sampling --------------------------------------------------------------------------------------------------

void Icm20948::decode(const std::array<std::uint8_t, 24>& rx, Sample& out) {
  const std::uint8_t* d = rx.data() + 1;
  for (std::size_t i = 0; i < 3; ++i) {
    out.raw.acc[i] = bigEndian(d + 2 * i);
    out.raw.gyr[i] = bigEndian(d + 6 + 2 * i);
    out.raw.mag[i] = littleEndian(d + 15 + 2 * i);
  }
  out.raw.temperature = bigEndian(d + 12);
  out.raw.st1 = d[14];
  out.raw.st2 = d[22];
  toSi(out.raw, scales_, params_.mag_axes, out);
}

void Icm20948::checkData(const std::array<std::uint8_t, 24>& rx, Sample& out) {
  const bool same = have_last_data_ && std::equal(last_data_.begin(), last_data_.end(), rx.begin() + 1);
  std::copy(rx.begin() + 1, rx.begin() + 15, last_data_.begin());
  have_last_data_ = true;
  if (same) {
    ++unchanged_reads_;
    changing_reads_ = 0;
  } else {
    unchanged_reads_ = 0;
    ++changing_reads_;
  }
  if (unchanged_reads_ >= readsFor(params_.stuck_after_s)) {
    failChip(HealthState::Stuck, HealthReason::DataUnchanged, reg::kAccelXoutH.name, 0, 0, unchanged_reads_);
  } else if (chip_.state == HealthState::Stuck &&
             changing_reads_ >= static_cast<std::uint32_t>(params_.changing_reads_to_clear)) {
    chip_ = kHealthOk;
  }
  out.valid = chip_.state != HealthState::Stuck;
}

void Icm20948::checkMagnetometer(const std::array<std::uint8_t, 24>& rx, Sample& out) {
  if (!mag_ok_) return;
  const std::uint8_t* m = rx.data() + 16;  // HXL..HZH
  // The first read after the set-up only takes the bytes in (they may be from before it); from then on a change is
  // a new measurement, as is DRDY (visible for one chip tick only: at low read rates most reads miss it).
  const bool changed = mag_primed_ && !std::equal(last_mag_bytes_.begin(), last_mag_bytes_.end(), m);
  std::copy(m, m + 6, last_mag_bytes_.begin());
  mag_primed_ = true;
  if ((out.raw.st1 & ak09916::kDrdy) || changed) {
    out.mag_new = true;
    mag_seen_ = true;
    reads_since_mag_ = 0;
  } else if (++reads_since_mag_ >= readsFor(params_.mag_timeout_s)) {
    failMag(HealthReason::MagNoData, ak09916::kSt1.name, 0, out.raw.st1, reads_since_mag_);
    return;
  }
  out.mag_valid = mag_seen_ && (out.raw.st2 & ak09916::kHofl) == 0;
}

void Icm20948::checkRanges(const Sample& out) {
  range_ = kHealthOk;
  for (std::size_t i = 0; i < 3; ++i) {
    if (atLimit(out.raw.acc[i])) range_ = Health{HealthState::OutOfRange, HealthReason::AccelFullScale, "", 0, 0, 0};
  }
  for (std::size_t i = 0; i < 3 && range_.state == HealthState::Ok; ++i) {
    if (atLimit(out.raw.gyr[i])) range_ = Health{HealthState::OutOfRange, HealthReason::GyroFullScale, "", 0, 0, 0};
  }
  if (range_.state == HealthState::Ok && mag_ok_ && (out.raw.st2 & ak09916::kHofl)) {
    range_ = Health{HealthState::OutOfRange, HealthReason::MagOverflow, "AK09916 ST2", 0, out.raw.st2, 0};
  }
}

void Icm20948::identityCheck() {
  std::array<std::uint8_t, kCheckLength + 1> tx{};
  std::array<std::uint8_t, kCheckLength + 1> rx{};
  tx[0] = reg::kWhoAmI.address | reg::kReadBit;
  if (Status s = transfer(tx, rx); !s) {
    initialised_ = false;
    return;
  }
  const std::uint8_t who = rx[1];
  const std::uint8_t user_ctrl = rx[1 + reg::kUserCtrl.address];
  const std::uint8_t pwr1 = rx[1 + reg::kPwrMgmt1.address];
  const std::uint8_t pwr2 = rx[1 + reg::kPwrMgmt2.address];
  if (std::all_of(rx.begin() + 1, rx.end(), [](std::uint8_t b) { return b == 0xFF; })) {
    initialised_ = false;
    failChip(HealthState::Missing, HealthReason::NoAnswer, reg::kWhoAmI.name, reg::kWhoAmIValue, who);
    return;
  }
  if (who == reg::kWhoAmIValue && pwr1 == (reg::kSleep | reg::kClkAuto) && user_ctrl == 0x00) {
    // Every register at its reset value: the chip lost power or reset itself. Set it up again.
    initialised_ = false;
    reads_since_retry_ = std::numeric_limits<std::uint32_t>::max() - 1;  // at the next read
    return;
  }
  const Register* wrong = nullptr;
  std::uint8_t expected = 0;
  std::uint8_t actual = 0;
  if (who != reg::kWhoAmIValue) {
    wrong = &reg::kWhoAmI, expected = reg::kWhoAmIValue, actual = who;
  } else if (user_ctrl != user_ctrl_) {
    wrong = &reg::kUserCtrl, expected = user_ctrl_, actual = user_ctrl;
  } else if (pwr1 != reg::kClkAuto) {
    wrong = &reg::kPwrMgmt1, expected = reg::kClkAuto, actual = pwr1;
  } else if (pwr2 != 0x00) {
    wrong = &reg::kPwrMgmt2, expected = 0x00, actual = pwr2;
  }
  if (wrong != nullptr) {
    clean_checks_ = 0;
    const std::uint32_t failed = chip_.reason == HealthReason::IdentityCheckFailed ? chip_.count + 1 : 1;
    if (chip_.state <= HealthState::BusErrors) {
      failChip(HealthState::BusErrors, HealthReason::IdentityCheckFailed, wrong->name, expected, actual, failed);
    }
    return;
  }
  if (chip_.state == HealthState::BusErrors && ++clean_checks_ >= params_.clean_checks_to_clear) chip_ = kHealthOk;
}

const Health& Icm20948::sample(Sample& out) {
  out = Sample{};
  if (!initialised_) {
    if (reads_since_retry_ == 0 || reads_since_retry_ >= readsFor(params_.retry_every_s)) {
      reads_since_retry_ = 0;
      if (!init()) {
        reads_since_retry_ = 1;
        return health_;
      }
    } else {
      ++reads_since_retry_;
      return health_;
    }
  }
  if (bank_ != 0 && !selectBank(0)) {
    initialised_ = false;
    updateHealth();
    return health_;
  }
  std::array<std::uint8_t, 24> tx{};
  std::array<std::uint8_t, 24> rx{};
  tx[0] = reg::kAccelXoutH.address | reg::kReadBit;
  if (Status s = transfer(tx, rx); !s) {
    initialised_ = false;
    reads_since_retry_ = 1;
    return health_;
  }
  if (std::all_of(rx.begin() + 1, rx.end(), [](std::uint8_t b) { return b == 0xFF; })) {
    initialised_ = false;
    reads_since_retry_ = 1;
    failChip(HealthState::Missing, HealthReason::NoAnswer, reg::kAccelXoutH.name, 0, 0xFF);
    return health_;
  }
  decode(rx, out);
  checkData(rx, out);
  checkMagnetometer(rx, out);
  checkRanges(out);

  if (++reads_since_check_ >= readsFor(params_.check_every_s)) {
    reads_since_check_ = 0;
    identityCheck();
  }
  // A stuck chip is reset now and then; a lost magnetometer is set up again.
  const bool retry_due = ++reads_since_retry_ >= readsFor(params_.retry_every_s);
  if (retry_due) reads_since_retry_ = 0;
  if (retry_due && initialised_ && chip_.state == HealthState::Stuck) {
    (void)init();
  } else if (initialised_ && !mag_ok_ && ++mag_reads_since_retry_ >= readsFor(params_.retry_every_s)) {
    mag_reads_since_retry_ = 0;
    (void)initMagnetometer();
    (void)selectBank(0);
  }
  updateHealth();
  return health_;
}

}  // namespace imucap::icm20948
