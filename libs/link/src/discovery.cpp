#include "discovery.hpp"

#include "net.hpp"

#include "imucap/protocol/codec.hpp"

namespace imucap::link {
namespace {
/// Big enough for any UDP datagram, so that an oversized one is seen whole and refused by the decoder.
constexpr std::size_t kReceiveBufferSize = 65536;
}  // namespace

DiscoveryListener::DiscoveryListener(asio::io_context& io, const Clock& clock, Logger logger)
    : socket_(io), clock_(clock), log_(std::move(logger)), buffer_(kReceiveBufferSize) {}

Status DiscoveryListener::open(const DiscoveryParams& params) {
  auto address = parseAddress(params.bind_address);
  if (!address) return address.error();
  const asio::ip::udp::endpoint local(*address, params.discovery_port);
  asio::error_code ec;
  socket_.open(local.protocol(), ec);
  if (!ec) socket_.set_option(asio::socket_base::reuse_address(true), ec);
  if (!ec) socket_.bind(local, ec);
  if (ec) {
    socket_.close(ec);
    return makeError(ErrorCode::Io, "cannot listen for suits on UDP " + formatEndpoint(local) + ": " +
                                        ec.message());
  }
  port_ = socket_.local_endpoint(ec).port();
  log_.debug("listening for announces on UDP {}:{}", address->to_string(), port_);
  return ok();
}

void DiscoveryListener::start(AnnounceHandler on_announce, RejectHandler on_reject) {
  on_announce_ = std::move(on_announce);
  on_reject_ = std::move(on_reject);
  receive();
}

void DiscoveryListener::close() {
  asio::error_code ec;
  socket_.close(ec);
}

void DiscoveryListener::receive() {
  socket_.async_receive_from(asio::buffer(buffer_), sender_, [this](const asio::error_code& ec, std::size_t bytes) {
    if (ec == asio::error::operation_aborted || !socket_.is_open()) return;
    if (!ec) handle(bytes);
    // Other errors (an ICMP error reported on the socket) do not end listening.
    receive();
  });
}

void DiscoveryListener::handle(std::size_t bytes) {
  protocol::Message message;
  const protocol::DecodeError error = protocol::decode(std::span(buffer_.data(), bytes), message);
  const auto* announce = std::get_if<protocol::Announce>(&message);
  if (error != protocol::DecodeError::None || announce == nullptr) {
    ++rejected_;
    log_.debug("dropped a datagram of {} bytes from {} on the discovery port: {}", bytes, formatEndpoint(sender_),
               error == protocol::DecodeError::None ? std::string_view("not an announce") : toString(error));
    if (on_reject_) on_reject_();
    return;
  }
  Heard& heard = heard_[announce->device_id];
  const bool first = heard.suit.address.empty();
  heard.suit.announce = *announce;
  heard.suit.address = formatEndpoint(sender_);
  heard.suit.last_seen = clock_.now();
  heard.endpoint = sender_;
  if (first) log_.debug("heard suit {}", describeSuit(heard.suit));
  if (on_announce_) on_announce_(heard.suit);
}

void DiscoveryListener::sendTo(std::uint64_t device_id, std::span<const std::uint8_t> datagram) {
  const auto found = heard_.find(device_id);
  if (found == heard_.end()) return;
  asio::error_code ec;
  socket_.send_to(asio::buffer(datagram.data(), datagram.size()), found->second.endpoint, 0, ec);
  if (ec) log_.warn("cannot send to suit {}: {}", describeSuit(found->second.suit), ec.message());
}

std::vector<DiscoveredSuit> DiscoveryListener::suits() const {
  std::vector<DiscoveredSuit> out;
  out.reserve(heard_.size());
  for (const auto& [id, heard] : heard_) out.push_back(heard.suit);
  return out;
}

const DiscoveredSuit* DiscoveryListener::find(std::uint64_t device_id) const {
  const auto found = heard_.find(device_id);
  return found == heard_.end() ? nullptr : &found->second.suit;
}

Result<std::vector<DiscoveredSuit>> discover(const DiscoveryParams& params, Duration timeout, const Clock& clock,
                                             Logger logger) {
  asio::io_context io;
  DiscoveryListener listener(io, clock, std::move(logger));
  if (Status opened = listener.open(params); !opened) return std::move(opened).error();
  listener.start({}, {});
  io.run_for(timeout);
  listener.close();
  return listener.suits();
}

}  // namespace imucap::link
