#pragma once
// The suit's end of the TCP control connection: connect with a timeout, framed messages in and out (a write
// queue, one async write at a time), keep-alive (Ping every keepalive_interval, Pong to every Ping) and the
// silence watchdog. Everything runs on the suit's io_context thread.
//
// The object is shared: its pending operations hold it alive. After the lost handler ran, or after abort() or
// closeWithGoodbye(), no handler is called any more, so the owner can drop its pointer at once.

#include "imucap/core/log.hpp"
#include "imucap/core/result.hpp"
#include "imucap/core/time.hpp"
#include "imucap/protocol/codec.hpp"
#include "imucap/protocol/messages.hpp"

#include "network_gate.hpp"
#include "sim_asio.hpp"

#include <array>
#include <cstdint>
#include <deque>
#include <functional>
#include <memory>
#include <string>
#include <vector>

namespace imucap::sim {

enum class LossReason { PeerClosed, IoError, Timeout, ProtocolError };

class ControlConnection : public std::enable_shared_from_this<ControlConnection> {
 public:
  struct Params {
    Duration keepalive_interval = std::chrono::milliseconds(500);
    Duration link_timeout = std::chrono::seconds(3);
    /// While gate->cut, nothing is written or read (both wait in their buffers, as TCP's would); resume() goes on.
    const NetworkGate* gate = nullptr;
  };
  /// Every decoded message but Ping and Pong (answered and consumed here).
  using MessageHandler = std::function<void(const protocol::Message&)>;
  /// Called once when the connection fails; the owner then calls abort() or closeWithGoodbye().
  using LostHandler = std::function<void(LossReason, const std::string&)>;
  using TimeSource = std::function<std::uint64_t()>;

  ControlConnection(asio::io_context& io, Params params, Logger logger, TimeSource device_time_us);
  ~ControlConnection();
  ControlConnection(const ControlConnection&) = delete;
  ControlConnection& operator=(const ControlConnection&) = delete;

  /// Connects within `timeout`; on success starts reading and the keep-alive, then calls `done` with ok().
  void connect(const asio::ip::tcp::endpoint& peer, Duration timeout, MessageHandler on_message,
               LostHandler on_lost, std::function<void(Status)> done);
  void send(const protocol::Message& message);
  /// Sends Goodbye after what is queued, then closes; gives up waiting after `linger`. `closed` runs once the
  /// socket is closed.
  void closeWithGoodbye(protocol::GoodbyeReason reason, Duration linger, std::function<void()> closed = {});
  /// Closes at once, without Goodbye.
  void abort();
  /// After a network cut: writes what was queued meanwhile and reads again.
  void resume();

 private:
  void startSession();
  void readSome();
  void onRead(const std::error_code& ec, std::size_t n);
  void writeNext();
  void armPing();
  void armWatchdog();
  void lose(LossReason reason, const std::string& why);
  void closeSocket();

  asio::ip::tcp::socket socket_;
  asio::steady_timer connect_timer_;
  asio::steady_timer ping_timer_;
  asio::steady_timer watchdog_timer_;
  asio::steady_timer linger_timer_;
  Params params_;
  Logger log_;
  TimeSource device_time_us_;
  MessageHandler on_message_;
  LostHandler on_lost_;
  std::function<void()> on_closed_;

  bool connected_ = false;  ///< the TCP connection is up (until the socket closes)
  bool active_ = false;     ///< connected and not lost or closing: handlers may be called
  bool closing_ = false;  ///< Goodbye queued; closes when the queue drains
  bool closed_ = false;
  bool writing_ = false;
  bool read_paused_ = false;  ///< a read was due during a network cut
  std::deque<std::vector<std::uint8_t>> queue_;
  std::array<std::uint8_t, 4096> rx_{};
  protocol::StreamDecoder decoder_;
  SteadyTime last_rx_{};
  std::uint32_t ping_nonce_ = 0;
};

}  // namespace imucap::sim
