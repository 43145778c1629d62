#pragma once
// A scripted stand-in for the suit, for tests that need to say exactly what the suit sends and when: raw sockets
// and the codec, driven step by step from the test's thread (every wait has a timeout).

#include "link_asio.hpp"

#include "imucap/protocol/codec.hpp"
#include "imucap/protocol/messages.hpp"

#include <chrono>
#include <cstdint>
#include <optional>
#include <span>
#include <vector>

namespace imucap::link::testing {

using namespace std::chrono_literals;

class FakeSuit {
 public:
  explicit FakeSuit(std::uint64_t device_id = 0xF00D) : device_id_(device_id), udp_(io_), tcp_(io_) {
    udp_.open(asio::ip::udp::v4());
    udp_.bind(asio::ip::udp::endpoint(asio::ip::address_v4::loopback(), 0));
  }

  std::uint64_t deviceId() const { return device_id_; }

  protocol::Announce announceMessage(protocol::DeviceState state = protocol::DeviceState::Idle) const {
    protocol::Announce a;
    a.device_id = device_id_;
    a.name = "fake";
    a.firmware = {2, 1, 0};
    a.sample_rates_hz = {200, 1000};
    a.state = state;
    return a;
  }

  void announce(std::uint16_t discovery_port, protocol::DeviceState state = protocol::DeviceState::Idle) {
    sendUdp(protocol::encode(announceMessage(state)), discovery_port);
  }

  void sendUdp(std::span<const std::uint8_t> bytes, std::uint16_t port) {
    udp_.send_to(asio::buffer(bytes.data(), bytes.size()),
                 asio::ip::udp::endpoint(asio::ip::address_v4::loopback(), port));
  }

  /// Announces every 100 ms until a claim for this suit arrives (or the time is up).
  std::optional<protocol::Claim> awaitClaim(std::uint16_t discovery_port, std::chrono::milliseconds within = 3s) {
    const auto end = std::chrono::steady_clock::now() + within;
    while (std::chrono::steady_clock::now() < end) {
      announce(discovery_port);
      std::vector<std::uint8_t> buffer(2048);
      if (const auto n = receiveUdp(buffer, 100ms)) {
        protocol::Message m;
        if (protocol::decode(std::span(buffer.data(), *n), m) == protocol::DecodeError::None) {
          if (const auto* claim = std::get_if<protocol::Claim>(&m)) return *claim;
        }
      }
    }
    return std::nullopt;
  }

  /// Any claim-port datagram within the time (to check that none comes).
  bool heardAnything(std::chrono::milliseconds within) {
    std::vector<std::uint8_t> buffer(2048);
    return receiveUdp(buffer, within).has_value();
  }

  bool connect(std::uint16_t control_port) {
    asio::error_code ec;
    tcp_ = asio::ip::tcp::socket(io_);
    tcp_.connect(asio::ip::tcp::endpoint(asio::ip::address_v4::loopback(), control_port), ec);
    decoder_ = protocol::StreamDecoder{};
    closed_by_host_ = false;
    return !ec;
  }

  protocol::Hello helloFor(const protocol::Claim& claim) const {
    protocol::Hello h;
    h.device_id = device_id_;
    h.session_id = claim.session_id;
    h.name = "fake";
    h.sample_rate_hz = 200;
    h.sample_rates_hz = {200, 1000};
    return h;
  }

  void send(const protocol::Message& message) { sendRaw(protocol::encode(message)); }
  void sendRaw(std::span<const std::uint8_t> bytes) {
    asio::error_code ec;
    asio::write(tcp_, asio::buffer(bytes.data(), bytes.size()), ec);
  }
  void closeTcp() {
    asio::error_code ec;
    tcp_.close(ec);
  }

  /// The next control message that is not a Ping or Pong (Pings are answered).
  std::optional<protocol::Message> nextRequest(std::chrono::milliseconds within = 2s) {
    const auto end = std::chrono::steady_clock::now() + within;
    while (std::chrono::steady_clock::now() < end) {
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(end - std::chrono::steady_clock::now());
      auto m = nextMessage(left);
      if (!m) return std::nullopt;
      if (const auto* ping = std::get_if<protocol::Ping>(&*m)) {
        send(protocol::Pong{ping->nonce, ping->sender_time_us, 0});
        continue;
      }
      if (std::holds_alternative<protocol::Pong>(*m)) continue;
      return m;
    }
    return std::nullopt;
  }

  /// The next control message of any kind; nullopt on timeout or when the host closed the connection.
  std::optional<protocol::Message> nextMessage(std::chrono::milliseconds within) {
    const auto end = std::chrono::steady_clock::now() + within;
    for (;;) {
      protocol::Message m;
      if (const auto result = decoder_.next(m)) {
        if (*result == protocol::DecodeError::None) return m;
        continue;
      }
      const auto now = std::chrono::steady_clock::now();
      if (now >= end || closed_by_host_) return std::nullopt;
      std::vector<std::uint8_t> buffer(4096);
      const auto n = receiveTcp(buffer, std::chrono::duration_cast<std::chrono::milliseconds>(end - now));
      if (!n) continue;
      decoder_.feed(std::span(buffer.data(), *n));
    }
  }

  /// True once the host has closed the control connection (reads EOF within the time).
  bool hostClosed(std::chrono::milliseconds within) {
    const auto end = std::chrono::steady_clock::now() + within;
    while (!closed_by_host_ && std::chrono::steady_clock::now() < end) {
      std::vector<std::uint8_t> buffer(4096);
      receiveTcp(buffer, 50ms);
    }
    return closed_by_host_;
  }

  /// Claim, connect, Hello, and Ack the host's requests up to StartStream. Returns the claim.
  std::optional<protocol::Claim> acceptSession(std::uint16_t discovery_port) {
    auto claim = awaitClaim(discovery_port);
    if (!claim || !connect(claim->control_port)) return std::nullopt;
    send(helloFor(*claim));
    for (int i = 0; i < 4; ++i) {
      auto m = nextRequest();
      if (!m) return std::nullopt;
      if (const auto* rate = std::get_if<protocol::SetSampleRate>(&*m)) send(protocol::Ack{rate->request_id});
      if (const auto* start = std::get_if<protocol::StartStream>(&*m)) {
        send(protocol::Ack{start->request_id});
        return claim;
      }
    }
    return std::nullopt;
  }

 private:
  template <typename Socket>
  std::optional<std::size_t> receiveWith(Socket& socket, std::vector<std::uint8_t>& buffer,
                                         std::chrono::milliseconds within, bool& eof) {
    std::optional<std::size_t> got;
    socket.async_receive(asio::buffer(buffer), [&](const asio::error_code& ec, std::size_t n) {
      if (!ec) got = n;
      if (ec == asio::error::eof || ec == asio::error::connection_reset) eof = true;
    });
    io_.restart();
    io_.run_for(within);
    if (!io_.stopped()) {
      socket.cancel();
      io_.restart();
      io_.run();
    }
    return got;
  }
  std::optional<std::size_t> receiveUdp(std::vector<std::uint8_t>& buffer, std::chrono::milliseconds within) {
    bool eof = false;
    return receiveWith(udp_, buffer, within, eof);
  }
  std::optional<std::size_t> receiveTcp(std::vector<std::uint8_t>& buffer, std::chrono::milliseconds within) {
    return receiveWith(tcp_, buffer, within, closed_by_host_);
  }

  std::uint64_t device_id_;
  asio::io_context io_;
  asio::ip::udp::socket udp_;
  asio::ip::tcp::socket tcp_;
  protocol::StreamDecoder decoder_;
  bool closed_by_host_ = false;
};

}  // namespace imucap::link::testing
