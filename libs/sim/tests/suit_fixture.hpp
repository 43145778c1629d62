#pragma once
// A simulated suit announcing to a TestHost on loopback, with short intervals, and helpers to take a session.

#include "imucap/core/log.hpp"
#include "imucap/sim/simulated_suit.hpp"
#include "test_host.hpp"

#include <gtest/gtest.h>

#include <memory>

namespace imucap::sim::test {

using namespace std::chrono_literals;

class SuitFixture : public ::testing::Test {
 protected:
  /// Announces only to this test's host, ten times a second, sensors at rest.
  SuitParams baseParams() const {
    SuitParams p;
    p.announce_targets = {"127.0.0.1:" + std::to_string(host.discoveryPort())};
    p.broadcast = false;
    p.announce_interval_s = 0.1;
    p.motion = MotionKind::Still;
    p.seed = 7;
    return p;
  }

  Logger logger() { return Logger(&sink, "sim", LogLevel::Debug); }

  /// Starts a suit; failures are reported through gtest.
  ::testing::AssertionResult startSuit(const SuitParams& params) {
    suit.reset();
    host.drainAnnounces();  // from an earlier suit
    suit = std::make_unique<SimulatedSuit>(params, logger());
    if (Status s = suit->start(); !s) return ::testing::AssertionFailure() << s.error().describe();
    return ::testing::AssertionSuccess();
  }

  /// Waits for an announce in `state`; stores its source in `suit_address`. Call host.drainAnnounces() first to
  /// ignore the ones sent before.
  ::testing::AssertionResult heardAnnounce(protocol::DeviceState state, Duration timeout = 2s) {
    const SteadyTime end = TestHost::now() + timeout;
    while (TestHost::now() < end) {
      auto a = host.receiveAnnounce(end - TestHost::now());
      if (!a) break;
      last_announce = a->announce;
      suit_address = a->from;
      if (a->announce.state == state) return ::testing::AssertionSuccess();
    }
    return ::testing::AssertionFailure() << "no announce in state " << static_cast<int>(state);
  }

  /// Claims the suit heard last and waits for its Hello.
  ::testing::AssertionResult claim(std::uint32_t session_id) {
    host.sendClaim(suit_address, suit->params().device_id, session_id);
    if (!host.accept(3s)) return ::testing::AssertionFailure() << "the suit did not connect";
    auto h = host.waitFor<protocol::Hello>(2s);
    if (!h) return ::testing::AssertionFailure() << "no Hello";
    hello = *h;
    if (hello.session_id != session_id) return ::testing::AssertionFailure() << "Hello with another session id";
    return ::testing::AssertionSuccess();
  }

  /// startSuit + heardAnnounce(Idle) + claim.
  ::testing::AssertionResult startAndClaim(const SuitParams& params, std::uint32_t session_id = 0x5E55) {
    if (auto r = startSuit(params); !r) return r;
    if (auto r = heardAnnounce(protocol::DeviceState::Idle); !r) return r;
    return claim(session_id);
  }

  /// Sends the request and expects an Ack.
  ::testing::AssertionResult acked(const protocol::Message& request, std::uint32_t request_id) {
    auto reply = host.request(request, request_id, 2s);
    if (!reply) return ::testing::AssertionFailure() << "no reply to request " << request_id;
    if (auto* e = std::get_if<protocol::ErrorMessage>(&*reply)) {
      return ::testing::AssertionFailure() << "error " << static_cast<int>(e->code) << ": " << e->text;
    }
    if (!std::holds_alternative<protocol::Ack>(*reply)) return ::testing::AssertionFailure() << "not an Ack";
    return ::testing::AssertionSuccess();
  }

  /// Reads data frames until none arrived for `quiet`.
  std::vector<protocol::DataFrame> drainFrames(Duration quiet = 150ms) {
    std::vector<protocol::DataFrame> frames;
    while (auto f = host.receiveFrame(quiet)) frames.push_back(*f);
    return frames;
  }

  TestHost host;
  MemorySink sink;
  std::unique_ptr<SimulatedSuit> suit;
  protocol::Announce last_announce;
  asio::ip::udp::endpoint suit_address;
  protocol::Hello hello;
};

}  // namespace imucap::sim::test
