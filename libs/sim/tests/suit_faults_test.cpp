// Injected faults: what the host sees must add up with the suit's counters.

#include "suit_fixture.hpp"

#include <gtest/gtest.h>

#include <set>

namespace imucap::sim::test {
namespace {

using protocol::DeviceState;

/// What a host counts on the data port.
struct HostTally {
  std::size_t datagrams = 0;
  std::size_t crc_errors = 0;
  std::size_t other_errors = 0;
  std::size_t duplicates = 0;
  std::size_t reordered = 0;  ///< arrived after a later sequence number
  std::set<std::uint32_t> distinct;
  std::optional<std::uint32_t> highest;

  void take(const std::vector<std::uint8_t>& datagram) {
    ++datagrams;
    protocol::DataFrame frame;
    const auto result = protocol::decodeDataFrame(datagram, frame);
    if (result == protocol::DecodeError::BadCrc) {
      ++crc_errors;
      return;
    }
    if (result != protocol::DecodeError::None) {
      ++other_errors;
      return;
    }
    if (!distinct.insert(frame.sequence).second) {
      ++duplicates;
      return;
    }
    if (highest && frame.sequence < *highest) ++reordered;
    if (!highest || frame.sequence > *highest) highest = frame.sequence;
  }
};

class SuitFaults : public SuitFixture {
 protected:
  /// Streams at 1000 Hz for `duration`, stops, and tallies every datagram.
  /// Streams at 1000 Hz until the suit has generated `frames` frames (a starved suit, e.g. in a sanitizer build,
  /// takes longer; at most 20 s), then stops and takes what is still on the way.
  HostTally streamAndTally(std::uint64_t frames) {
    HostTally t;
    EXPECT_TRUE(acked(protocol::SetSampleRate{1, 1000}, 1));
    EXPECT_TRUE(acked(protocol::StartStream{2}, 2));
    const SteadyTime end = TestHost::now() + std::chrono::seconds(20);
    while (TestHost::now() < end && suit->counters().frames_generated < frames) {
      if (auto d = host.receiveDatagram(std::chrono::milliseconds(100))) t.take(*d);
    }
    EXPECT_TRUE(acked(protocol::StopStream{3}, 3));
    while (auto d = host.receiveDatagram(std::chrono::milliseconds(150))) t.take(*d);
    return t;
  }
};

TEST_F(SuitFaults, LostFramesAddUpWithTheSuitsCount) {
  SuitParams p = baseParams();
  p.faults.loss = 0.1;
  ASSERT_TRUE(startAndClaim(p));
  const HostTally t = streamAndTally(500);
  const SuitCounters c = suit->counters();
  ASSERT_GE(c.frames_generated, 500u);
  EXPECT_GT(c.frames_dropped, 0u);
  EXPECT_EQ(t.distinct.size() + c.frames_dropped, c.frames_generated);
  EXPECT_EQ(t.datagrams, c.datagrams_sent);
  EXPECT_EQ(t.crc_errors + t.other_errors + t.duplicates + t.reordered, 0u);
  // About one frame in ten is lost.
  EXPECT_NEAR(static_cast<double>(c.frames_dropped) / static_cast<double>(c.frames_generated), 0.1, 0.06);
}

TEST_F(SuitFaults, EveryFaultIsCountedExactly) {
  SuitParams p = baseParams();
  p.faults.loss = 0.05;
  p.faults.reorder = 0.05;
  p.faults.duplicate = 0.05;
  p.faults.corrupt = 0.05;
  ASSERT_TRUE(startAndClaim(p));
  const HostTally t = streamAndTally(600);
  const SuitCounters c = suit->counters();
  ASSERT_GE(c.frames_generated, 600u);
  EXPECT_GT(c.frames_dropped, 0u);
  EXPECT_GT(c.frames_reordered, 0u);
  EXPECT_GT(c.frames_duplicated, 0u);
  EXPECT_GT(c.frames_corrupted, 0u);
  EXPECT_EQ(t.datagrams, c.datagrams_sent);
  EXPECT_EQ(c.datagrams_sent, c.frames_generated - c.frames_dropped + c.frames_duplicated);
  EXPECT_EQ(t.crc_errors, c.frames_corrupted) << "a corrupted frame must fail its CRC";
  EXPECT_EQ(t.other_errors, 0u);
  EXPECT_EQ(t.duplicates, c.frames_duplicated);
  EXPECT_EQ(t.reordered, c.frames_reordered);
  EXPECT_EQ(t.distinct.size(), c.frames_generated - c.frames_dropped - c.frames_corrupted);
}

TEST_F(SuitFaults, BurstLossDropsRunsOfFramesAndCountsEachOne) {
  SuitParams p = baseParams();
  p.faults.burst = 0.01;
  p.faults.burst_frames = 20.0;
  ASSERT_TRUE(startAndClaim(p));
  const HostTally t = streamAndTally(800);
  const SuitCounters c = suit->counters();
  ASSERT_GE(c.frames_generated, 800u);
  ASSERT_GT(c.frames_dropped, 0u);
  EXPECT_EQ(t.distinct.size() + c.frames_dropped, c.frames_generated);
  EXPECT_EQ(t.datagrams, c.datagrams_sent);
  // The missing sequence numbers come in runs, about 20 long on average (geometric, so single losses happen too).
  std::size_t runs = 0;
  std::size_t missing = 0;
  bool in_run = false;
  for (std::uint32_t seq = 0; seq < c.frames_generated; ++seq) {
    const bool lost = !t.distinct.contains(seq);
    if (lost) ++missing;
    if (lost && !in_run) ++runs;
    in_run = lost;
  }
  EXPECT_EQ(missing, c.frames_dropped);
  ASSERT_GT(runs, 0u);
  EXPECT_GT(static_cast<double>(missing) / static_cast<double>(runs), 5.0) << runs << " runs, " << missing << " lost";
}

TEST_F(SuitFaults, NetworkCutSilencesEverythingAndTheSuitIsHeardOnceItEnds) {
  SuitParams p = baseParams();
  p.link_timeout_s = 1.0;  // the suit gives the session up 1 s into the cut
  p.faults.cuts = {{0.4, 2.0}};
  ASSERT_TRUE(startAndClaim(p, 20));
  ASSERT_TRUE(acked(protocol::StartStream{1}, 1));
  ASSERT_TRUE(host.receiveFrame(std::chrono::seconds(2))) << "no frames before the cut";
  // Frames flow until the cut; then nothing comes for its whole length.
  while (host.receiveFrame(std::chrono::milliseconds(250))) {
  }
  const SteadyTime quiet_since = TestHost::now() - std::chrono::milliseconds(250);
  EXPECT_TRUE(eventually([&] { return suit->counters().cuts == 1; }, std::chrono::seconds(1)));
  host.drainAnnounces();
  EXPECT_FALSE(host.receiveAnnounce(std::chrono::milliseconds(900))) << "announced during the cut";
  EXPECT_FALSE(host.receiveFrame(std::chrono::milliseconds(10))) << "a frame during the cut";
  // The suit timed the session out meanwhile; after the cut it is Idle and heard at once, and can be claimed.
  ASSERT_TRUE(heardAnnounce(DeviceState::Idle, std::chrono::seconds(4)));
  EXPECT_GE(TestHost::now() - quiet_since, std::chrono::milliseconds(1500)) << "heard before the cut ended";
  const SuitCounters c = suit->counters();
  EXPECT_GT(c.frames_cut, 0u) << "the suit kept sampling into the cut until the session ended";
  EXPECT_EQ(c.disconnects, 0u);
  ASSERT_TRUE(claim(21));
  ASSERT_TRUE(acked(protocol::StartStream{2}, 2));
  EXPECT_TRUE(host.receiveFrame(std::chrono::seconds(2))) << "no frames after the cut";
  EXPECT_EQ(suit->counters().sessions, 2u);
  EXPECT_EQ(suit->counters().cuts, 1u) << "a cut happens once";
}

TEST_F(SuitFaults, DropoutClearsPresenceAndReportsNotResponding) {
  SuitParams p = baseParams();
  p.fitted_mask = protocol::kAllChannelsMask & ~(std::uint64_t{1} << 46);
  p.faults.dropouts = {NodeDropout{3, 0.1, 0.3}};
  p.status_interval_s = 0.05;
  ASSERT_TRUE(startAndClaim(p));
  EXPECT_EQ(hello.fitted_mask, p.fitted_mask);
  ASSERT_TRUE(acked(protocol::StartStream{1}, 1));  // 200 Hz
  std::vector<protocol::DataFrame> frames;
  const SteadyTime end = TestHost::now() + std::chrono::milliseconds(600);
  while (TestHost::now() < end) {
    if (auto f = host.receiveFrame(std::chrono::milliseconds(100))) frames.push_back(*f);
  }
  ASSERT_FALSE(frames.empty());
  const std::uint64_t t0 = frames.front().device_time_us;
  std::size_t absent = 0;
  for (const auto& f : frames) {
    ASSERT_EQ(f.presence_mask >> 46 & 1u, 0u) << "an unfitted channel is never present";
    ASSERT_EQ(f.mag_new_mask & ~f.presence_mask, 0u);
    const double t = static_cast<double>(f.device_time_us - t0) * 1e-6;
    const bool present = (f.presence_mask >> 3 & 1u) != 0;
    if (t > 0.11 && t < 0.39) {
      ASSERT_FALSE(present) << "channel 3 present at " << t << " s";
    }
    if (t < 0.09 || t > 0.41) {
      ASSERT_TRUE(present) << "channel 3 absent at " << t << " s";
    }
    if (!present) {
      ++absent;
      ASSERT_EQ(f.nodes[3], protocol::NodeSample{});
    }
  }
  EXPECT_GT(absent, 0u);
  // Status told the host which node stopped answering and which is not fitted.
  bool saw_not_responding = false;
  std::vector<protocol::Status> statuses;
  for (const auto& m : host.skipped()) {
    if (auto* s = std::get_if<protocol::Status>(&m)) statuses.push_back(*s);
  }
  // Every Status sent so far (they waited in the connection while the test read frames).
  const SteadyTime until = TestHost::now() + std::chrono::milliseconds(300);
  while (TestHost::now() < until) {
    auto m = host.receiveControl(until - TestHost::now());
    if (!m) break;
    if (auto* s = std::get_if<protocol::Status>(&*m)) statuses.push_back(*s);
  }
  ASSERT_FALSE(statuses.empty());
  for (const auto& s : statuses) {
    EXPECT_EQ(s.node_health[46], protocol::NodeHealth::NotFitted);
    if (s.node_health[3] == protocol::NodeHealth::NotResponding) saw_not_responding = true;
  }
  EXPECT_TRUE(saw_not_responding);
}

TEST_F(SuitFaults, InjectedDisconnectFallsSilentThenComesBack) {
  SuitParams p = baseParams();
  p.faults.disconnect_after_s = 0.3;
  p.faults.restart_delay_s = 0.6;
  ASSERT_TRUE(startAndClaim(p, 10));
  ASSERT_TRUE(acked(protocol::StartStream{1}, 1));
  ASSERT_TRUE(host.waitForClose(std::chrono::seconds(3)));
  const SteadyTime closed_at = TestHost::now();
  for (const auto& m : host.skipped()) {
    EXPECT_FALSE(std::holds_alternative<protocol::Goodbye>(m)) << "an injected disconnect sends no Goodbye";
  }
  EXPECT_EQ(suit->counters().disconnects, 1u);
  host.drainAnnounces();
  drainFrames(std::chrono::milliseconds(20));
  EXPECT_FALSE(host.receiveFrame(std::chrono::milliseconds(100))) << "still streaming while silent";
  // While silent: no announce, and a claim is ignored.
  host.sendClaim(suit_address, suit->params().device_id, 11);
  EXPECT_FALSE(host.accept(std::chrono::milliseconds(200)));
  ASSERT_TRUE(heardAnnounce(DeviceState::Idle, std::chrono::seconds(3)));
  EXPECT_GE(TestHost::now() - closed_at, std::chrono::milliseconds(400)) << "announced again too early";
  // The host reconnects.
  ASSERT_TRUE(claim(12));
  EXPECT_EQ(suit->counters().sessions, 2u);
}

}  // namespace
}  // namespace imucap::sim::test
