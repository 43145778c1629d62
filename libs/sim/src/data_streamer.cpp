#include "data_streamer.hpp"

#include "imucap/protocol/codec.hpp"

#include <chrono>

namespace imucap::sim {
namespace {

std::shared_ptr<FrameSource> makeSource(const SuitParams& params) {
  if (params.frame_source) return params.frame_source;
  return std::make_shared<FrameGenerator>(params);
}

Duration periodOf(unsigned rate_hz) {
  return std::chrono::duration_cast<Duration>(std::chrono::nanoseconds(1'000'000'000LL / rate_hz));
}

}  // namespace

DataStreamer::DataStreamer(asio::io_context& io, asio::ip::udp::socket& socket, const SuitParams& params,
                           CounterBoard& counters, Logger logger, SteadyTime boot, const NetworkGate& gate)
    : socket_(socket),
      timer_(io),
      params_(params),
      counters_(counters),
      log_(std::move(logger)),
      boot_(boot),
      gate_(gate),
      source_(makeSource(params)),
      faults_(params.faults, params.seed),
      rate_hz_(params.sample_rate_hz),
      period_(periodOf(params.sample_rate_hz)) {}

void DataStreamer::beginSession(const asio::ip::udp::endpoint& destination, std::uint32_t session_id) {
  endSession();
  destination_ = destination;
  session_id_ = session_id;
  sequence_ = 0;
  session_frames_ = 0;
  stream_start_.reset();
  send_error_logged_ = false;
}

void DataStreamer::start(std::uint16_t rate_hz) {
  if (streaming_) return;
  streaming_ = true;
  rate_hz_ = rate_hz;
  period_ = periodOf(rate_hz);
  const SteadyTime now = std::chrono::steady_clock::now();
  if (!stream_start_) stream_start_ = now;
  next_ = now;
  source_->restart();
  last_instant_.reset();
  arm();
}

void DataStreamer::setRate(std::uint16_t rate_hz) {
  if (rate_hz == rate_hz_) return;
  rate_hz_ = rate_hz;
  period_ = periodOf(rate_hz);
  if (!streaming_ || !last_instant_) return;
  next_ = *last_instant_ + period_;
  arm();
}

void DataStreamer::stop() {
  if (!streaming_) return;
  streaming_ = false;
  ++generation_;
  timer_.cancel();
  flushHeld();
}

void DataStreamer::endSession() {
  stop();
  session_id_ = 0;
}

std::uint64_t DataStreamer::dropoutMask(SteadyTime now) const {
  if (!stream_start_) return 0;
  return faults_.dropoutMask(toSeconds(now - *stream_start_)) & params_.fitted_mask;
}

std::uint64_t DataStreamer::takeSaturatedMask() { return source_->takeSaturatedMask(); }

void DataStreamer::arm() {
  const std::uint64_t generation = ++generation_;
  timer_.expires_at(next_);
  timer_.async_wait([this, generation](const std::error_code& ec) { onTimer(generation, ec); });
}

void DataStreamer::onTimer(std::uint64_t generation, const std::error_code& ec) {
  if (ec || generation != generation_ || !streaming_) return;
  const SteadyTime now = std::chrono::steady_clock::now();
  for (int sent = 0; sent < kMaxBurst && next_ <= now; ++sent) {
    emitFrame(next_);
    next_ += period_;
  }
  if (next_ <= now) {
    const auto behind = (now - next_) / period_ + 1;
    next_ += behind * period_;
    counters_.add(&SuitCounters::timing_slips);
    log_.debug("streamer fell behind; skipped {} sampling instants", behind);
  }
  arm();
}

void DataStreamer::emitFrame(SteadyTime instant) {
  last_instant_ = instant;
  const Duration since_boot = instant - boot_;
  const std::uint64_t present = params_.fitted_mask & ~dropoutMask(instant);
  const auto device_time_us = static_cast<std::uint64_t>(toMicroseconds(since_boot));
  frame_.session_id = session_id_;
  frame_.sequence = sequence_++;
  source_->build(device_time_us, present, static_cast<double>(rate_hz_), frame_);
  if (params_.on_frame) params_.on_frame(FrameEvent{frame_.session_id, frame_.sequence, device_time_us});
  ++session_frames_;
  counters_.add(&SuitCounters::frames_generated);

  const std::size_t size = protocol::encodeDataFrame(frame_, buffer_);
  if (size == 0) {
    log_.error("data frame does not fit a datagram; not sent");
    return;
  }
  const std::span<std::uint8_t> datagram(buffer_.data(), size);
  const FrameFault fault = faults_.next();
  if (gate_.cut) {
    // Sampled and sent into a dead network: the same draws as when sent, so the faults after the cut do not shift.
    if (fault == FrameFault::Corrupt) {
      (void)faults_.corruptOffset(size);
      (void)faults_.corruptMask();
    }
    counters_.add(&SuitCounters::frames_cut);
    if (held_size_ != 0) {
      held_size_ = 0;
      counters_.add(&SuitCounters::frames_cut);
    }
    return;
  }
  switch (fault) {
    case FrameFault::None:
      send(datagram);
      if (held_size_ != 0) {
        // The held frame goes out right after its successor.
        send(std::span<const std::uint8_t>(held_.data(), held_size_));
        held_size_ = 0;
        counters_.add(&SuitCounters::frames_reordered);
      }
      break;
    case FrameFault::Drop:
      counters_.add(&SuitCounters::frames_dropped);
      break;
    case FrameFault::Reorder:
      std::copy(datagram.begin(), datagram.end(), held_.begin());
      held_size_ = size;
      break;
    case FrameFault::Duplicate:
      send(datagram);
      send(datagram);
      counters_.add(&SuitCounters::frames_duplicated);
      break;
    case FrameFault::Corrupt:
      datagram[faults_.corruptOffset(size)] ^= faults_.corruptMask();
      send(datagram);
      counters_.add(&SuitCounters::frames_corrupted);
      break;
  }
}

void DataStreamer::flushHeld() {
  if (held_size_ == 0) return;
  send(std::span<const std::uint8_t>(held_.data(), held_size_));
  held_size_ = 0;
}

void DataStreamer::send(std::span<const std::uint8_t> datagram) {
  std::error_code ec;
  socket_.send_to(asio::buffer(datagram.data(), datagram.size()), destination_, 0, ec);
  if (ec) {
    if (!send_error_logged_) {
      log_.warn("cannot send data to {}:{}: {}", destination_.address().to_string(), destination_.port(),
                ec.message());
      send_error_logged_ = true;
    }
    return;
  }
  counters_.add(&SuitCounters::datagrams_sent);
}

}  // namespace imucap::sim
