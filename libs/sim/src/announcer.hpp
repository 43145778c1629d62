#pragma once
// Sends the Announce datagram from the device socket to every target, now and then once per interval. A target
// whose send fails (a broadcast without a network, say) is logged once and retried at every interval.

#include "imucap/core/log.hpp"
#include "imucap/core/result.hpp"
#include "imucap/core/time.hpp"
#include "imucap/protocol/messages.hpp"
#include "imucap/sim/simulated_suit.hpp"

#include "network_gate.hpp"
#include "sim_asio.hpp"

#include <cstdint>
#include <string>
#include <vector>

namespace imucap::sim {

struct AnnounceTarget {
  std::string text;  ///< as configured, for log lines
  asio::ip::udp::endpoint endpoint;
  bool failing = false;
};

/// The targets for these params: announce_targets (default 127.0.0.1:discovery_port), plus
/// 255.255.255.255:discovery_port when broadcast is set. Host names are resolved (IPv4) once, here.
Result<std::vector<AnnounceTarget>> resolveAnnounceTargets(const SuitParams& params, asio::io_context& io);

class Announcer {
 public:
  Announcer(asio::io_context& io, asio::ip::udp::socket& socket, std::vector<AnnounceTarget> targets,
            Duration interval, protocol::Announce announce, Logger logger, const NetworkGate& gate);

  void setState(protocol::DeviceState state) { announce_.state = state; }
  /// Announces now and then every interval (restarting the period).
  void start();
  void stop();

 private:
  void sendAll();
  void arm();

  asio::ip::udp::socket& socket_;
  asio::steady_timer timer_;
  std::vector<AnnounceTarget> targets_;
  Duration interval_;
  protocol::Announce announce_;
  Logger log_;
  const NetworkGate& gate_;
  std::uint64_t generation_ = 0;
  bool running_ = false;
};

}  // namespace imucap::sim
