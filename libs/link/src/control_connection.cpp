#include "control_connection.hpp"

#include "net.hpp"

namespace imucap::link {

ControlConnection::ControlConnection(asio::ip::tcp::socket socket, Logger logger)
    : socket_(std::move(socket)), log_(std::move(logger)) {
  asio::error_code ec;
  const auto remote = socket_.remote_endpoint(ec);
  peer_ = ec ? std::string("unknown peer") : formatEndpoint(remote);
  socket_.set_option(asio::ip::tcp::no_delay(true), ec);
}

void ControlConnection::start(ControlListener* listener) {
  listener_ = listener;
  read();
}

void ControlConnection::read() {
  socket_.async_read_some(asio::buffer(read_buffer_),
                          [self = shared_from_this()](const asio::error_code& ec, std::size_t bytes) {
                            self->onRead(ec, bytes);
                          });
}

void ControlConnection::onRead(const asio::error_code& ec, std::size_t bytes) {
  if (closed_) return;
  if (ec) {
    finish(ec == asio::error::eof ? std::string("the suit closed the control connection")
                                  : "control connection error: " + ec.message(),
           false);
    return;
  }
  decoder_.feed(std::span<const std::uint8_t>(read_buffer_.data(), bytes));
  while (!closed_) {
    const std::optional<protocol::DecodeError> result = decoder_.next(message_);
    if (!result) break;
    if (decoder_.broken()) break;
    if (*result == protocol::DecodeError::None) {
      if (listener_ != nullptr) listener_->onControlMessage(*this, message_);
    } else if (listener_ != nullptr) {
      listener_->onControlBadMessage(*this, *result);
    }
  }
  if (closed_) return;
  if (decoder_.broken()) {
    finish(std::string("broken framing on the control connection from ") + peer_ + ": " +
               std::string(protocol::toString(decoder_.brokenReason())),
           true);
    return;
  }
  read();
}

void ControlConnection::send(const protocol::Message& message) {
  if (closed_ || close_after_write_) return;
  write_queue_.push_back(protocol::encode(message));
  if (!writing_) writeNext();
}

void ControlConnection::sendAndClose(const protocol::Message& message, std::function<void()> on_done) {
  if (closed_ || close_after_write_) {
    if (on_done) on_done();
    return;
  }
  write_queue_.push_back(protocol::encode(message));
  close_after_write_ = true;
  on_close_done_ = std::move(on_done);
  listener_ = nullptr;
  if (!writing_) writeNext();
}

void ControlConnection::writeNext() {
  if (write_queue_.empty()) {
    writing_ = false;
    if (close_after_write_) finishClose();
    return;
  }
  writing_ = true;
  asio::async_write(socket_, asio::buffer(write_queue_.front()),
                    [self = shared_from_this()](const asio::error_code& ec, std::size_t) {
                      if (self->closed_) return;
                      self->write_queue_.pop_front();
                      if (ec) {
                        if (self->close_after_write_) {
                          self->finishClose();
                        } else {
                          self->finish("cannot write to the control connection: " + ec.message(), false);
                        }
                        return;
                      }
                      self->writeNext();
                    });
}

void ControlConnection::finish(const std::string& reason, bool framing_error) {
  // The listener hears (and counts) the end before the peer can see the socket close.
  ControlListener* listener = listener_;
  listener_ = nullptr;
  if (listener != nullptr) listener->onControlClosed(*this, reason, framing_error);
  close();
}

void ControlConnection::finishClose() {
  asio::error_code ec;
  socket_.shutdown(asio::ip::tcp::socket::shutdown_send, ec);
  auto done = std::move(on_close_done_);
  close();
  if (done) done();
}

void ControlConnection::close() {
  if (closed_) return;
  closed_ = true;
  listener_ = nullptr;
  // The queue stays: a write in flight still refers to its front until the aborted handler has run.
  asio::error_code ec;
  socket_.close(ec);
  if (on_close_done_) {
    auto done = std::move(on_close_done_);
    done();
  }
}

}  // namespace imucap::link
