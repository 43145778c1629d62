#include "test_host.hpp"

#include <poll.h>

#include <algorithm>

namespace imucap::sim::test {
namespace {

using asio::ip::tcp;
using asio::ip::udp;

/// Waits until `fd` is readable; false on timeout.
bool readable(int fd, Duration timeout) {
  pollfd p{fd, POLLIN, 0};
  const auto ms = std::max<std::int64_t>(0, std::chrono::duration_cast<std::chrono::milliseconds>(timeout).count());
  return ::poll(&p, 1, static_cast<int>(ms)) > 0;
}

}  // namespace

TestHost::TestHost()
    : discovery_(io_, udp::endpoint(asio::ip::address_v4::loopback(), 0)),
      data_(io_, udp::endpoint(asio::ip::address_v4::loopback(), 0)),
      acceptor_(io_, tcp::endpoint(asio::ip::address_v4::loopback(), 0)),
      control_(io_) {
  // Room for a burst of 1000 Hz frames while a test is busy elsewhere.
  std::error_code ec;
  data_.set_option(asio::socket_base::receive_buffer_size(4 << 20), ec);
}

std::optional<HeardAnnounce> TestHost::receiveAnnounce(Duration timeout) {
  const SteadyTime end = now() + timeout;
  std::vector<std::uint8_t> buf(protocol::kMaxDatagramSize);
  while (readable(discovery_.native_handle(), end - now())) {
    udp::endpoint from;
    std::error_code ec;
    const std::size_t n = discovery_.receive_from(asio::buffer(buf), from, 0, ec);
    if (ec) continue;
    protocol::Message m;
    if (protocol::decode(std::span<const std::uint8_t>(buf.data(), n), m) != protocol::DecodeError::None) continue;
    if (auto* a = std::get_if<protocol::Announce>(&m)) return HeardAnnounce{*a, from};
  }
  return std::nullopt;
}

void TestHost::sendClaim(const udp::endpoint& suit, std::uint64_t device_id, std::uint32_t session_id) {
  const auto bytes = protocol::encode(protocol::Claim{device_id, session_id, controlPort(), dataPort()});
  discovery_.send_to(asio::buffer(bytes), suit);
}

bool TestHost::accept(Duration timeout) {
  if (!readable(acceptor_.native_handle(), timeout)) return false;
  std::error_code ec;
  control_.close(ec);  // a connection the suit closed earlier
  acceptor_.accept(control_, ec);
  peer_closed_ = false;
  decoder_ = protocol::StreamDecoder{};
  return !ec;
}

void TestHost::send(const protocol::Message& message) {
  const auto bytes = protocol::encode(message);
  std::error_code ec;
  asio::write(control_, asio::buffer(bytes), ec);
}

std::optional<protocol::Message> TestHost::receiveControl(Duration timeout, bool answer_pings) {
  const SteadyTime end = now() + timeout;
  for (;;) {
    protocol::Message m;
    while (const auto result = decoder_.next(m)) {
      if (*result != protocol::DecodeError::None) continue;
      if (auto* ping = std::get_if<protocol::Ping>(&m); ping && answer_pings) {
        send(protocol::Pong{ping->nonce, ping->sender_time_us, 0});
        continue;
      }
      return m;
    }
    if (peer_closed_ || !control_.is_open()) return std::nullopt;
    if (!readable(control_.native_handle(), end - now())) return std::nullopt;
    std::array<std::uint8_t, 4096> buf{};
    std::error_code ec;
    const std::size_t n = control_.read_some(asio::buffer(buf), ec);
    if (ec) {
      peer_closed_ = true;
      return std::nullopt;
    }
    decoder_.feed(std::span<const std::uint8_t>(buf.data(), n));
  }
}

std::optional<protocol::Message> TestHost::request(const protocol::Message& message, std::uint32_t request_id,
                                                   Duration timeout) {
  send(message);
  const SteadyTime end = now() + timeout;
  while (now() < end) {
    auto m = receiveControl(end - now());
    if (!m) return std::nullopt;
    if (auto* a = std::get_if<protocol::Ack>(&*m); a && a->request_id == request_id) return m;
    if (auto* e = std::get_if<protocol::ErrorMessage>(&*m); e && e->request_id == request_id) return m;
    if (auto* c = std::get_if<protocol::CalibrationData>(&*m); c && c->request_id == request_id) return m;
    skipped_.push_back(std::move(*m));
  }
  return std::nullopt;
}

bool TestHost::waitForClose(Duration timeout) {
  const SteadyTime end = now() + timeout;
  while (!peer_closed_ && now() < end) {
    if (auto m = receiveControl(end - now())) skipped_.push_back(std::move(*m));
  }
  return peer_closed_;
}

void TestHost::closeControl() {
  std::error_code ec;
  control_.shutdown(tcp::socket::shutdown_both, ec);
  control_.close(ec);
}

std::optional<std::vector<std::uint8_t>> TestHost::receiveDatagram(Duration timeout) {
  if (!readable(data_.native_handle(), timeout)) return std::nullopt;
  std::vector<std::uint8_t> buf(protocol::kMaxDatagramSize);
  udp::endpoint from;
  std::error_code ec;
  const std::size_t n = data_.receive_from(asio::buffer(buf), from, 0, ec);
  if (ec) return std::nullopt;
  buf.resize(n);
  return buf;
}

std::optional<protocol::DataFrame> TestHost::receiveFrame(Duration timeout) {
  const SteadyTime end = now() + timeout;
  while (auto datagram = receiveDatagram(end - now())) {
    protocol::DataFrame frame;
    if (protocol::decodeDataFrame(*datagram, frame) == protocol::DecodeError::None) return frame;
    ++data_errors_;
  }
  return std::nullopt;
}

}  // namespace imucap::sim::test
