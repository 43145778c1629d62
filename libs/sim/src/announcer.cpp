#include "announcer.hpp"

#include "host_port.hpp"
#include "imucap/protocol/codec.hpp"

#include <algorithm>

namespace imucap::sim {

Result<std::vector<AnnounceTarget>> resolveAnnounceTargets(const SuitParams& params, asio::io_context& io) {
  std::vector<std::string> texts = params.announce_targets;
  if (texts.empty()) texts.push_back("127.0.0.1:" + std::to_string(params.discovery_port));
  const std::string broadcast = "255.255.255.255:" + std::to_string(params.discovery_port);
  if (params.broadcast && std::find(texts.begin(), texts.end(), broadcast) == texts.end()) texts.push_back(broadcast);

  std::vector<AnnounceTarget> out;
  asio::ip::udp::resolver resolver(io);
  for (const auto& text : texts) {
    auto hp = parseHostPort(text);
    if (!hp) return makeError(ErrorCode::InvalidArgument, "announce target " + hp.error().message);
    std::error_code ec;
    const auto address = asio::ip::make_address_v4(hp->host, ec);
    if (!ec) {
      out.push_back({text, asio::ip::udp::endpoint(address, hp->port), false});
      continue;
    }
    const auto results = resolver.resolve(asio::ip::udp::v4(), hp->host, std::to_string(hp->port), ec);
    if (ec || results.empty()) {
      return makeError(ErrorCode::NotFound, "announce target \"" + text + "\": cannot resolve " + hp->host + ": " +
                                                (ec ? ec.message() : std::string("no IPv4 address")));
    }
    out.push_back({text, results.begin()->endpoint(), false});
  }
  return out;
}

Announcer::Announcer(asio::io_context& io, asio::ip::udp::socket& socket, std::vector<AnnounceTarget> targets,
                     Duration interval, protocol::Announce announce, Logger logger, const NetworkGate& gate)
    : socket_(socket),
      timer_(io),
      targets_(std::move(targets)),
      interval_(interval),
      announce_(std::move(announce)),
      log_(std::move(logger)),
      gate_(gate) {}

void Announcer::start() {
  running_ = true;
  sendAll();
  arm();
}

void Announcer::stop() {
  running_ = false;
  ++generation_;
  timer_.cancel();
}

void Announcer::arm() {
  const std::uint64_t generation = ++generation_;
  timer_.expires_after(interval_);
  timer_.async_wait([this, generation](const std::error_code& ec) {
    if (ec || generation != generation_ || !running_) return;
    sendAll();
    arm();
  });
}

void Announcer::sendAll() {
  if (gate_.cut) return;
  const std::vector<std::uint8_t> datagram = protocol::encode(announce_);
  for (auto& target : targets_) {
    std::error_code ec;
    socket_.send_to(asio::buffer(datagram), target.endpoint, 0, ec);
    if (ec) {
      if (!target.failing) {
        log_.warn("cannot announce to {}: {} (will keep trying)", target.text, ec.message());
        target.failing = true;
      } else {
        log_.trace("announce to {} failed again: {}", target.text, ec.message());
      }
    } else if (target.failing) {
      log_.info("announcing to {} works again", target.text);
      target.failing = false;
    }
  }
  log_.trace("announced (state {})", static_cast<int>(announce_.state));
}

}  // namespace imucap::sim
