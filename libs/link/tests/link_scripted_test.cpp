// The link against a scripted suit: the claim, the Hello check, refusals, bad input on every port, timeouts,
// reconnect and calibration calls, each step under the test's control.

#include "fake_suit.hpp"
#include "test_support.hpp"

#include "imucap/link/suit_link.hpp"

#include <gtest/gtest.h>

#include <future>
#include <mutex>

namespace imucap::link {
namespace {

using namespace std::chrono_literals;
using testing::FakeSuit;
using testing::loopbackParams;
using testing::makeFrame;
using testing::waitUntil;

class ScriptedLink : public ::testing::Test {
 protected:
  /// A link for `suit`, opened (ports known) but not started.
  std::unique_ptr<SuitLink> makeLink(LinkParams params) {
    auto link = std::make_unique<SuitLink>(std::move(params), clock_, Logger(&sink_, "link", LogLevel::Debug));
    link->setFrameHandler([this](const protocol::DataFrame& f) {
      const std::lock_guard lock(mutex_);
      delivered_.push_back(f.sequence);
      channels_ = static_cast<std::size_t>(std::popcount(f.presence_mask));
    });
    const Status opened = link->open();
    EXPECT_TRUE(opened) << (opened ? "" : opened.error().describe());
    return link;
  }

  /// Starts `link` and plays the suit's part of a session. Returns the claim.
  std::optional<protocol::Claim> connect(SuitLink& link, FakeSuit& suit) {
    auto started = std::async(std::launch::async, [&link] { return link.start(); });
    auto claim = suit.acceptSession(link.discoveryPort());
    const Status status = started.get();
    EXPECT_TRUE(status) << (status ? "" : status.error().describe());
    if (!status) return std::nullopt;
    return claim;
  }

  std::vector<std::uint32_t> delivered() {
    const std::lock_guard lock(mutex_);
    return delivered_;
  }

  SteadyClock clock_;
  MemorySink sink_;
  std::mutex mutex_;
  std::vector<std::uint32_t> delivered_;
  std::size_t channels_ = 0;
};

TEST_F(ScriptedLink, ClaimsTheSuitWithARandomSessionAndStreamsFramesInOrder) {
  FakeSuit suit;
  auto link = makeLink(loopbackParams({false, suit.deviceId()}));
  auto started = std::async(std::launch::async, [&] { return link->start(); });

  const auto claim = suit.awaitClaim(link->discoveryPort());
  ASSERT_TRUE(claim);
  EXPECT_EQ(claim->device_id, suit.deviceId());
  EXPECT_NE(claim->session_id, 0u);
  EXPECT_EQ(claim->control_port, link->controlPort());
  EXPECT_EQ(claim->data_port, link->dataPort());
  EXPECT_EQ(link->state(), LinkState::Claiming);

  ASSERT_TRUE(suit.connect(claim->control_port));
  suit.send(suit.helloFor(*claim));
  const auto request = suit.nextRequest();
  ASSERT_TRUE(request);
  const auto* start = std::get_if<protocol::StartStream>(&*request);
  ASSERT_NE(start, nullptr) << "expected StartStream, got type " << static_cast<int>(protocol::typeOf(*request));
  suit.send(protocol::Ack{start->request_id});
  const Status status = started.get();
  ASSERT_TRUE(status) << status.error().describe();
  EXPECT_EQ(link->state(), LinkState::Streaming);

  for (std::uint32_t s = 0; s < 10; ++s) {
    suit.sendUdp(protocol::encode(makeFrame(claim->session_id, s)), link->dataPort());
  }
  ASSERT_TRUE(waitUntil([&] { return link->counters().frames_received == 10; }, 2s));
  EXPECT_EQ(delivered(), (std::vector<std::uint32_t>{0, 1, 2, 3, 4, 5, 6, 7, 8, 9}));
  {
    const std::lock_guard lock(mutex_);
    EXPECT_EQ(channels_, 47u);
  }

  protocol::Status report;
  report.state = protocol::DeviceState::Streaming;
  report.battery_percent = 77;
  report.node_health[5] = protocol::NodeHealth::NotResponding;
  suit.send(report);
  ASSERT_TRUE(waitUntil([&] {
    const auto hw = link->hardwareStatus();
    return hw && hw->status.battery_percent == 77;
  }, 2s));
  const auto hw = link->hardwareStatus();
  EXPECT_EQ(hw->hello.device_id, suit.deviceId());
  EXPECT_EQ(nodesOk(*hw), 46u);

  // The host pings; an answer gives a round trip.
  ASSERT_TRUE(suit.nextRequest(800ms) == std::nullopt);  // answers Pings meanwhile
  EXPECT_GT(link->hardwareStatus()->rtt_ms, 0.0);

  link->stop();
  const auto bye = suit.nextRequest();
  ASSERT_TRUE(bye);
  ASSERT_TRUE(std::holds_alternative<protocol::Goodbye>(*bye));
  EXPECT_EQ(std::get<protocol::Goodbye>(*bye).reason, protocol::GoodbyeReason::Shutdown);
  EXPECT_EQ(link->state(), LinkState::Stopped);
}

TEST_F(ScriptedLink, ARefusedRateFailsStartWithTheSuitsReason) {
  FakeSuit suit;
  LinkParams params = loopbackParams({false, suit.deviceId()});
  params.sample_rate_hz = 1000;
  auto link = makeLink(params);
  auto started = std::async(std::launch::async, [&] { return link->start(); });
  const auto claim = suit.awaitClaim(link->discoveryPort());
  ASSERT_TRUE(claim);
  ASSERT_TRUE(suit.connect(claim->control_port));
  suit.send(suit.helloFor(*claim));
  const auto request = suit.nextRequest();
  ASSERT_TRUE(request);
  const auto* rate = std::get_if<protocol::SetSampleRate>(&*request);
  ASSERT_NE(rate, nullptr);
  EXPECT_EQ(rate->rate_hz, 1000);
  suit.send(protocol::ErrorMessage{rate->request_id, protocol::WireError::UnsupportedRate, "rate locked by config"});
  const Status status = started.get();
  ASSERT_FALSE(status);
  EXPECT_EQ(status.error().code, ErrorCode::Unsupported);
  EXPECT_NE(status.error().message.find("1000 Hz"), std::string::npos) << status.error().message;
  EXPECT_NE(status.error().message.find("rate locked by config"), std::string::npos) << status.error().message;
  EXPECT_EQ(link->state(), LinkState::Failed);
  const auto bye = suit.nextRequest();
  ASSERT_TRUE(bye);
  EXPECT_TRUE(std::holds_alternative<protocol::Goodbye>(*bye));
}

TEST_F(ScriptedLink, ARateTheSuitDoesNotOfferIsRefusedWithoutAsking) {
  FakeSuit suit;
  LinkParams params = loopbackParams({false, suit.deviceId()});
  params.sample_rate_hz = 333;
  auto link = makeLink(params);
  auto started = std::async(std::launch::async, [&] { return link->start(); });
  const auto claim = suit.awaitClaim(link->discoveryPort());
  ASSERT_TRUE(claim);
  ASSERT_TRUE(suit.connect(claim->control_port));
  suit.send(suit.helloFor(*claim));
  const Status status = started.get();
  ASSERT_FALSE(status);
  EXPECT_EQ(status.error().code, ErrorCode::Unsupported);
  EXPECT_NE(status.error().message.find("200, 1000 Hz"), std::string::npos) << status.error().message;
}

TEST_F(ScriptedLink, AHelloForAnotherSessionOrDeviceIsRefusedAndTheRightOneStillWorks) {
  FakeSuit suit;
  auto link = makeLink(loopbackParams({false, suit.deviceId()}));
  auto started = std::async(std::launch::async, [&] { return link->start(); });
  const auto claim = suit.awaitClaim(link->discoveryPort());
  ASSERT_TRUE(claim);

  protocol::Hello wrong_session = suit.helloFor(*claim);
  wrong_session.session_id = claim->session_id + 1;
  ASSERT_TRUE(suit.connect(claim->control_port));
  suit.send(wrong_session);
  EXPECT_TRUE(suit.hostClosed(2s));

  protocol::Hello wrong_device = suit.helloFor(*claim);
  wrong_device.device_id = suit.deviceId() + 1;
  ASSERT_TRUE(suit.connect(claim->control_port));
  suit.send(wrong_device);
  EXPECT_TRUE(suit.hostClosed(2s));
  EXPECT_TRUE(waitUntil([&] { return link->counters().control_errors == 2; }, 1s));
  EXPECT_EQ(link->state(), LinkState::Claiming);

  ASSERT_TRUE(suit.connect(claim->control_port));
  suit.send(suit.helloFor(*claim));
  const auto request = suit.nextRequest();
  ASSERT_TRUE(request);
  ASSERT_TRUE(std::holds_alternative<protocol::StartStream>(*request));
  suit.send(protocol::Ack{std::get<protocol::StartStream>(*request).request_id});
  const Status status = started.get();
  ASSERT_TRUE(status) << status.error().describe();
  EXPECT_EQ(link->state(), LinkState::Streaming);
}

TEST_F(ScriptedLink, BadDatagramsOnTheDataPortAreCountedByKindAndFramesStillFlow) {
  FakeSuit suit;
  LinkParams params = loopbackParams({false, suit.deviceId()});
  params.reorder_window = 4;
  auto link = makeLink(params);
  const auto claim = connect(*link, suit);
  ASSERT_TRUE(claim);
  const std::uint32_t sid = claim->session_id;
  const std::uint16_t port = link->dataPort();
  const auto frame = [&](std::uint32_t s) { return protocol::encode(makeFrame(sid, s)); };

  for (const std::uint32_t s : {0u, 1u, 2u, 4u, 3u, 4u, 5u, 7u, 8u, 9u, 10u, 11u, 6u}) suit.sendUdp(frame(s), port);
  suit.sendUdp(protocol::encode(makeFrame(sid + 1, 12)), port);  // another session
  auto version = frame(12);
  version[4] = 2;
  suit.sendUdp(version, port);
  auto crc = frame(12);
  crc[40] ^= 0x10;
  suit.sendUdp(crc, port);
  const auto whole = frame(12);
  suit.sendUdp(std::span(whole).first(100), port);  // truncated
  auto oversized = frame(12);
  oversized.resize(oversized.size() + 10, 0);
  suit.sendUdp(oversized, port);
  const std::vector<std::uint8_t> noise{0xDE, 0xAD, 0xBE, 0xEF, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16};
  suit.sendUdp(noise, port);
  suit.sendUdp(std::span<const std::uint8_t>(), port);  // empty
  suit.sendUdp(frame(12), port);

  ASSERT_TRUE(waitUntil([&] { return link->counters().frames_received == 12; }, 2s));
  ASSERT_TRUE(waitUntil([&] { return link->counters().malformed == 4; }, 1s));
  const LinkCounters c = link->counters();
  EXPECT_EQ(delivered(), (std::vector<std::uint32_t>{0, 1, 2, 3, 4, 5, 7, 8, 9, 10, 11, 12}));
  EXPECT_EQ(c.frames_lost, 1u);  // 6, given up when 7..11 were held
  EXPECT_EQ(c.reordered, 1u);    // 3
  EXPECT_EQ(c.duplicates, 1u);   // the second 4
  EXPECT_EQ(c.late, 1u);         // 6, after it was given up
  EXPECT_EQ(c.wrong_session, 1u);
  EXPECT_EQ(c.bad_version, 1u);
  EXPECT_EQ(c.crc_errors, 1u);
  EXPECT_EQ(c.malformed, 4u);  // truncated, oversized, noise, empty
  EXPECT_EQ(link->state(), LinkState::Streaming);
}

TEST_F(ScriptedLink, BadDatagramsOnTheDiscoveryPortAreCountedAndIgnored) {
  FakeSuit suit;
  auto link = makeLink(loopbackParams({false, suit.deviceId()}));
  const auto claim = connect(*link, suit);
  ASSERT_TRUE(claim);
  const std::uint16_t port = link->discoveryPort();
  auto announce = protocol::encode(suit.announceMessage());
  auto crc = announce;
  crc[14] ^= 0x01;
  auto version = announce;
  version[4] = 9;
  suit.sendUdp(crc, port);
  suit.sendUdp(version, port);
  suit.sendUdp(std::span(announce).first(announce.size() - 3), port);
  announce.push_back(0);
  suit.sendUdp(announce, port);
  suit.sendUdp(std::vector<std::uint8_t>(3000, 0x55), port);
  suit.sendUdp(protocol::encode(makeFrame(claim->session_id, 0)), port);  // valid, but not an announce
  ASSERT_TRUE(waitUntil([&] { return link->counters().discovery_errors == 6; }, 2s));
  EXPECT_EQ(link->state(), LinkState::Streaming);
  suit.sendUdp(protocol::encode(makeFrame(claim->session_id, 0)), link->dataPort());
  EXPECT_TRUE(waitUntil([&] { return link->counters().frames_received == 1; }, 2s));
}

TEST_F(ScriptedLink, GarbageOnTheControlPortClosesThatConnectionOnly) {
  FakeSuit suit;
  auto link = makeLink(loopbackParams({false, suit.deviceId()}));
  const auto claim = connect(*link, suit);
  ASSERT_TRUE(claim);

  FakeSuit intruder(0xBAD);
  ASSERT_TRUE(intruder.connect(link->controlPort()));
  const std::vector<std::uint8_t> garbage{'G', 'E', 'T', ' ', '/', ' ', 'H', 'T', 'T', 'P', '/', '1', '.', '1'};
  intruder.sendRaw(garbage);
  EXPECT_TRUE(intruder.hostClosed(2s));
  EXPECT_TRUE(waitUntil([&] { return link->counters().control_errors == 1; }, 1s));

  // A message with a bad CRC on the session's own connection is skipped; the session goes on.
  auto status = protocol::encode(protocol::Status{});
  status[20] ^= 0xFF;
  suit.sendRaw(status);
  ASSERT_TRUE(waitUntil([&] { return link->counters().control_errors == 2; }, 2s));
  EXPECT_EQ(link->state(), LinkState::Streaming);
  suit.sendUdp(protocol::encode(makeFrame(claim->session_id, 0)), link->dataPort());
  EXPECT_TRUE(waitUntil([&] { return link->counters().frames_received == 1; }, 2s));
}

TEST_F(ScriptedLink, ASilentSuitTimesOutAndIsClaimedAgainWithANewSession) {
  FakeSuit suit;
  LinkParams params = loopbackParams({false, suit.deviceId()});
  params.keepalive_interval = 100ms;
  params.link_timeout = 500ms;
  auto link = makeLink(params);
  const auto first = connect(*link, suit);
  ASSERT_TRUE(first);
  suit.sendUdp(protocol::encode(makeFrame(first->session_id, 0)), link->dataPort());
  ASSERT_TRUE(waitUntil([&] { return link->counters().frames_received == 1; }, 2s));

  // The suit says nothing more: after the timeout the host gives up on the session, says why, and waits.
  ASSERT_TRUE(waitUntil([&] { return link->state() == LinkState::Reconnecting; }, 3s));
  const auto bye = suit.nextMessage(1s);
  bool saw_goodbye = false;
  for (auto m = bye; m; m = suit.nextMessage(200ms)) {
    if (const auto* g = std::get_if<protocol::Goodbye>(&*m)) {
      saw_goodbye = g->reason == protocol::GoodbyeReason::Timeout;
    }
  }
  EXPECT_TRUE(saw_goodbye);

  const auto second = suit.acceptSession(link->discoveryPort());
  ASSERT_TRUE(second);
  EXPECT_NE(second->session_id, first->session_id);
  EXPECT_NE(second->session_id, 0u);
  ASSERT_TRUE(waitUntil([&] { return link->state() == LinkState::Streaming; }, 2s));
  EXPECT_EQ(link->counters().reconnects, 1u);

  suit.sendUdp(protocol::encode(makeFrame(first->session_id, 1)), link->dataPort());  // the old session
  suit.sendUdp(protocol::encode(makeFrame(second->session_id, 0)), link->dataPort());
  ASSERT_TRUE(waitUntil([&] { return link->counters().frames_received == 2; }, 2s));
  EXPECT_EQ(link->counters().wrong_session, 1u);
}

TEST_F(ScriptedLink, TheSuitsGoodbyeEndsTheSessionAndWithoutReconnectTheLinkFails) {
  FakeSuit suit;
  LinkParams params = loopbackParams({false, suit.deviceId()});
  params.reconnect = false;
  auto link = makeLink(params);
  ASSERT_TRUE(connect(*link, suit));
  suit.send(protocol::Goodbye{protocol::GoodbyeReason::Shutdown});
  EXPECT_TRUE(waitUntil([&] { return link->state() == LinkState::Failed; }, 2s));
  EXPECT_TRUE(suit.hostClosed(2s));
}

TEST_F(ScriptedLink, ASuitInUseByAnotherHostIsNotClaimed) {
  FakeSuit suit;
  LinkParams params = loopbackParams({false, suit.deviceId()});
  params.find_timeout = 800ms;
  auto link = makeLink(params);
  auto started = std::async(std::launch::async, [&] { return link->start(); });
  bool claimed = false;
  while (started.wait_for(0s) != std::future_status::ready) {
    suit.announce(link->discoveryPort(), protocol::DeviceState::Streaming);
    claimed = claimed || suit.heardAnything(50ms);
  }
  const Status status = started.get();
  ASSERT_FALSE(status);
  EXPECT_EQ(status.error().code, ErrorCode::Busy);
  EXPECT_NE(status.error().message.find("in use by another host"), std::string::npos) << status.error().message;
  EXPECT_FALSE(claimed);
}

TEST_F(ScriptedLink, NoSuitAtAllTimesOutWithAClearMessage) {
  LinkParams params = loopbackParams({true, 0});
  params.find_timeout = 400ms;
  auto link = makeLink(params);
  const Status status = link->start();
  ASSERT_FALSE(status);
  EXPECT_EQ(status.error().code, ErrorCode::Timeout);
  EXPECT_NE(status.error().message.find("no suit heard"), std::string::npos) << status.error().message;
  EXPECT_EQ(link->state(), LinkState::Failed);
}

TEST_F(ScriptedLink, CalibrationCallsCarryTheSuitsAnswerOrSayWhyNot) {
  FakeSuit suit;
  auto link = makeLink(loopbackParams({false, suit.deviceId()}));
  {
    const auto not_running = link->readCalibration(0, 200ms);
    ASSERT_FALSE(not_running);
    EXPECT_EQ(not_running.error().code, ErrorCode::Io);
  }
  ASSERT_TRUE(connect(*link, suit));

  const std::vector<std::uint8_t> blob{1, 2, 3, 4, 5};
  auto read = std::async(std::launch::async, [&] { return link->readCalibration(3, 2s); });
  auto request = suit.nextRequest();
  ASSERT_TRUE(request);
  const auto* rc = std::get_if<protocol::ReadCalibration>(&*request);
  ASSERT_NE(rc, nullptr);
  EXPECT_EQ(rc->channel, 3);
  suit.send(protocol::CalibrationData{rc->request_id, 3, blob});
  const auto got = read.get();
  ASSERT_TRUE(got) << got.error().describe();
  EXPECT_EQ(*got, blob);

  auto write = std::async(std::launch::async, [&] { return link->writeCalibration(4, blob, 2s); });
  request = suit.nextRequest();
  ASSERT_TRUE(request);
  const auto* wc = std::get_if<protocol::WriteCalibration>(&*request);
  ASSERT_NE(wc, nullptr);
  EXPECT_EQ(wc->blob, blob);
  suit.send(protocol::ErrorMessage{wc->request_id, protocol::WireError::StorageFailed, "flash worn out"});
  const Status written = write.get();
  ASSERT_FALSE(written);
  EXPECT_EQ(written.error().code, ErrorCode::Io);
  EXPECT_NE(written.error().message.find("flash worn out"), std::string::npos) << written.error().message;
  EXPECT_NE(written.error().message.find("channel 4"), std::string::npos) << written.error().message;

  auto unanswered = std::async(std::launch::async, [&] { return link->readCalibration(5, 300ms); });
  ASSERT_TRUE(suit.nextRequest());  // read, but not answered
  const auto timed_out = unanswered.get();
  ASSERT_FALSE(timed_out);
  EXPECT_EQ(timed_out.error().code, ErrorCode::Timeout);

  EXPECT_EQ(link->readCalibration(47, 1s).error().code, ErrorCode::InvalidArgument);
  EXPECT_EQ(link->writeCalibration(0, std::vector<std::uint8_t>(1025), 1s).error().code,
            ErrorCode::InvalidArgument);
  EXPECT_EQ(link->state(), LinkState::Streaming);
}

TEST_F(ScriptedLink, DiscoverListsEverySuitHeard) {
  std::uint16_t port = 0;
  {
    asio::io_context io;
    asio::ip::udp::socket probe(io, asio::ip::udp::endpoint(asio::ip::address_v4::loopback(), 0));
    port = probe.local_endpoint().port();
  }
  auto result = std::async(std::launch::async, [&] {
    return discover(DiscoveryParams{"127.0.0.1", port}, 600ms, clock_, Logger(&sink_, "discover"));
  });
  FakeSuit a(0x20), b(0x10);
  while (result.wait_for(50ms) != std::future_status::ready) {
    a.announce(port);
    b.announce(port, protocol::DeviceState::Streaming);
  }
  const auto suits = result.get();
  ASSERT_TRUE(suits) << suits.error().describe();
  ASSERT_EQ(suits->size(), 2u);
  EXPECT_EQ((*suits)[0].announce.device_id, 0x10u);
  EXPECT_EQ((*suits)[0].announce.state, protocol::DeviceState::Streaming);
  EXPECT_EQ((*suits)[1].announce.device_id, 0x20u);
  EXPECT_EQ((*suits)[1].announce.name, "fake");
  EXPECT_EQ((*suits)[1].announce.firmware, (protocol::FirmwareVersion{2, 1, 0}));
  EXPECT_EQ((*suits)[1].address.rfind("127.0.0.1:", 0), 0u);
}

}  // namespace
}  // namespace imucap::link
