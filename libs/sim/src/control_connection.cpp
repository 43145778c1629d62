#include "control_connection.hpp"

#include <chrono>

namespace imucap::sim {

ControlConnection::ControlConnection(asio::io_context& io, Params params, Logger logger, TimeSource device_time_us)
    : socket_(io),
      connect_timer_(io),
      ping_timer_(io),
      watchdog_timer_(io),
      linger_timer_(io),
      params_(params),
      log_(std::move(logger)),
      device_time_us_(std::move(device_time_us)) {}

ControlConnection::~ControlConnection() {
  std::error_code ec;
  socket_.close(ec);
}

void ControlConnection::connect(const asio::ip::tcp::endpoint& peer, Duration timeout, MessageHandler on_message,
                                LostHandler on_lost, std::function<void(Status)> done) {
  on_message_ = std::move(on_message);
  on_lost_ = std::move(on_lost);
  auto self = shared_from_this();
  auto finished = std::make_shared<bool>(false);
  connect_timer_.expires_after(timeout);
  connect_timer_.async_wait([this, self, finished](const std::error_code& ec) {
    if (ec || *finished || closed_) return;
    std::error_code ignore;
    socket_.close(ignore);  // completes the connect with operation_aborted
  });
  socket_.async_connect(peer, [this, self, finished, peer, done = std::move(done)](const std::error_code& ec) {
    *finished = true;
    connect_timer_.cancel();
    if (closed_) return;
    if (ec) {
      const std::string what = ec == asio::error::operation_aborted ? std::string("timed out") : ec.message();
      closeSocket();
      done(makeError(ec == asio::error::operation_aborted ? ErrorCode::Timeout : ErrorCode::Io,
                     "cannot connect to " + peer.address().to_string() + ":" + std::to_string(peer.port()) + ": " +
                         what));
      return;
    }
    std::error_code ignore;
    socket_.set_option(asio::ip::tcp::no_delay(true), ignore);
    startSession();
    done(ok());
  });
}

void ControlConnection::startSession() {
  connected_ = true;
  active_ = true;
  last_rx_ = std::chrono::steady_clock::now();
  readSome();
  armPing();
  armWatchdog();
}

void ControlConnection::send(const protocol::Message& message) {
  if (closed_ || closing_) return;
  queue_.push_back(protocol::encode(message));
  if (!writing_) writeNext();
}

void ControlConnection::writeNext() {
  if (closed_) return;
  if (params_.gate != nullptr && params_.gate->cut) {
    writing_ = false;  // resume() writes the queue
    return;
  }
  if (queue_.empty()) {
    writing_ = false;
    if (closing_) closeSocket();
    return;
  }
  writing_ = true;
  auto self = shared_from_this();
  asio::async_write(socket_, asio::buffer(queue_.front()), [this, self](const std::error_code& ec, std::size_t) {
    if (closed_) return;
    if (ec) {
      writing_ = false;
      if (closing_) {
        closeSocket();
      } else {
        lose(LossReason::IoError, "write failed: " + ec.message());
      }
      return;
    }
    queue_.pop_front();
    writeNext();
  });
}

void ControlConnection::readSome() {
  if (params_.gate != nullptr && params_.gate->cut) {
    read_paused_ = true;
    return;
  }
  auto self = shared_from_this();
  socket_.async_read_some(asio::buffer(rx_), [this, self](const std::error_code& ec, std::size_t n) { onRead(ec, n); });
}

void ControlConnection::onRead(const std::error_code& ec, std::size_t n) {
  if (!active_ || closed_ || closing_) return;
  if (ec) {
    if (ec == asio::error::eof) {
      lose(LossReason::PeerClosed, "the host closed the connection");
    } else {
      lose(LossReason::IoError, "read failed: " + ec.message());
    }
    return;
  }
  last_rx_ = std::chrono::steady_clock::now();
  decoder_.feed(std::span<const std::uint8_t>(rx_.data(), n));
  protocol::Message message;
  while (active_ && !closing_) {
    const auto result = decoder_.next(message);
    if (!result) break;
    if (*result != protocol::DecodeError::None) {
      log_.warn("bad control message: {}", protocol::toString(*result));
      if (decoder_.broken()) {
        lose(LossReason::ProtocolError, std::string("control stream broken: ") +
                                            std::string(protocol::toString(decoder_.brokenReason())));
        return;
      }
      send(protocol::ErrorMessage{0, protocol::WireError::BadRequest,
                                  "undecodable message: " + std::string(protocol::toString(*result))});
      continue;
    }
    if (const auto* ping = std::get_if<protocol::Ping>(&message)) {
      send(protocol::Pong{ping->nonce, ping->sender_time_us, device_time_us_()});
      continue;
    }
    if (const auto* pong = std::get_if<protocol::Pong>(&message)) {
      const std::uint64_t now_us = device_time_us_();
      log_.trace("pong {}: round trip {} us", pong->nonce, now_us - pong->echo_time_us);
      continue;
    }
    on_message_(message);
  }
  if (active_ && !closing_ && !closed_) readSome();
}

void ControlConnection::resume() {
  if (closed_) return;
  if (!writing_ && !queue_.empty()) writeNext();
  if (read_paused_) {
    read_paused_ = false;
    if (active_ && !closing_) readSome();
  }
}

void ControlConnection::armPing() {
  auto self = shared_from_this();
  ping_timer_.expires_after(params_.keepalive_interval);
  ping_timer_.async_wait([this, self](const std::error_code& ec) {
    if (ec || !active_ || closing_ || closed_) return;
    send(protocol::Ping{++ping_nonce_, device_time_us_()});
    armPing();
  });
}

void ControlConnection::armWatchdog() {
  auto self = shared_from_this();
  const Duration tick = std::min<Duration>(params_.link_timeout / 4, std::chrono::milliseconds(250));
  watchdog_timer_.expires_after(tick);
  watchdog_timer_.async_wait([this, self](const std::error_code& ec) {
    if (ec || !active_ || closing_ || closed_) return;
    const Duration silent = std::chrono::steady_clock::now() - last_rx_;
    if (silent >= params_.link_timeout) {
      lose(LossReason::Timeout, "nothing heard from the host for " + std::to_string(toSeconds(silent)) + " s");
      return;
    }
    armWatchdog();
  });
}

void ControlConnection::lose(LossReason reason, const std::string& why) {
  if (!active_ || closing_ || closed_) return;
  active_ = false;
  ping_timer_.cancel();
  watchdog_timer_.cancel();
  if (on_lost_) on_lost_(reason, why);
}

void ControlConnection::closeWithGoodbye(protocol::GoodbyeReason reason, Duration linger,
                                         std::function<void()> closed) {
  if (closed_) {
    if (closed) closed();
    return;
  }
  on_closed_ = std::move(closed);
  if (closing_) return;
  active_ = false;
  ping_timer_.cancel();
  watchdog_timer_.cancel();
  if (!connected_ || !socket_.is_open()) {
    closeSocket();
    return;
  }
  queue_.push_back(protocol::encode(protocol::Goodbye{reason}));
  closing_ = true;
  auto self = shared_from_this();
  linger_timer_.expires_after(linger);
  linger_timer_.async_wait([this, self](const std::error_code& ec) {
    if (ec || closed_) return;
    log_.debug("goodbye not flushed in time; closing");
    closeSocket();
  });
  if (!writing_) writeNext();
}

void ControlConnection::abort() {
  active_ = false;
  closeSocket();
}

void ControlConnection::closeSocket() {
  if (closed_) return;
  closed_ = true;
  active_ = false;
  connected_ = false;
  connect_timer_.cancel();
  ping_timer_.cancel();
  watchdog_timer_.cancel();
  linger_timer_.cancel();
  std::error_code ec;
  if (socket_.is_open()) {
    socket_.shutdown(asio::ip::tcp::socket::shutdown_both, ec);
    socket_.close(ec);
  }
  queue_.clear();
  if (auto closed = std::move(on_closed_)) {
    on_closed_ = nullptr;
    closed();
  }
}

}  // namespace imucap::sim
