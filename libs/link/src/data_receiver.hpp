#pragma once
// The data port: decodes datagrams, keeps the current session's frames, puts them in order and counts the rest.

#include "link_shared.hpp"
#include "sequence_tracker.hpp"

#include "imucap/core/log.hpp"
#include "imucap/core/result.hpp"
#include "imucap/protocol/messages.hpp"

#include "link_asio.hpp"

#include <cstdint>
#include <functional>
#include <optional>
#include <vector>

namespace imucap::link {

class DataReceiver {
 public:
  using Deliver = SequenceTracker::Deliver;

  DataReceiver(asio::io_context& io, std::size_t reorder_window, LinkShared& shared, Logger logger);

  /// Binds an ephemeral UDP port on `bind_address`.
  Status open(const asio::ip::address& bind_address);
  std::uint16_t port() const noexcept { return port_; }
  /// Starts receiving; `deliver` runs on the io_context's thread for every frame in order.
  void start(Deliver deliver);
  void close();

  /// From now on frames of `session_id` are the stream (numbered from 0); any other session is counted and dropped.
  void beginSession(std::uint32_t session_id);
  /// Takes the datagrams already queued on the socket (sent before the session ended), then delivers what is held.
  void endSession();

 private:
  void receive();
  void handle(std::size_t bytes);
  void publish();

  asio::ip::udp::socket socket_;
  LinkShared& shared_;
  Logger log_;
  std::uint16_t port_ = 0;
  std::vector<std::uint8_t> buffer_;
  asio::ip::udp::endpoint sender_;
  protocol::DataFrame frame_;
  SequenceTracker tracker_;
  std::optional<std::uint32_t> session_;
  Deliver deliver_;
  std::uint64_t crc_errors_ = 0;
  std::uint64_t bad_version_ = 0;
  std::uint64_t malformed_ = 0;
  std::uint64_t wrong_session_ = 0;
};

}  // namespace imucap::link
