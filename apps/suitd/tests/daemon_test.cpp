// The daemon on the emulated backend against the host library over loopback: streaming, a chip fault on its node
// only and the chip's return, a host that restarts, the calibration file, and a sample path that allocates nothing.
#include "alloc_counter.hpp"
#include "daemon.hpp"
#include "emulated_backend.hpp"
#include "stream_check.hpp"

#include "imucap/protocol/codec.hpp"

#include <gtest/gtest.h>

namespace imucap::suitd {
namespace {

using testing::hostParams;
using testing::waitFor;
using namespace std::chrono_literals;

DaemonConfig emulatedConfig(std::uint16_t host_port) {
  DaemonConfig c;
  c.backend = BackendKind::Emulated;
  for (unsigned i = 0; i < protocol::kChannelCount; ++i) {
    c.sensors.push_back(SensorEntry{0, "chip:" + std::to_string(i), i, static_cast<std::uint8_t>(i)});
  }
  c.announce = {"127.0.0.1:" + std::to_string(host_port)};
  c.broadcast = false;
  c.bind = "127.0.0.1";
  return c;
}

class SuitdDaemon : public ::testing::Test {
 protected:
  std::unique_ptr<link::SuitLink> makeHost() {
    auto host = std::make_unique<link::SuitLink>(hostParams(), clock_, Logger(&sink_, "host", LogLevel::Warn));
    EXPECT_TRUE(host->open());
    return host;
  }
  std::unique_ptr<Daemon> startDaemon(DaemonConfig config) {
    auto d = Daemon::create(std::move(config), Logger(&sink_, "suitd", LogLevel::Warn));
    EXPECT_TRUE(d) << d.error().message;
    const Status s = d.value()->start();
    EXPECT_TRUE(s) << s.error().message;
    return std::move(d).value();
  }
  protocol::NodeHealth health(const link::SuitLink& host, std::size_t c) {
    const auto hw = host.hardwareStatus();
    return hw ? hw->status.node_health[c] : protocol::NodeHealth::NotFitted;
  }
  StderrSink sink_;
  SteadyClock clock_;
};

TEST_F(SuitdDaemon, AChipThatGoesAwayShowsOnItsNodeOnlyAndRejoinsWhenItComesBack) {
  auto host = makeHost();
  DaemonConfig config = emulatedConfig(host->discoveryPort());
  config.faults.push_back(EmulatedFault{0, 12, "absent", 0.8, 2.0});
  auto daemon = startDaemon(config);
  ASSERT_TRUE(host->start());
  ASSERT_TRUE(waitFor([&] { return health(*host, 12) == protocol::NodeHealth::NotResponding; }, 20s));
  const auto hw = host->hardwareStatus();
  for (std::size_t c = 0; c < protocol::kChannelCount; ++c) {
    if (c != 12) {
      EXPECT_EQ(hw->status.node_health[c], protocol::NodeHealth::Ok) << "channel " << c;
    }
  }
  EXPECT_EQ(daemon->frames().sensorHealth(12).state, icm20948::HealthState::Missing);
  EXPECT_EQ(icm20948::describe(daemon->frames().sensorHealth(12)).find("missing"), 0u)
      << icm20948::describe(daemon->frames().sensorHealth(12));
  // Back at 2 s (after a power cycle): re-initialised within the driver's retry second, streaming again.
  ASSERT_TRUE(waitFor([&] { return health(*host, 12) == protocol::NodeHealth::Ok; }, 20s));
  ASSERT_TRUE(waitFor([&] { return host->hardwareStatus()->presence_mask == protocol::kAllChannelsMask; }, 10s));
  host->stop();
  EXPECT_EQ(host->counters().frames_lost, 0u);
}

TEST_F(SuitdDaemon, AcceptsTheNextClaimAfterTheHostRestartsAndKeepsCalibrationInItsFile) {
  const auto dir = std::filesystem::temp_directory_path() / ("imucap_suitd_cal_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const auto file = dir / "calibration.json";
  const std::vector<std::uint8_t> blob{1, 2, 3, 250};
  auto first_host = makeHost();
  DaemonConfig config = emulatedConfig(first_host->discoveryPort());
  config.calibration_file = file;
  config.discovery_port = first_host->discoveryPort();
  auto daemon = startDaemon(config);
  ASSERT_TRUE(first_host->start());
  ASSERT_TRUE(first_host->writeCalibration(5, blob, 5s));
  EXPECT_TRUE(std::filesystem::exists(file));
  EXPECT_FALSE(std::filesystem::exists(dir / "calibration.json.tmp"));
  ASSERT_TRUE(waitFor([&] { return first_host->counters().frames_received >= 50; }, 10s));
  const std::uint16_t port = first_host->discoveryPort();
  first_host.reset();  // the host program ends (Goodbye)

  // The host starts again on the same discovery port: the daemon announces itself again and takes the new claim.
  link::LinkParams p = hostParams();
  p.discovery.discovery_port = port;
  link::SuitLink second_host(p, clock_, Logger(&sink_, "host2", LogLevel::Warn));
  const Status s = second_host.start();
  ASSERT_TRUE(s) << s.error().message;
  ASSERT_TRUE(waitFor([&] { return second_host.counters().frames_received >= 50; }, 10s));
  auto read = second_host.readCalibration(5, 5s);
  ASSERT_TRUE(read);
  EXPECT_EQ(read.value(), blob);
  EXPECT_EQ(daemon->counters().sessions, 2u);
  second_host.stop();
  daemon->stop();
  std::filesystem::remove_all(dir);
}

TEST_F(SuitdDaemon, TheSamplePathAllocatesNothing) {
  // 47 emulated sensors through their drivers into a frame and onto the wire's bytes, as the streamer does.
  DaemonConfig config = emulatedConfig(1);
  auto motion = makeMotion(config);
  ASSERT_TRUE(motion);
  EmulatedBackend backend(config, motion.value());
  ASSERT_TRUE(backend.open(Logger{}));
  DriverFrameSource source(backend, Logger(&sink_, "health", LogLevel::Warn));
  protocol::DataFrame frame;
  std::array<std::uint8_t, protocol::kMaxDatagramSize> datagram{};
  std::uint64_t t_us = 0;
  const auto step = [&] {
    t_us += 5000;
    source.build(t_us, protocol::kAllChannelsMask, 200.0, frame);
    frame.sequence++;
    return protocol::encodeDataFrame(frame, datagram);
  };
  for (int i = 0; i < 50; ++i) ASSERT_GT(step(), 0u);
  const std::uint64_t before = testing::allocationCount();
  std::size_t bytes = 0;
  for (int i = 0; i < 1000; ++i) bytes += step();  // 5 s of frames: identity checks and magnetometer reads included
  EXPECT_EQ(testing::allocationCount() - before, 0u);
  EXPECT_GT(bytes, 0u);
  EXPECT_EQ(frame.presence_mask, protocol::kAllChannelsMask);
}

TEST(SuitdBinary, StreamsToTheHostAndAChipFaultShowsOnItsNodeOnly) {
  testing::checkDaemonBinary("", IMUCAP_SUITD_BINARY, "suitd_native");
}

}  // namespace
}  // namespace imucap::suitd
