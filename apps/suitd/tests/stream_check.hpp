#pragma once
// The daemon binary (native, or the armhf build under qemu-arm) on the emulated backend with 47 sensors at 200 Hz,
// streaming to the host library over loopback: no frame lost, and a chip that goes absent shows in the host's
// status on its node alone while the other 46 stream on.

#include "../../imucap/tests/child_process.hpp"

#include "imucap/link/suit_link.hpp"

#include <gtest/gtest.h>

#include <bit>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <functional>
#include <string>
#include <thread>
#include <vector>

namespace imucap::suitd::testing {

inline bool waitFor(const std::function<bool()>& condition, std::chrono::seconds within) {
  const auto end = std::chrono::steady_clock::now() + within;
  while (!condition()) {
    if (std::chrono::steady_clock::now() >= end) return condition();
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return true;
}

inline link::LinkParams hostParams() {
  link::LinkParams p;
  p.discovery.bind_address = "127.0.0.1";
  p.discovery.discovery_port = 0;
  p.discovery_window = std::chrono::milliseconds(300);
  p.find_timeout = std::chrono::seconds(30);  // qemu starts slowly on a loaded machine
  p.claim_timeout = std::chrono::seconds(10);
  p.request_timeout = std::chrono::seconds(10);
  p.reorder_window = 64;
  return p;
}

/// The configuration of the test's daemon: every chip, chip 9 absent from 1.5 s on.
inline std::string emulatedConfig(std::uint16_t host_discovery_port, const std::filesystem::path& calibration) {
  return "backend emulated\n"
         "sensors chip 0-46\n"
         "rate 200\n"
         "announce 127.0.0.1:" + std::to_string(host_discovery_port) + "\n"
         "broadcast off\n"
         "bind 127.0.0.1\n"
         "calibration_file " + calibration.string() + "\n"
         "fault 9 absent 1.5\n";
}

/// `launcher` (empty, or qemu-arm) runs `daemon`; the host side runs here.
inline void checkDaemonBinary(const std::string& launcher, const std::string& daemon, const std::string& name) {
  const auto dir = std::filesystem::temp_directory_path() / ("imucap_" + name + "_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  StderrSink sink;
  SteadyClock clock;
  link::SuitLink host(hostParams(), clock, Logger(&sink, "host", LogLevel::Warn));
  ASSERT_TRUE(host.open());
  {
    std::ofstream(dir / "suitd.conf") << emulatedConfig(host.discoveryPort(), dir / "calibration.json");
  }
  std::vector<std::string> args{"--config", (dir / "suitd.conf").string(), "--log-level", "warn"};
  std::string program = daemon;
  if (!launcher.empty()) {
    args.insert(args.begin(), daemon);
    program = launcher;
  }
  imucap::testing::ChildProcess child(program, args, dir, "suitd");
  const Status started = host.start();
  ASSERT_TRUE(started) << started.error().message << "\n" << child.err();

  // Every node reports, then node 9 alone turns NotResponding while the other 46 stay Ok and keep streaming.
  const auto health = [&](std::size_t c) {
    const auto hw = host.hardwareStatus();
    return hw ? hw->status.node_health[c] : protocol::NodeHealth::NotFitted;
  };
  EXPECT_TRUE(waitFor([&] { return host.counters().frames_received >= 100; }, std::chrono::seconds(30)));
  EXPECT_TRUE(waitFor([&] { return health(9) == protocol::NodeHealth::NotResponding; }, std::chrono::seconds(30)))
      << child.err();
  EXPECT_TRUE(waitFor([&] {
    const auto hw = host.hardwareStatus();
    return hw && std::popcount(hw->presence_mask) == 46;
  }, std::chrono::seconds(10)));
  const auto hw = host.hardwareStatus();
  ASSERT_TRUE(hw);
  for (std::size_t c = 0; c < protocol::kChannelCount; ++c) {
    if (c != 9) {
      EXPECT_EQ(hw->status.node_health[c], protocol::NodeHealth::Ok) << "channel " << c;
    }
  }
  EXPECT_EQ(hw->presence_mask, protocol::kAllChannelsMask & ~(std::uint64_t{1} << 9));
  const std::uint64_t before = host.counters().frames_received;
  EXPECT_TRUE(waitFor([&] { return host.counters().frames_received >= before + 200; }, std::chrono::seconds(30)));
  host.stop();
  const link::LinkCounters c = host.counters();
  EXPECT_EQ(c.frames_lost, 0u);
  EXPECT_EQ(c.crc_errors, 0u);
  EXPECT_GE(c.frames_received, 300u);
  EXPECT_EQ(child.terminate(), 0) << child.err();
  std::filesystem::remove_all(dir);
}

}  // namespace imucap::suitd::testing
