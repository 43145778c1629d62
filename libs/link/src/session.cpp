#include "session.hpp"

#include <fmt/format.h>

#include <algorithm>

namespace imucap::link {
namespace {

std::string_view toString(protocol::GoodbyeReason reason) {
  switch (reason) {
    case protocol::GoodbyeReason::Shutdown: return "shutdown";
    case protocol::GoodbyeReason::Released: return "released";
    case protocol::GoodbyeReason::Timeout: return "timeout";
    case protocol::GoodbyeReason::Error: return "error";
  }
  return "unknown";
}

}  // namespace

Error errorFromSuit(const protocol::ErrorMessage& message, std::string_view what) {
  ErrorCode code = ErrorCode::Protocol;
  switch (message.code) {
    case protocol::WireError::UnsupportedRate: code = ErrorCode::Unsupported; break;
    case protocol::WireError::BadChannel: code = ErrorCode::InvalidArgument; break;
    case protocol::WireError::StorageFailed: code = ErrorCode::Io; break;
    case protocol::WireError::Busy: code = ErrorCode::Busy; break;
    case protocol::WireError::BadRequest:
    case protocol::WireError::WrongSession: code = ErrorCode::Protocol; break;
  }
  return makeError(code, fmt::format("the suit refused {}: {} (error {})", what,
                                     message.text.empty() ? std::string("no reason given") : message.text,
                                     static_cast<unsigned>(message.code)));
}

Session::Session(asio::io_context& io, std::shared_ptr<ControlConnection> connection, protocol::Hello hello,
                 std::uint32_t session_id, SessionParams params, const Clock& clock, Logger logger,
                 LinkShared& shared, LostHandler on_lost)
    : io_(io),
      connection_(std::move(connection)),
      hello_(std::move(hello)),
      session_id_(session_id),
      params_(params),
      clock_(clock),
      log_(std::move(logger)),
      shared_(shared),
      on_lost_(std::move(on_lost)),
      tick_timer_(io) {}

Session::~Session() {
  tick_timer_.cancel();
  // After close() the connection finishes writing the Goodbye on its own; otherwise it ends with the session.
  if (!ended_) connection_->close();
  failPending(makeError(ErrorCode::Cancelled, "the link stopped"));
}

void Session::start() {
  last_received_ = clock_.now();
  last_ping_ = last_received_;
  connection_->setListener(this);
  sendPing();
  scheduleTick();
}

void Session::scheduleTick() {
  // Fine enough to notice the timeout and to keep the Ping period; requests have their own timers.
  const Duration period = std::min<Duration>(params_.keepalive_interval, std::chrono::milliseconds(100));
  tick_timer_.expires_after(period);
  tick_timer_.async_wait([weak = weak_from_this()](const asio::error_code& ec) {
    if (ec) return;
    if (const auto self = weak.lock()) self->tick();
  });
}

void Session::tick() {
  if (ended_) return;
  const SteadyTime now = clock_.now();
  if (now - last_received_ > params_.link_timeout) {
    lose(fmt::format("nothing heard from the suit for {:g} s", toSeconds(now - last_received_)), true);
    return;
  }
  if (now - last_ping_ >= params_.keepalive_interval) sendPing();
  scheduleTick();
}

std::uint64_t Session::nowUs() const {
  return static_cast<std::uint64_t>(toMicroseconds(clock_.now().time_since_epoch()));
}

void Session::sendPing() {
  last_ping_ = clock_.now();
  connection_->send(protocol::Ping{next_nonce_++, nowUs()});
}

void Session::request(std::uint32_t request_id, const protocol::Message& message, Duration timeout,
                      ReplyHandler on_reply) {
  if (ended_) {
    on_reply(makeError(ErrorCode::Io, "not connected: the session with the suit has ended"));
    return;
  }
  auto timer = std::make_unique<asio::steady_timer>(io_);
  timer->expires_after(timeout);
  timer->async_wait([weak = weak_from_this(), request_id, timeout](const asio::error_code& ec) {
    if (ec) return;
    if (const auto self = weak.lock()) {
      self->resolve(request_id, makeError(ErrorCode::Timeout, fmt::format("the suit did not answer within {:g} s",
                                                                          toSeconds(timeout))));
    }
  });
  pending_[request_id] = Pending{std::move(on_reply), std::move(timer)};
  connection_->send(message);
}

void Session::resolve(std::uint32_t request_id, Result<protocol::Message> reply) {
  const auto found = pending_.find(request_id);
  if (found == pending_.end()) {
    log_.debug("a reply to request {} that is not pending (late or unknown)", request_id);
    return;
  }
  Pending pending = std::move(found->second);
  pending_.erase(found);
  pending.timer->cancel();
  pending.on_reply(std::move(reply));
}

void Session::close(protocol::GoodbyeReason reason, std::function<void()> on_done) {
  if (ended_) {
    if (on_done) on_done();
    return;
  }
  ended_ = true;
  tick_timer_.cancel();
  connection_->sendAndClose(protocol::Goodbye{reason}, std::move(on_done));
  failPending(makeError(ErrorCode::Cancelled, "the link stopped"));
}

void Session::lose(const std::string& reason, bool say_goodbye) {
  if (ended_) return;
  ended_ = true;
  tick_timer_.cancel();
  if (say_goodbye) {
    connection_->sendAndClose(protocol::Goodbye{protocol::GoodbyeReason::Timeout});
  } else {
    connection_->close();
  }
  log_.warn("session {:#010x} with suit 0x{:X} lost: {}", session_id_, hello_.device_id, reason);
  if (on_lost_) on_lost_(reason);
  failPending(makeError(ErrorCode::Io, "the session with the suit was lost: " + reason));
}

void Session::failPending(const Error& error) {
  auto pending = std::move(pending_);
  pending_.clear();
  for (auto& [id, entry] : pending) {
    entry.timer->cancel();
    entry.on_reply(error);
  }
}

void Session::countControlError() {
  const std::lock_guard lock(shared_.mutex);
  ++shared_.counters.control_errors;
}

void Session::onControlMessage(ControlConnection&, const protocol::Message& message) {
  if (ended_) return;
  last_received_ = clock_.now();
  if (const auto* status = std::get_if<protocol::Status>(&message)) {
    onStatus(*status);
  } else if (const auto* ping = std::get_if<protocol::Ping>(&message)) {
    connection_->send(protocol::Pong{ping->nonce, ping->sender_time_us, nowUs()});
  } else if (const auto* pong = std::get_if<protocol::Pong>(&message)) {
    onPong(*pong);
  } else if (const auto* ack = std::get_if<protocol::Ack>(&message)) {
    resolve(ack->request_id, protocol::Message(*ack));
  } else if (const auto* data = std::get_if<protocol::CalibrationData>(&message)) {
    resolve(data->request_id, protocol::Message(*data));
  } else if (const auto* error = std::get_if<protocol::ErrorMessage>(&message)) {
    if (error->request_id == 0 || pending_.count(error->request_id) == 0) {
      log_.warn("the suit reports an error: {} (error {})", error->text, static_cast<unsigned>(error->code));
    } else {
      resolve(error->request_id, errorFromSuit(*error, "the request"));
    }
  } else if (const auto* goodbye = std::get_if<protocol::Goodbye>(&message)) {
    lose(fmt::format("the suit said goodbye ({})", toString(goodbye->reason)), false);
  } else {
    countControlError();
    log_.debug("unexpected message type 0x{:02X} on the control connection",
               static_cast<unsigned>(protocol::typeOf(message)));
  }
}

void Session::onControlBadMessage(ControlConnection&, protocol::DecodeError error) {
  if (ended_) return;
  last_received_ = clock_.now();
  countControlError();
  log_.debug("skipped a bad control message: {}", protocol::toString(error));
}

void Session::onControlClosed(ControlConnection&, const std::string& reason, bool framing_error) {
  if (framing_error) countControlError();
  lose(reason, false);
}

void Session::onStatus(const protocol::Status& status) {
  const std::lock_guard lock(shared_.mutex);
  if (!shared_.hardware) return;
  shared_.hardware->status = status;
  shared_.hardware->received = clock_.now();
}

void Session::onPong(const protocol::Pong& pong) {
  const std::uint64_t now_us = nowUs();
  if (pong.echo_time_us > now_us) return;  // not a time this side sent
  const double rtt_ms = static_cast<double>(now_us - pong.echo_time_us) / 1000.0;
  const std::lock_guard lock(shared_.mutex);
  if (shared_.hardware) shared_.hardware->rtt_ms = rtt_ms;
}

}  // namespace imucap::link
