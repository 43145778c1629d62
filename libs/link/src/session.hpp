#pragma once
// One session with a suit, from its verified Hello to the end: requests and their replies (matched by request id,
// with timeouts), Status, keep-alive Ping/Pong and the link timeout.

#include "control_connection.hpp"
#include "link_shared.hpp"

#include "imucap/core/log.hpp"
#include "imucap/core/result.hpp"
#include "imucap/core/time.hpp"
#include "imucap/protocol/messages.hpp"

#include "link_asio.hpp"

#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <string>

namespace imucap::link {

struct SessionParams {
  Duration keepalive_interval = std::chrono::milliseconds(500);  ///< Ping period
  Duration link_timeout = std::chrono::seconds(3);               ///< silence on the connection that ends the session
};

/// The suit's refusal as an Error (its code mapped, its text kept).
Error errorFromSuit(const protocol::ErrorMessage& message, std::string_view what);

class Session final : public ControlListener, public std::enable_shared_from_this<Session> {
 public:
  /// The session ended by itself (connection closed, timeout, the suit's Goodbye). Runs once, on the I/O thread; the
  /// owner must not destroy the session from inside it (post the release instead).
  using LostHandler = std::function<void(const std::string& reason)>;
  /// The reply to a request: the Ack or CalibrationData, or why there is none.
  using ReplyHandler = std::function<void(Result<protocol::Message>)>;

  Session(asio::io_context& io, std::shared_ptr<ControlConnection> connection, protocol::Hello hello,
          std::uint32_t session_id, SessionParams params, const Clock& clock, Logger logger, LinkShared& shared,
          LostHandler on_lost);
  ~Session();
  Session(const Session&) = delete;
  Session& operator=(const Session&) = delete;

  /// Takes over the connection's messages and starts the keep-alive.
  void start();

  std::uint32_t sessionId() const noexcept { return session_id_; }
  const protocol::Hello& hello() const noexcept { return hello_; }
  bool isOpen() const noexcept { return !ended_; }

  std::uint32_t nextRequestId() noexcept { return next_request_id_++; }
  /// Sends `message` (which carries `request_id`) and calls `on_reply` once: with the reply, the suit's Error, a
  /// Timeout after `timeout`, or the end of the session.
  void request(std::uint32_t request_id, const protocol::Message& message, Duration timeout, ReplyHandler on_reply);
  /// Ends the session on purpose: Goodbye, then close. Pending requests fail (Cancelled); the lost handler does not
  /// run. `on_done` runs once the Goodbye is written (or could not be).
  void close(protocol::GoodbyeReason reason, std::function<void()> on_done = {});

 private:
  struct Pending {
    ReplyHandler on_reply;
    std::unique_ptr<asio::steady_timer> timer;
  };

  void onControlMessage(ControlConnection& connection, const protocol::Message& message) override;
  void onControlBadMessage(ControlConnection& connection, protocol::DecodeError error) override;
  void onControlClosed(ControlConnection& connection, const std::string& reason, bool framing_error) override;

  void scheduleTick();
  void tick();
  void sendPing();
  void onPong(const protocol::Pong& pong);
  void onStatus(const protocol::Status& status);
  void resolve(std::uint32_t request_id, Result<protocol::Message> reply);
  void lose(const std::string& reason, bool say_goodbye);
  void failPending(const Error& error);
  void countControlError();
  std::uint64_t nowUs() const;

  asio::io_context& io_;
  std::shared_ptr<ControlConnection> connection_;
  protocol::Hello hello_;
  std::uint32_t session_id_;
  SessionParams params_;
  const Clock& clock_;
  Logger log_;
  LinkShared& shared_;
  LostHandler on_lost_;
  asio::steady_timer tick_timer_;
  std::map<std::uint32_t, Pending> pending_;
  SteadyTime last_received_{};
  SteadyTime last_ping_{};
  std::uint32_t next_request_id_ = 1;
  std::uint32_t next_nonce_ = 1;
  bool ended_ = false;
};

}  // namespace imucap::link
