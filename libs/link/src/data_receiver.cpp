#include "data_receiver.hpp"

#include "net.hpp"

#include "imucap/protocol/codec.hpp"

namespace imucap::link {
namespace {
constexpr std::size_t kReceiveBufferSize = 65536;  // any UDP datagram, so that an oversized one is seen whole
/// The most queued datagrams endSession() takes before it lets go (a flood must not stall the I/O thread).
constexpr int kMaxDrain = 4096;
}  // namespace

DataReceiver::DataReceiver(asio::io_context& io, std::size_t reorder_window, LinkShared& shared, Logger logger)
    : socket_(io), shared_(shared), log_(std::move(logger)), buffer_(kReceiveBufferSize), tracker_(reorder_window) {}

Status DataReceiver::open(const asio::ip::address& bind_address) {
  const asio::ip::udp::endpoint local(bind_address, 0);
  asio::error_code ec;
  socket_.open(local.protocol(), ec);
  if (!ec) socket_.bind(local, ec);
  if (!ec) {
    // Room for a burst of 1000 Hz frames while the I/O thread is busy elsewhere.
    socket_.set_option(asio::socket_base::receive_buffer_size(4 << 20), ec);
    ec.clear();
  }
  if (ec) {
    socket_.close(ec);
    return makeError(ErrorCode::Io, "cannot open the UDP data port on " + bind_address.to_string() + ": " +
                                        ec.message());
  }
  port_ = socket_.local_endpoint(ec).port();
  return ok();
}

void DataReceiver::start(Deliver deliver) {
  deliver_ = std::move(deliver);
  receive();
}

void DataReceiver::close() {
  asio::error_code ec;
  socket_.close(ec);
}

void DataReceiver::beginSession(std::uint32_t session_id) {
  tracker_.flush(deliver_);
  tracker_.reset(0);
  session_ = session_id;
  publish();
}

void DataReceiver::endSession() {
  if (session_ && socket_.is_open()) {
    asio::error_code ec;
    socket_.non_blocking(true, ec);
    for (int i = 0; i < kMaxDrain && !ec; ++i) {
      const std::size_t bytes = socket_.receive_from(asio::buffer(buffer_), sender_, 0, ec);
      if (!ec) handle(bytes);
    }
  }
  tracker_.flush(deliver_);
  session_.reset();
  publish();
}

void DataReceiver::receive() {
  socket_.async_receive_from(asio::buffer(buffer_), sender_, [this](const asio::error_code& ec, std::size_t bytes) {
    if (ec == asio::error::operation_aborted || !socket_.is_open()) return;
    if (!ec) {
      handle(bytes);
      publish();
    }
    receive();
  });
}

void DataReceiver::handle(std::size_t bytes) {
  const protocol::DecodeError error = protocol::decodeDataFrame(std::span(buffer_.data(), bytes), frame_);
  switch (error) {
    case protocol::DecodeError::None: break;
    case protocol::DecodeError::BadCrc: ++crc_errors_; return;
    case protocol::DecodeError::BadVersion: ++bad_version_; return;
    default:
      ++malformed_;
      log_.trace("dropped a datagram of {} bytes from {}: {}", bytes, formatEndpoint(sender_), toString(error));
      return;
  }
  if (!session_ || frame_.session_id != *session_) {
    ++wrong_session_;
    return;
  }
  tracker_.push(frame_, deliver_);
}

void DataReceiver::publish() {
  const SequenceCounters& sequence = tracker_.counters();
  const std::lock_guard lock(shared_.mutex);
  LinkCounters& c = shared_.counters;
  c.frames_received = sequence.delivered;
  c.frames_lost = sequence.lost;
  c.duplicates = sequence.duplicates;
  c.reordered = sequence.reordered;
  c.late = sequence.late;
  c.crc_errors = crc_errors_;
  c.bad_version = bad_version_;
  c.malformed = malformed_;
  c.wrong_session = wrong_session_;
}

}  // namespace imucap::link
