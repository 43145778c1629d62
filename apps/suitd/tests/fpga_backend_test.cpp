// The FPGA backend against a fake capture core: a memory window that follows the documented register map
// (docs/suit.md, "The register map"), whose command path and sample bursts reach 47 emulated chips at once, as the
// shared MOSI and the 47 MISO lanes do.
#include "driver_source.hpp"
#include "fpga_backend.hpp"

#include "imucap/icm20948_emu/emulator.hpp"
#include "imucap/sim/motion.hpp"

#include <gtest/gtest.h>

#include <memory>
#include <vector>

namespace imucap::suitd {
namespace {

using namespace capture;
constexpr std::size_t kLanes = 47;

class FakeCaptureCore final : public RegisterWindow {
 public:
  explicit FakeCaptureCore(const sim::MotionSource& motion) : mem_(kWindowBytes / 4, 0) {
    mem_[kId / 4] = kIdValue;
    mem_[kInfo / 4] = kLanes | (kSampleBytes << 8) | (kVersion << 16);
    for (std::size_t c = 0; c < kLanes; ++c) chips_.push_back(std::make_unique<icm20948_emu::Icm20948Emulator>(sim::Icm20948Params{}, 1, c, motion));
  }
  std::uint32_t read(std::uint32_t offset) override {
    if (offset == kStatus) return front_ ? kFront : 0;
    return mem_[offset / 4];
  }
  void write(std::uint32_t offset, std::uint32_t value) override {
    switch (offset) {
      case kCtrl: mem_[offset / 4] = value & (kSampleEn | kCheckEn); ctrl_writes_.push_back(value); return;
      case kIrqStatus: mem_[offset / 4] &= ~value; return;
      case kCmd: mem_[offset / 4] = value; command(value); return;
      case kIrqEnable: case kSclkHalf: case kCapture: case kCsTiming: case kPeriod: case kCheck: case kExpectLo:
      case kExpectHi: case kMaskLo: case kMaskHi: case kCmdWdata: mem_[offset / 4] = value; return;
      default: return;  // read-only
    }
  }
  /// One scheduled burst (CTRL.SAMPLE_EN): every lane into the back buffer, then the swap.
  void burst() {
    if ((mem_[kCtrl / 4] & kSampleEn) == 0) return;
    const std::uint32_t back = front_ ? kBuffer0 : kBuffer1;
    std::uint64_t present = 0;
    for (std::size_t lane = 0; lane < kLanes; ++lane) {
      std::array<std::uint8_t, 24> tx{0xAD}, rx{};
      chips_[lane]->transfer(tx, rx);
      bool all_ff = true;
      for (std::size_t i = 0; i < 23; ++i) {
        store(back + kLaneSlot * static_cast<std::uint32_t>(lane) + static_cast<std::uint32_t>(i), rx[1 + i]);
        all_ff = all_ff && rx[1 + i] == 0xFF;
      }
      if (!all_ff) present |= std::uint64_t{1} << lane;
    }
    front_ = !front_;
    ++mem_[kSeq / 4];
    mem_[kPresentLo / 4] = static_cast<std::uint32_t>(present);
    mem_[kPresentHi / 4] = static_cast<std::uint32_t>(present >> 32);
    mem_[kIrqStatus / 4] |= kIrqSample;
  }
  void advanceTo(double t_s) { for (auto& c : chips_) c->advanceTo(t_s); }
  icm20948_emu::Icm20948Emulator& chip(std::size_t lane) { return *chips_[lane]; }
  int deviceResets() const { return device_resets_; }
  const std::vector<std::uint32_t>& ctrlWrites() const { return ctrl_writes_; }

 private:
  void store(std::uint32_t byte_offset, std::uint8_t value) {
    std::uint32_t& w = mem_[byte_offset / 4];
    const std::uint32_t shift = 8 * (byte_offset % 4);
    w = (w & ~(0xFFu << shift)) | (std::uint32_t{value} << shift);
  }
  void command(std::uint32_t cmd) {
    const std::uint8_t first = static_cast<std::uint8_t>(cmd);
    const bool is_read = (first & 0x80) != 0;
    std::size_t len = std::max<std::size_t>(1, (cmd >> 8) & 0xF);
    len = std::min<std::size_t>(len, is_read ? 8 : 4);
    std::vector<std::uint8_t> tx(len + 1, 0), rx(len + 1, 0);
    tx[0] = first;
    if (!is_read) {
      for (std::size_t i = 0; i < len; ++i) tx[1 + i] = static_cast<std::uint8_t>(mem_[kCmdWdata / 4] >> (8 * i));
      if (first == 0x06 && (tx[1] & 0x80) != 0) ++device_resets_;  // bank 0 is the only bank the test resets in
    }
    for (std::size_t lane = 0; lane < kLanes; ++lane) {
      chips_[lane]->transfer(tx, rx);
      if (!is_read) continue;
      for (std::size_t i = 0; i < len; ++i) {
        store(kCommandArea + kCommandSlot * static_cast<std::uint32_t>(lane) + static_cast<std::uint32_t>(i), rx[1 + i]);
      }
    }
    mem_[kIrqStatus / 4] |= kIrqCmdDone;
  }

  std::vector<std::uint32_t> mem_;
  std::vector<std::unique_ptr<icm20948_emu::Icm20948Emulator>> chips_;
  bool front_ = false;
  int device_resets_ = 0;
  std::vector<std::uint32_t> ctrl_writes_;
};

DaemonConfig laneConfig() {
  DaemonConfig c;
  c.backend = BackendKind::Fpga;
  for (unsigned lane = 0; lane < kLanes; ++lane) {
    c.sensors.push_back(SensorEntry{0, "lane:" + std::to_string(lane), lane, static_cast<std::uint8_t>(lane)});
  }
  return c;
}

struct Rig {
  Rig() {
    auto window = std::make_unique<FakeCaptureCore>(motion);
    core = window.get();
    backend = std::make_unique<FpgaBackend>(config, std::move(window), false);
  }
  /// One frame at `rate_hz`: the chips run, the core bursts, the daemon reads.
  void frame(protocol::DataFrame& out) {
    ++k;
    const auto t_us = static_cast<std::uint64_t>(k) * 5000;  // 200 Hz
    core->advanceTo(static_cast<double>(t_us) * 1e-6);
    core->burst();
    source->build(t_us, protocol::kAllChannelsMask, 200.0, out);
  }
  sim::SimpleMotion motion{sim::SimpleMotionParams{}, kLanes};
  DaemonConfig config = laneConfig();
  FakeCaptureCore* core = nullptr;
  std::unique_ptr<FpgaBackend> backend;
  std::unique_ptr<DriverFrameSource> source;
  long k = 0;
};

TEST(SuitdFpgaBackend, InitialisesEveryLaneWithOneResetAndStreamsEveryLane) {
  Rig rig;
  ASSERT_TRUE(rig.backend->open(Logger{}));
  rig.source = std::make_unique<DriverFrameSource>(*rig.backend, Logger{});
  EXPECT_EQ(rig.core->deviceResets(), 1);  // the first lane's init; the shared MOSI reset every chip with it
  for (std::size_t lane = 0; lane < kLanes; ++lane) {
    EXPECT_EQ(rig.core->chip(lane).peek(2, 0x01), 0x07) << "GYRO_CONFIG_1 of lane " << lane;
    EXPECT_EQ(rig.backend->sensors()[lane].driver->health().state, icm20948::HealthState::Ok) << lane;
  }
  EXPECT_EQ(rig.core->ctrlWrites().back(), kSampleEn | kCheckEn);
  protocol::DataFrame f;
  for (int i = 0; i < 100; ++i) rig.frame(f);
  EXPECT_EQ(f.presence_mask, protocol::kAllChannelsMask);
  EXPECT_EQ(rig.backend->presentLanes(), protocol::kAllChannelsMask);
  // Each lane's record is that chip's own data (the burst as the core stored it).
  for (std::size_t lane = 0; lane < kLanes; ++lane) {
    const auto hi = rig.core->chip(lane).peek(0, 0x2D);
    EXPECT_EQ(static_cast<std::uint8_t>(static_cast<std::uint16_t>(f.nodes[lane].acc[0]) >> 8), hi) << lane;
    EXPECT_EQ(rig.source->health(lane), protocol::NodeHealth::Ok) << lane;
  }
}

TEST(SuitdFpgaBackend, AnAbsentChipShowsOnItsLaneOnlyAndRejoinsWithoutResettingTheOthers) {
  Rig rig;
  ASSERT_TRUE(rig.backend->open(Logger{}));
  rig.source = std::make_unique<DriverFrameSource>(*rig.backend, Logger{});
  protocol::DataFrame f;
  for (int i = 0; i < 20; ++i) rig.frame(f);
  rig.core->chip(7).faults().absent = true;
  for (int i = 0; i < 60; ++i) rig.frame(f);
  EXPECT_EQ(rig.source->health(7), protocol::NodeHealth::NotResponding);
  EXPECT_EQ(rig.source->sensorHealth(7).state, icm20948::HealthState::Missing);
  EXPECT_EQ(f.presence_mask, protocol::kAllChannelsMask & ~(std::uint64_t{1} << 7));
  for (std::size_t lane = 0; lane < kLanes; ++lane) {
    if (lane != 7) {
      EXPECT_EQ(rig.source->health(lane), protocol::NodeHealth::Ok) << lane;
    }
  }
  // The chip comes back from a power loss: re-initialised on its lane (every second), no DEVICE_RESET sent.
  rig.core->chip(7).powerCycle();
  rig.core->chip(7).faults().absent = false;
  for (int i = 0; i < 400 && rig.source->health(7) != protocol::NodeHealth::Ok; ++i) rig.frame(f);
  EXPECT_EQ(rig.source->health(7), protocol::NodeHealth::Ok) << icm20948::describe(rig.source->sensorHealth(7));
  EXPECT_EQ(rig.core->deviceResets(), 1);
  EXPECT_EQ(rig.core->ctrlWrites().back(), kSampleEn | kCheckEn);  // sampling paused for its setup, then resumed
  for (int i = 0; i < 40; ++i) rig.frame(f);
  EXPECT_EQ(f.presence_mask, protocol::kAllChannelsMask);
  for (std::size_t lane = 0; lane < kLanes; ++lane) EXPECT_EQ(rig.source->health(lane), protocol::NodeHealth::Ok) << lane;
}

TEST(SuitdFpgaBackend, AWindowThatIsNotTheCaptureCoreIsRefused) {
  class Zeros final : public RegisterWindow {
   public:
    std::uint32_t read(std::uint32_t) override { return 0; }
    void write(std::uint32_t, std::uint32_t) override {}
  };
  DaemonConfig config = laneConfig();
  config.uio = "/dev/uio3";
  FpgaBackend backend(config, std::make_unique<Zeros>(), false);
  const Status s = backend.open(Logger{});
  ASSERT_FALSE(s);
  EXPECT_EQ(s.error().message,
            "the UIO window /dev/uio3 is not the imucap capture core (ID 0x00000000, expected 0x494D5543)");
}

}  // namespace
}  // namespace imucap::suitd
