#pragma once
// The discovery port: hears announces, keeps the newest one per device id, sends claims.

#include "imucap/core/log.hpp"
#include "imucap/core/result.hpp"
#include "imucap/core/time.hpp"
#include "imucap/link/suit_link.hpp"

#include "link_asio.hpp"

#include <cstdint>
#include <functional>
#include <map>
#include <span>
#include <vector>

namespace imucap::link {

class DiscoveryListener {
 public:
  using AnnounceHandler = std::function<void(const DiscoveredSuit&)>;
  /// A datagram that is not a valid announce arrived (it is dropped).
  using RejectHandler = std::function<void()>;

  DiscoveryListener(asio::io_context& io, const Clock& clock, Logger logger);

  /// Binds the port (SO_REUSEADDR, so that several host tools can listen on the same machine).
  Status open(const DiscoveryParams& params);
  std::uint16_t port() const noexcept { return port_; }
  /// Starts listening; the handlers run on the io_context's thread.
  void start(AnnounceHandler on_announce, RejectHandler on_reject);
  void close();

  /// Sends one datagram (a claim) from the discovery socket to the suit's device port.
  void sendTo(std::uint64_t device_id, std::span<const std::uint8_t> datagram);

  /// Suits heard, ascending device id.
  std::vector<DiscoveredSuit> suits() const;
  const DiscoveredSuit* find(std::uint64_t device_id) const;
  std::uint64_t rejected() const noexcept { return rejected_; }

 private:
  struct Heard {
    DiscoveredSuit suit;
    asio::ip::udp::endpoint endpoint;
  };
  void receive();
  void handle(std::size_t bytes);

  asio::ip::udp::socket socket_;
  const Clock& clock_;
  Logger log_;
  std::uint16_t port_ = 0;
  std::vector<std::uint8_t> buffer_;
  asio::ip::udp::endpoint sender_;
  std::map<std::uint64_t, Heard> heard_;
  AnnounceHandler on_announce_;
  RejectHandler on_reject_;
  std::uint64_t rejected_ = 0;
};

}  // namespace imucap::link
