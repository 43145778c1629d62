#pragma once
// A minimal scripted host for the simulated suit's tests: raw sockets and the codec, nothing from libs/link.
// Every receive takes a timeout and returns nullopt when nothing (suitable) arrived in time.

#include "imucap/core/time.hpp"
#include "imucap/protocol/codec.hpp"
#include "imucap/protocol/messages.hpp"
#include "sim_asio.hpp"

#include <cstdint>
#include <optional>
#include <thread>
#include <vector>

namespace imucap::sim::test {

struct HeardAnnounce {
  protocol::Announce announce;
  asio::ip::udp::endpoint from;
};

class TestHost {
 public:
  TestHost();

  std::uint16_t discoveryPort() const { return discovery_.local_endpoint().port(); }
  std::uint16_t controlPort() const { return acceptor_.local_endpoint().port(); }
  std::uint16_t dataPort() const { return data_.local_endpoint().port(); }

  /// The next Announce on the discovery socket.
  std::optional<HeardAnnounce> receiveAnnounce(Duration timeout);
  /// Throws away every announce already received.
  void drainAnnounces() {
    while (receiveAnnounce(Duration::zero())) {
    }
  }
  /// Sends a Claim naming this host's control and data ports, from the discovery socket.
  void sendClaim(const asio::ip::udp::endpoint& suit, std::uint64_t device_id, std::uint32_t session_id);

  /// Waits for the suit's control connection.
  bool accept(Duration timeout);
  bool connected() const { return control_.is_open(); }
  void send(const protocol::Message& message);
  /// The next control message (Pings are answered and skipped when `answer_pings`). nullopt on timeout or when
  /// the connection closed (see peerClosed()).
  std::optional<protocol::Message> receiveControl(Duration timeout, bool answer_pings = true);
  /// The next control message of type T; others are skipped (and kept in skipped()).
  template <typename T>
  std::optional<T> waitFor(Duration timeout) {
    const SteadyTime end = now() + timeout;
    while (now() < end) {
      auto m = receiveControl(end - now());
      if (!m) return std::nullopt;
      if (auto* t = std::get_if<T>(&*m)) return *t;
      skipped_.push_back(std::move(*m));
    }
    return std::nullopt;
  }
  /// Sends a request and waits for the Ack, Error or CalibrationData that echoes its request id.
  std::optional<protocol::Message> request(const protocol::Message& message, std::uint32_t request_id,
                                           Duration timeout);
  /// True once the suit closed the control connection (EOF seen).
  bool peerClosed() const { return peer_closed_; }
  /// Waits until the suit closes the connection; returns false on timeout.
  bool waitForClose(Duration timeout);
  void closeControl();
  const std::vector<protocol::Message>& skipped() const { return skipped_; }

  /// The next datagram on the data port, raw.
  std::optional<std::vector<std::uint8_t>> receiveDatagram(Duration timeout);
  /// The next decodable data frame (undecodable datagrams are counted in dataErrors()).
  std::optional<protocol::DataFrame> receiveFrame(Duration timeout);
  std::size_t dataErrors() const { return data_errors_; }

  static SteadyTime now() { return std::chrono::steady_clock::now(); }

 private:
  asio::io_context io_;
  asio::ip::udp::socket discovery_;
  asio::ip::udp::socket data_;
  asio::ip::tcp::acceptor acceptor_;
  asio::ip::tcp::socket control_;
  protocol::StreamDecoder decoder_;
  bool peer_closed_ = false;
  std::vector<protocol::Message> skipped_;
  std::size_t data_errors_ = 0;
};

/// Polls `predicate` every few ms until it holds or `timeout` passes.
template <typename Pred>
bool eventually(Pred predicate, Duration timeout) {
  const SteadyTime end = std::chrono::steady_clock::now() + timeout;
  while (std::chrono::steady_clock::now() < end) {
    if (predicate()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return predicate();
}

}  // namespace imucap::sim::test
