// Per-frame fault decisions, the status model and parameter checks.

#include "fault_injector.hpp"
#include "status_model.hpp"

#include "imucap/sim/simulated_suit.hpp"

#include <gtest/gtest.h>

#include <map>

namespace imucap::sim {
namespace {

TEST(FaultInjector, NoFaultsByDefault) {
  FaultInjector f(FaultParams{}, 1);
  for (int i = 0; i < 1000; ++i) ASSERT_EQ(f.next(), FrameFault::None);
}

TEST(FaultInjector, EachFaultHappensAboutAsOftenAsAsked) {
  FaultParams p;
  p.loss = 0.1;
  p.duplicate = 0.05;
  p.corrupt = 0.02;
  FaultInjector f(p, 3);
  std::map<FrameFault, int> count;
  const int n = 100000;
  for (int i = 0; i < n; ++i) ++count[f.next()];
  EXPECT_NEAR(count[FrameFault::Drop] / double(n), 0.10, 0.005);
  EXPECT_NEAR(count[FrameFault::Duplicate] / double(n), 0.05, 0.004);
  EXPECT_NEAR(count[FrameFault::Corrupt] / double(n), 0.02, 0.003);
  EXPECT_EQ(count[FrameFault::Reorder], 0);
}

TEST(FaultInjector, AReorderedFrameIsAlwaysFollowedByACleanOne) {
  FaultParams p;
  p.loss = 0.2;
  p.reorder = 0.2;
  p.duplicate = 0.2;
  FaultInjector f(p, 5);
  FrameFault previous = FrameFault::None;
  int reorders = 0;
  for (int i = 0; i < 50000; ++i) {
    const FrameFault current = f.next();
    if (previous == FrameFault::Reorder) {
      ASSERT_EQ(current, FrameFault::None) << "frame " << i;
    }
    if (current == FrameFault::Reorder) ++reorders;
    previous = current;
  }
  EXPECT_GT(reorders, 1000);
}

TEST(FaultInjector, IsDeterministicInTheSeed) {
  FaultParams p;
  p.loss = 0.3;
  p.reorder = 0.3;
  FaultInjector a(p, 9);
  FaultInjector b(p, 9);
  for (int i = 0; i < 1000; ++i) ASSERT_EQ(a.next(), b.next());
}

TEST(FaultInjector, CorruptsOnlyThePayload) {
  FaultParams p;
  p.corrupt = 1.0;
  FaultInjector f(p, 2);
  for (int i = 0; i < 1000; ++i) {
    const std::size_t offset = f.corruptOffset(988);
    ASSERT_GE(offset, protocol::kHeaderSize);
    ASSERT_LT(offset, 988 - protocol::kCrcSize);
    ASSERT_NE(f.corruptMask(), 0);
  }
}

TEST(FaultInjector, DropoutWindows) {
  FaultParams p;
  p.dropouts = {NodeDropout{3, 1.0, 0.5}, NodeDropout{40, 0.0, 2.0}};
  FaultInjector f(p, 1);
  EXPECT_EQ(f.dropoutMask(0.5), std::uint64_t{1} << 40);
  EXPECT_EQ(f.dropoutMask(1.2), (std::uint64_t{1} << 40) | (std::uint64_t{1} << 3));
  EXPECT_EQ(f.dropoutMask(1.5), std::uint64_t{1} << 40);
  EXPECT_EQ(f.dropoutMask(2.5), 0u);
}

TEST(StatusModel, BatteryDrainsFromNinetyFivePercentAndFasterWhileStreaming) {
  StatusModel idle(StatusModelParams{}, 1);
  StatusModel busy(StatusModelParams{}, 1);
  const SteadyTime t0{};
  idle.advance(t0, false);
  busy.advance(t0, true);
  EXPECT_EQ(idle.batteryPercent(), 95);
  idle.advance(t0 + std::chrono::hours(1), false);
  busy.advance(t0 + std::chrono::hours(1), true);
  EXPECT_LT(idle.batteryPercent(), 95);
  EXPECT_LT(busy.batteryPercent(), idle.batteryPercent());
  EXPECT_LT(busy.batteryMv(), idle.batteryMv());
  EXPECT_GT(busy.boardTempCdeg(), idle.boardTempCdeg()) << "the board warms while streaming";
  const std::int8_t rssi = idle.rssiDbm();
  EXPECT_GE(rssi, -51);
  EXPECT_LE(rssi, -45);
}

TEST(StatusModel, VoltageFollowsTheDischargeCurve) {
  EXPECT_EQ(batteryMillivolts(100.0), 4180);
  EXPECT_EQ(batteryMillivolts(0.0), 3300);
  EXPECT_EQ(batteryMillivolts(-5.0), 3300);
  for (double p = 1.0; p <= 100.0; p += 1.0) EXPECT_GT(batteryMillivolts(p), batteryMillivolts(p - 1.0));
}

TEST(ValidateParams, AcceptsTheDefaults) { EXPECT_TRUE(validateParams(SuitParams{})); }

TEST(ValidateParams, RejectsWhatTheSuitCannotDo) {
  auto rejects = [](const SuitParams& p, const std::string& why) {
    const Status s = validateParams(p);
    ASSERT_FALSE(s) << "accepted although " << why;
    EXPECT_EQ(s.error().code, ErrorCode::InvalidArgument);
    EXPECT_NE(s.error().message.find(why), std::string::npos) << s.error().message;
  };
  SuitParams p;
  p.sample_rate_hz = 300;
  rejects(p, "300 Hz");
  p = {};
  p.mag_rate_hz = 30;
  rejects(p, "magnetometer");
  p = {};
  p.faults.loss = 1.5;
  rejects(p, "loss");
  p = {};
  p.faults.loss = 0.6;
  p.faults.duplicate = 0.6;
  rejects(p, "exceed 1");
  p = {};
  p.faults.dropouts = {NodeDropout{47, 0.0, 1.0}};
  rejects(p, "47");
  p = {};
  p.announce_targets = {"localhost"};
  rejects(p, "host:port");
  p = {};
  p.announce_targets = {"127.0.0.1:99999"};
  rejects(p, "1..65535");
  p = {};
  p.name = std::string(40, 'x');
  rejects(p, "name");
  p = {};
  p.faults.disconnect_after_s = 0.0;
  rejects(p, "disconnect_after_s");
}

}  // namespace
}  // namespace imucap::sim
