// Blocking calls from the owner's threads, carried out on the link's I/O thread.

#include "link_impl.hpp"

#include <fmt/format.h>

namespace imucap::link {

Result<protocol::Message> SuitLink::Impl::call(std::function<protocol::Message(std::uint32_t)> build,
                                               Duration timeout) {
  if (std::this_thread::get_id() == io_thread_id_.load()) {
    return makeError(ErrorCode::InvalidArgument,
                     "a blocking call on the link's own thread (from the frame handler) would never finish");
  }
  if (!running_.load()) return makeError(ErrorCode::Io, "not connected: the link is not running");

  auto promise = std::make_shared<std::promise<Result<protocol::Message>>>();
  std::future<Result<protocol::Message>> reply = promise->get_future();
  asio::post(io_, [this, promise, build = std::move(build), timeout] {
    if (stopping_ || !session_ || !session_->isOpen() ||
        (state_ != LinkState::Connected && state_ != LinkState::Streaming)) {
      promise->set_value(makeError(ErrorCode::Io, fmt::format("not connected to a suit (the link is {})",
                                                              toString(state_))));
      return;
    }
    const std::uint32_t id = session_->nextRequestId();
    session_->request(id, build(id), timeout,
                      [promise](Result<protocol::Message> result) { promise->set_value(std::move(result)); });
  });
  // The I/O thread answers within `timeout`; the margin covers a busy thread. A link stopped meanwhile drops the
  // posted work, which breaks the promise.
  if (reply.wait_for(timeout + std::chrono::seconds(2)) != std::future_status::ready) {
    return makeError(ErrorCode::Timeout, fmt::format("no answer within {:g} s", toSeconds(timeout)));
  }
  try {
    return reply.get();
  } catch (const std::future_error&) {
    return makeError(ErrorCode::Cancelled, "the link stopped before the suit answered");
  }
}

Result<std::vector<std::uint8_t>> SuitLink::readCalibration(std::uint8_t channel, Duration timeout) {
  if (channel >= protocol::kChannelCount) {
    return makeError(ErrorCode::InvalidArgument,
                     fmt::format("channel {} does not exist (0..{})", channel, protocol::kChannelCount - 1));
  }
  auto reply = impl_->call(
      [channel](std::uint32_t id) { return protocol::Message(protocol::ReadCalibration{id, channel}); }, timeout);
  if (!reply) {
    Error error = std::move(reply).error();
    error.message = fmt::format("cannot read the calibration of channel {}: {}", channel, error.message);
    return error;
  }
  const auto* data = std::get_if<protocol::CalibrationData>(&*reply);
  if (data == nullptr || data->channel != channel) {
    return makeError(ErrorCode::Protocol,
                     fmt::format("the suit answered the calibration read of channel {} with something else", channel));
  }
  return data->blob;
}

Status SuitLink::writeCalibration(std::uint8_t channel, const std::vector<std::uint8_t>& blob, Duration timeout) {
  if (channel >= protocol::kChannelCount) {
    return makeError(ErrorCode::InvalidArgument,
                     fmt::format("channel {} does not exist (0..{})", channel, protocol::kChannelCount - 1));
  }
  if (blob.size() > protocol::kMaxCalibrationBlob) {
    return makeError(ErrorCode::InvalidArgument, fmt::format("a calibration of {} bytes is over the suit's limit of {}",
                                                             blob.size(), protocol::kMaxCalibrationBlob));
  }
  auto reply = impl_->call(
      [channel, blob](std::uint32_t id) { return protocol::Message(protocol::WriteCalibration{id, channel, blob}); },
      timeout);
  if (!reply) {
    Error error = std::move(reply).error();
    error.message = fmt::format("cannot write the calibration of channel {}: {}", channel, error.message);
    return error;
  }
  if (!std::holds_alternative<protocol::Ack>(*reply)) {
    return makeError(ErrorCode::Protocol,
                     fmt::format("the suit answered the calibration write of channel {} with something else", channel));
  }
  return ok();
}

}  // namespace imucap::link
