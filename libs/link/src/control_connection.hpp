#pragma once
// One TCP control connection: frames the byte stream into messages, queues writes, reports what it read.
// It does not know what the messages mean; its listener (the claim logic, then the session) does.

#include "imucap/core/log.hpp"
#include "imucap/protocol/codec.hpp"
#include "imucap/protocol/messages.hpp"

#include "link_asio.hpp"

#include <array>
#include <cstdint>
#include <deque>
#include <memory>
#include <string>
#include <vector>

namespace imucap::link {

class ControlConnection;

/// Gets what a connection reads, on the io_context's thread. A listener may close the connection, or hand it to
/// another listener, from inside any of these.
class ControlListener {
 public:
  virtual void onControlMessage(ControlConnection& connection, const protocol::Message& message) = 0;
  /// A message with a bad CRC or field; it was skipped and the connection goes on.
  virtual void onControlBadMessage(ControlConnection& connection, protocol::DecodeError error) = 0;
  /// The connection ended by itself: the peer closed it, a socket error, or broken framing (`framing_error`).
  virtual void onControlClosed(ControlConnection& connection, const std::string& reason, bool framing_error) = 0;

 protected:
  ~ControlListener() = default;
};

class ControlConnection : public std::enable_shared_from_this<ControlConnection> {
 public:
  ControlConnection(asio::ip::tcp::socket socket, Logger logger);

  /// Starts reading; the listener must stay valid until it is replaced or the connection is closed.
  void start(ControlListener* listener);
  void setListener(ControlListener* listener) noexcept { listener_ = listener; }

  void send(const protocol::Message& message);
  /// Sends the message, then closes; `on_done` runs once it has been written or has failed.
  void sendAndClose(const protocol::Message& message, std::function<void()> on_done = {});
  /// Closes at once; the listener hears nothing more.
  void close();

  bool isOpen() const noexcept { return !closed_; }
  const std::string& peer() const noexcept { return peer_; }

 private:
  void read();
  void onRead(const asio::error_code& ec, std::size_t bytes);
  void writeNext();
  void finish(const std::string& reason, bool framing_error);
  void finishClose();

  asio::ip::tcp::socket socket_;
  Logger log_;
  std::string peer_;
  ControlListener* listener_ = nullptr;
  std::array<std::uint8_t, 4096> read_buffer_{};
  protocol::StreamDecoder decoder_;
  protocol::Message message_;
  std::deque<std::vector<std::uint8_t>> write_queue_;
  bool writing_ = false;
  bool close_after_write_ = false;
  bool closed_ = false;
  std::function<void()> on_close_done_;
};

}  // namespace imucap::link
