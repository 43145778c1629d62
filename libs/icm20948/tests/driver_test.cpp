// The driver against the register-level emulator: the init sequence register by register, samples equal to the
// sensor model's, and every injected fault as that sensor's health with its reason.
#include "imucap/icm20948/driver.hpp"

#include "emulated_bus.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <tuple>
#include <vector>

namespace imucap::icm20948 {
namespace {

using icm20948_emu::Icm20948Emulator;

constexpr std::uint64_t kSeed = 7;
constexpr std::size_t kChannel = 3;

/// Spins every sensor at `rate_deg_s` about its x axis (so that gravity turns in its frame), in the Earth's field.
class Spin final : public sim::MotionSource {
 public:
  explicit Spin(double rate_deg_s) : rate_rad_s_(rate_deg_s * kRadPerDeg) {}
  sim::SensorKinematics kinematics(std::size_t, double t_s) const override {
    sim::SensorKinematics k;
    k.q_world_sensor = Quat::fromAxisAngle(Vec3::UnitX(), rate_rad_s_ * t_s);
    k.angular_velocity_sensor_rad_s = Vec3(rate_rad_s_, 0.0, 0.0);
    k.field_world_uT = Vec3(0.0, 20.0, -40.0);
    return k;
  }

 private:
  double rate_rad_s_;
};

struct Rig {
  explicit Rig(sim::ErrorModel error_model = sim::ErrorModel::Default, double spin_deg_s = 40.0,
               DriverParams params = {})
      : motion(spin_deg_s), model(makeModel(error_model)), chip(model, kSeed, kChannel, motion), bus(chip),
        driver(bus, params) {}

  static sim::Icm20948Params makeModel(sim::ErrorModel error_model) {
    sim::Icm20948Params p;
    p.error_model = error_model;
    return p;
  }

  /// Reads at 1 kHz, half a period off the chip's ticks, `n` times; calls `each` after every read.
  void run(int n, const std::function<void(const Sample&, const Health&)>& each = {}) {
    for (int i = 0; i < n; ++i) {
      ++reads;
      chip.advanceTo((reads + 0.5) / 1000.0);
      const Health& h = driver.sample(last);
      if (each) each(last, h);
    }
  }
  /// Reads until `pred` holds (at most `limit` reads); true when it did.
  bool runUntil(const std::function<bool(const Health&)>& pred, int limit = 5000) {
    for (int i = 0; i < limit; ++i) {
      run(1);
      if (pred(driver.health())) return true;
    }
    return false;
  }

  Spin motion;
  sim::Icm20948Params model;
  Icm20948Emulator chip;
  testing::EmulatedBus bus;
  Icm20948 driver;
  Sample last;
  int reads = 0;
};

bool is(const Health& h, HealthState s, HealthReason r) { return h.state == s && h.reason == r; }

// ---- init ------------------------------------------------------------------------------------------------------

TEST(Icm20948Driver, InitWritesTheDocumentedSequenceAndReadsBackEveryRegister) {
  Rig rig;
  std::vector<std::vector<std::uint8_t>> log;
  rig.bus.logTo(&log);
  ASSERT_TRUE(rig.driver.init().hasValue()) << describe(rig.driver.health());
  EXPECT_EQ(rig.driver.health(), kHealthOk) << describe(rig.driver.health());
  EXPECT_TRUE(rig.driver.lastInitReport().retries.empty());

  // Every register write as (bank, address, value), following REG_BANK_SEL; and whether a read of it came next.
  struct Write {
    int bank;
    int address;
    int value;
  };
  std::vector<Write> writes;
  std::vector<bool> read_back;
  int bank = -1;
  for (std::size_t i = 0; i < log.size(); ++i) {
    const auto& t = log[i];
    if (t.size() != 2 || (t[0] & 0x80)) continue;
    const bool next_reads_it = i + 1 < log.size() && log[i + 1][0] == (t[0] | 0x80);
    if (t[0] == 0x7F) {
      bank = t[1] >> 4;
      continue;
    }
    writes.push_back({bank, t[0], t[1]});
    read_back.push_back(next_reads_it);
  }
  // The sequence of docs/suit.md, "The register setup": (bank, register, value); SLV4 transfers in between.
  const std::vector<std::tuple<int, int, int>> expected{
      {0, 0x06, 0x80},                  // PWR_MGMT_1: DEVICE_RESET
      {0, 0x06, 0x01},                  // PWR_MGMT_1: awake, auto clock
      {0, 0x07, 0x00},                  // PWR_MGMT_2: accelerometer and gyroscope on
      {0, 0x03, 0x30},                  // USER_CTRL: I2C_IF_DIS | I2C_MST_EN
      {2, 0x00, 0x00},                  // GYRO_SMPLRT_DIV: 1.1 kHz
      {2, 0x01, 0x07},                  // GYRO_CONFIG_1: DLPF 0, +-2000 dps, FCHOICE
      {2, 0x10, 0x00}, {2, 0x11, 0x00}, // ACCEL_SMPLRT_DIV: 1.125 kHz
      {2, 0x14, 0x07},                  // ACCEL_CONFIG: DLPF 0, +-16 g, FCHOICE
      {3, 0x01, 0x07},                  // I2C_MST_CTRL: 345.6 kHz
      {3, 0x05, 0x00},                  // I2C_SLV0_CTRL off
      {3, 0x13, 0x8C}, {3, 0x14, 0x00}, {3, 0x15, 0x80},              // SLV4: read WIA1
      {3, 0x13, 0x8C}, {3, 0x14, 0x01}, {3, 0x15, 0x80},              // SLV4: read WIA2
      {3, 0x13, 0x0C}, {3, 0x14, 0x32}, {3, 0x16, 0x01}, {3, 0x15, 0x80},  // SLV4: CNTL3 soft reset
      {3, 0x13, 0x0C}, {3, 0x14, 0x31}, {3, 0x16, 0x08}, {3, 0x15, 0x80},  // SLV4: CNTL2 100 Hz
      {3, 0x13, 0x8C}, {3, 0x14, 0x31}, {3, 0x15, 0x80},              // SLV4: read CNTL2 back
      {3, 0x03, 0x8C}, {3, 0x04, 0x10}, {3, 0x05, 0x89},              // SLV0: read 9 bytes from ST1
  };
  ASSERT_EQ(writes.size(), expected.size());
  for (std::size_t i = 0; i < expected.size(); ++i) {
    const auto [b, a, v] = expected[i];
    EXPECT_EQ(writes[i].bank, b) << "write " << i;
    EXPECT_EQ(writes[i].address, a) << "write " << i;
    EXPECT_EQ(writes[i].value, v) << "write " << i;
    // I2C_SLV4_CTRL's EN clears itself when the transfer is done (the driver polls I2C_MST_STATUS instead);
    // DEVICE_RESET is followed by its poll of PWR_MGMT_1.
    const bool self_clearing = b == 3 && a == 0x15;
    EXPECT_EQ(read_back[i], !self_clearing) << "write " << i << " read back";
  }
  // And the chips hold it.
  EXPECT_EQ(rig.chip.peek(0, 0x7F), 0x00);
  EXPECT_EQ(rig.chip.peek(0, 0x06), 0x01);
  EXPECT_EQ(rig.chip.peek(0, 0x03), 0x30);
  EXPECT_EQ(rig.chip.peek(2, 0x01), 0x07);
  EXPECT_EQ(rig.chip.peek(2, 0x14), 0x07);
  EXPECT_EQ(rig.chip.peek(3, 0x05), 0x89);
  EXPECT_EQ(rig.chip.peekMagnetometer(0x31), 0x08);
  EXPECT_DOUBLE_EQ(rig.chip.sampleRate_hz(), 1100.0);
}

TEST(Icm20948Driver, AFlippedReadBackIsRetriedAndReported) {
  Rig rig;
  auto& f = rig.chip.faults();
  f.read_flip_bank = 2;
  f.read_flip_address = 0x01;  // GYRO_CONFIG_1
  f.read_flips = 1;
  ASSERT_TRUE(rig.driver.init().hasValue());
  const InitReport& report = rig.driver.lastInitReport();
  ASSERT_EQ(report.retries.size(), 1u);
  EXPECT_STREQ(report.retries[0].register_name, "GYRO_CONFIG_1");
  EXPECT_EQ(report.retries[0].wrote, 0x07);
  EXPECT_EQ(report.retries[0].read_back, 0x06);
  EXPECT_TRUE(report.retries[0].recovered);
  EXPECT_NE(report.describe().find("GYRO_CONFIG_1 read back 0x06 after writing 0x07 (attempt 1)"), std::string::npos)
      << report.describe();
  EXPECT_EQ(rig.driver.health(), kHealthOk);
}

TEST(Icm20948Driver, ALostWriteIsRetried) {
  Rig rig;
  rig.chip.faults().lost_writes = 3;  // the bank select, DEVICE_RESET and the wake-up
  ASSERT_TRUE(rig.driver.init().hasValue());
  const InitReport& report = rig.driver.lastInitReport();
  ASSERT_EQ(report.retries.size(), 1u);
  EXPECT_STREQ(report.retries[0].register_name, "PWR_MGMT_1");
  EXPECT_EQ(report.retries[0].read_back, 0x41);
  EXPECT_TRUE(report.retries[0].recovered);
}

TEST(Icm20948Driver, WritesThatNeverStickFailTheConfiguration) {
  Rig rig;
  rig.chip.faults().writes_ignored = true;
  EXPECT_FALSE(rig.driver.init().hasValue());
  const Health& h = rig.driver.health();
  EXPECT_TRUE(is(h, HealthState::ConfigFailed, HealthReason::ReadBackMismatch)) << describe(h);
  EXPECT_EQ(describe(h), "config failed: PWR_MGMT_1 read back 0x41 after writing 0x01, on every attempt");
  EXPECT_EQ(rig.driver.lastInitReport().retries.size(), 3u);
}

// ---- samples ---------------------------------------------------------------------------------------------------

TEST(Icm20948Driver, SamplesAreTheModelsValuesInTheChipsEncoding) {
  Rig rig;
  ASSERT_TRUE(rig.driver.init().hasValue());
  // The reference: the same model (seed, channel), read at every tick of the 1.1 kHz clock, the AK09916's
  // 100 Hz measurement on every 11th tick (docs/suit.md, "The emulator").
  sim::Icm20948Model reference(rig.model, kSeed, kChannel);
  reference.setRanges({16, 2000});
  const Scales scales = scalesFor(16, 2000);
  int tick = 0;
  sim::SensorReading at_tick;
  int mag_new = 0;
  rig.run(500, [&](const Sample& s, const Health& h) {
    ASSERT_EQ(h, kHealthOk) << describe(h);
    const double t = rig.chip.now_s();
    while ((tick + 1) / 1100.0 <= t) {
      ++tick;
      at_tick = reference.read(rig.motion.kinematics(kChannel, tick / 1100.0), tick / 1100.0, 1100.0, tick % 11 == 0);
    }
    ASSERT_TRUE(s.valid);
    EXPECT_EQ(s.raw.acc, at_tick.sample.acc);
    EXPECT_EQ(s.raw.gyr, at_tick.sample.gyr);
    EXPECT_EQ(s.raw.temperature, at_tick.sample.temperature);
    EXPECT_EQ(s.raw.mag, at_tick.sample.mag);
    for (int i = 0; i < 3; ++i) {
      const auto k = static_cast<std::size_t>(i);
      EXPECT_DOUBLE_EQ(s.acc_m_s2[i], at_tick.sample.acc[k] * scales.acc_m_s2_per_lsb);
      EXPECT_DOUBLE_EQ(s.gyr_rad_s[i], at_tick.sample.gyr[k] * scales.gyr_rad_s_per_lsb);
    }
    mag_new += s.mag_new ? 1 : 0;
  });
  // 100 Hz for half a second; a measurement whose DRDY fell between two reads is still found by its new bytes.
  EXPECT_GE(mag_new, 48);
  EXPECT_LE(mag_new, 51);
}

TEST(Icm20948Driver, AnIdealChipReadsTheTruthWithinHalfALsbAndTheMagnetometerInTheAccelerometerFrame) {
  Rig rig(sim::ErrorModel::Off);
  ASSERT_TRUE(rig.driver.init().hasValue());
  const Scales scales = scalesFor(16, 2000);
  rig.run(300, [&](const Sample& s, const Health&) {
    ASSERT_TRUE(s.valid);
    // The registers hold the last tick's values: compare with the truth there.
    const double t_tick = std::floor(rig.chip.now_s() * 1100.0) / 1100.0;
    const sim::SensorKinematics truth = rig.motion.kinematics(kChannel, t_tick);
    const Vec3 gyr = truth.angular_velocity_sensor_rad_s;
    const Vec3 acc = sim::specificForce_sensor_m_s2(truth) * (kStandardGravity_m_s2 / sim::kModelGravity_m_s2);
    EXPECT_LE((s.gyr_rad_s - gyr).cwiseAbs().maxCoeff(), 0.5 * scales.gyr_rad_s_per_lsb + 1e-12);
    EXPECT_LE((s.acc_m_s2 - acc).cwiseAbs().maxCoeff(), 0.5 * scales.acc_m_s2_per_lsb + 1e-12);
    if (s.mag_valid) {
      // The field of the last measurement (every 11th tick), in the sensor (accelerometer) frame.
      const double t_mag = std::floor(rig.chip.now_s() * 100.0) / 100.0;
      const sim::SensorKinematics at_mag = rig.motion.kinematics(kChannel, t_mag);
      const Vec3 field = at_mag.q_world_sensor.inverse() * at_mag.field_world_uT;
      EXPECT_LE((s.mag_uT - field).cwiseAbs().maxCoeff(), 0.5 * ak09916::kUtPerLsb + 1e-9);
    }
  });
  EXPECT_TRUE(rig.last.mag_valid);
}

// ---- faults ----------------------------------------------------------------------------------------------------

TEST(Icm20948Driver, NoChipIsMissingAndAChipThatComesBackIsReinitialised) {
  Rig rig;
  rig.chip.faults().absent = true;
  EXPECT_FALSE(rig.driver.init().hasValue());
  EXPECT_TRUE(is(rig.driver.health(), HealthState::Missing, HealthReason::NoAnswer));
  EXPECT_NE(describe(rig.driver.health()).find("0xFF"), std::string::npos);

  rig.chip.faults().absent = false;
  ASSERT_TRUE(rig.runUntil([](const Health& h) { return h == kHealthOk; }));
  const auto inits = rig.driver.initCount();
  // It goes away while streaming, then comes back powered up afresh.
  rig.chip.faults().absent = true;
  rig.run(1);
  EXPECT_TRUE(is(rig.driver.health(), HealthState::Missing, HealthReason::NoAnswer)) << describe(rig.driver.health());
  EXPECT_FALSE(rig.last.valid);
  rig.run(100);
  rig.chip.powerCycle();
  rig.chip.faults().absent = false;
  ASSERT_TRUE(rig.runUntil([](const Health& h) { return h == kHealthOk; }, 1500));
  EXPECT_EQ(rig.driver.initCount(), inits + 1);
  rig.run(50);
  EXPECT_TRUE(rig.last.valid);
  EXPECT_TRUE(rig.last.mag_valid);
}

TEST(Icm20948Driver, AChipThatResetItselfIsSetUpAgain) {
  Rig rig;
  ASSERT_TRUE(rig.driver.init().hasValue());
  rig.run(10);
  rig.chip.powerCycle();  // too short for the driver to see it gone
  ASSERT_TRUE(rig.runUntil([&](const Health&) { return rig.driver.initCount() == 2; }, 300));
  rig.run(50);
  EXPECT_EQ(rig.driver.health(), kHealthOk) << describe(rig.driver.health());
  EXPECT_TRUE(rig.last.mag_valid);
}

TEST(Icm20948Driver, AMagnetometerThatNacksIsMagLostAndTheRestStreams) {
  Rig rig;
  rig.chip.faults().mag_nack = true;
  ASSERT_TRUE(rig.driver.init().hasValue());
  const Health& h = rig.driver.health();
  EXPECT_TRUE(is(h, HealthState::MagLost, HealthReason::MagNack)) << describe(h);
  EXPECT_NE(describe(h).find("does not acknowledge"), std::string::npos);
  rig.run(20);
  EXPECT_TRUE(rig.last.valid);
  EXPECT_FALSE(rig.last.mag_valid);
  EXPECT_EQ(rig.driver.chipHealth(), kHealthOk);
}

TEST(Icm20948Driver, AMagnetometerThatStopsAfterAResetIsMagLostWithCntl2) {
  Rig rig;
  rig.chip.faults().mag_stops_after_reset = true;
  ASSERT_TRUE(rig.driver.init().hasValue());
  const Health& h = rig.driver.health();
  EXPECT_TRUE(is(h, HealthState::MagLost, HealthReason::MagModeNotHeld)) << describe(h);
  EXPECT_EQ(describe(h),
            "mag lost: AK09916 CNTL2 read back 0x00 after writing 0x08 (the magnetometer stays in power-down)");
}

TEST(Icm20948Driver, AMagnetometerThatStopsMeasuringIsFoundAndSetUpAgain) {
  Rig rig;
  ASSERT_TRUE(rig.driver.init().hasValue());
  rig.run(100);
  rig.chip.resetMagnetometer();  // a brown-out: back to power-down
  ASSERT_TRUE(rig.runUntil([](const Health& h) { return h.state == HealthState::MagLost; }, 300));
  EXPECT_TRUE(is(rig.driver.health(), HealthState::MagLost, HealthReason::MagNoData))
      << describe(rig.driver.health());
  EXPECT_TRUE(rig.last.valid);
  ASSERT_TRUE(rig.runUntil([](const Health& h) { return h == kHealthOk; }, 1500));
  int mag_new = 0;
  rig.run(100, [&](const Sample& s, const Health&) { mag_new += s.mag_new ? 1 : 0; });
  EXPECT_GE(mag_new, 9);
}

TEST(Icm20948Driver, StuckDataIsStuckUntilItMovesAgain) {
  Rig rig;
  ASSERT_TRUE(rig.driver.init().hasValue());
  rig.run(10);
  rig.chip.faults().stuck = true;
  ASSERT_TRUE(rig.runUntil([](const Health& h) { return h.state == HealthState::Stuck; }, 200));
  EXPECT_TRUE(is(rig.driver.health(), HealthState::Stuck, HealthReason::DataUnchanged));
  EXPECT_FALSE(rig.last.valid);
  rig.run(1500);  // a reset on the way does not clear it
  EXPECT_EQ(rig.driver.health().state, HealthState::Stuck) << describe(rig.driver.health());
  rig.chip.faults().stuck = false;
  ASSERT_TRUE(rig.runUntil([](const Health& h) { return h == kHealthOk; }, 100));
  EXPECT_TRUE(rig.last.valid);
}

TEST(Icm20948Driver, AMagneticOverflowIsOutOfRange) {
  Rig rig;
  ASSERT_TRUE(rig.driver.init().hasValue());
  rig.chip.faults().mag_overflow = true;
  ASSERT_TRUE(rig.runUntil([](const Health& h) { return h.state == HealthState::OutOfRange; }, 100));
  EXPECT_TRUE(is(rig.driver.health(), HealthState::OutOfRange, HealthReason::MagOverflow));
  EXPECT_FALSE(rig.last.mag_valid);
  EXPECT_TRUE(rig.last.valid);
  rig.chip.faults().mag_overflow = false;
  ASSERT_TRUE(rig.runUntil([](const Health& h) { return h == kHealthOk; }, 100));
}

TEST(Icm20948Driver, AGyroscopeAtFullScaleIsOutOfRange) {
  DriverParams p;
  p.gyro_fsr_dps = 250;
  Rig rig(sim::ErrorModel::Default, 400.0, p);
  ASSERT_TRUE(rig.driver.init().hasValue());
  rig.run(5);
  EXPECT_TRUE(is(rig.driver.health(), HealthState::OutOfRange, HealthReason::GyroFullScale))
      << describe(rig.driver.health());
  EXPECT_EQ(rig.last.raw.gyr[0], 32767);
}

TEST(Icm20948Driver, ALaneWithBitErrorsShowsBusErrorsUntilItIsClean) {
  Rig rig;
  ASSERT_TRUE(rig.driver.init().hasValue());
  rig.chip.faults().miso_bit_error_rate = 0.01;
  ASSERT_TRUE(rig.runUntil([](const Health& h) { return h.state == HealthState::BusErrors; }, 2000));
  EXPECT_EQ(rig.driver.health().reason, HealthReason::IdentityCheckFailed);
  EXPECT_NE(describe(rig.driver.health()).find("identity check read"), std::string::npos);
  rig.chip.faults().miso_bit_error_rate = 0.0;
  ASSERT_TRUE(rig.runUntil([](const Health& h) { return h == kHealthOk; }, 3000)) << describe(rig.driver.health());
}

TEST(Icm20948Driver, BadParamsAreRefusedByName) {
  DriverParams p;
  p.mag_rate_hz = 30;
  const Status s = checkParams(p);
  ASSERT_FALSE(s.hasValue());
  EXPECT_NE(s.error().message.find("mag_rate_hz 30"), std::string::npos);
  p = {};
  p.mag_axes.sign[1] = 0;
  EXPECT_FALSE(checkParams(p).hasValue());
  EXPECT_TRUE(checkParams(DriverParams{}).hasValue());
}

TEST(Icm20948Driver, TheMagnetometerAxisMapIsAParameter) {
  RawSample raw;
  raw.mag = {100, 200, 300};
  Sample s;
  toSi(raw, scalesFor(16, 2000), kMagAxesDatasheet, s);
  EXPECT_EQ(s.mag_uT, Vec3(15.0, -30.0, -45.0));
  toSi(raw, scalesFor(16, 2000), kMagAxesSwappedXY, s);
  EXPECT_EQ(s.mag_uT, Vec3(30.0, 15.0, -45.0));
  toSi(raw, scalesFor(16, 2000), kMagAxesAsIs, s);
  EXPECT_EQ(s.mag_uT, Vec3(15.0, 30.0, 45.0));
}

}  // namespace
}  // namespace imucap::icm20948

namespace imucap::icm20948 {
namespace {

// Read at 200 Hz (the suit daemon's default rate), DRDY is in the data for one of the chip's 1.1 kHz ticks only, so
// most read phases never see it: a magnetometer sample must also be found by its bytes changing, from the first
// measurement after the set-up on.
TEST(Icm20948Driver, AtTwoHundredHertzTheMagnetometerIsFoundAtEveryReadPhase) {
  DriverParams params;
  params.read_rate_hz = 200.0;
  for (int phase = 0; phase < 20; ++phase) {
    Rig rig(sim::ErrorModel::Default, 40.0, params);
    ASSERT_TRUE(rig.driver.init());
    int mag_new = 0;
    for (int i = 1; i <= 100; ++i) {
      rig.chip.advanceTo(0.001 + (i + phase / 20.0) * 0.005);
      const Health& h = rig.driver.sample(rig.last);
      EXPECT_NE(h.state, HealthState::MagLost) << "phase " << phase << ", read " << i << ": " << describe(h);
      if (rig.last.mag_new) ++mag_new;
    }
    EXPECT_GE(mag_new, 45) << "phase " << phase;  // 100 Hz: a new sample every other read
  }
}

}  // namespace
}  // namespace imucap::icm20948
