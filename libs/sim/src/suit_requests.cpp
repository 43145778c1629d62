// SimulatedSuit: the host's requests on the control connection, and the Hello and Status the suit reports.

#include "suit_impl.hpp"

#include <algorithm>

namespace imucap::sim {

namespace {

std::string rateList(const std::vector<std::uint16_t>& rates) {
  std::string out;
  for (auto r : rates) {
    if (!out.empty()) out += ", ";
    out += std::to_string(r);
  }
  return out;
}

protocol::ErrorMessage wireError(std::uint32_t request_id, protocol::WireError code, std::string text) {
  if (text.size() > protocol::kMaxErrorText) text.resize(protocol::kMaxErrorText);
  return protocol::ErrorMessage{request_id, code, std::move(text)};
}

std::string badChannelText(unsigned channel) {
  return "channel " + std::to_string(channel) + " does not exist (channels are 0..46)";
}

}  // namespace

void SimulatedSuit::Impl::reply(const protocol::Message& m) {
  if (conn) conn->send(m);
}

void SimulatedSuit::Impl::onMessage(const protocol::Message& message) {
  std::visit([this](const auto& m) { handle(m); }, message);
}

template <typename T>
void SimulatedSuit::Impl::handle(const T& m) {
  const auto type = static_cast<unsigned>(protocol::typeOf(protocol::Message(m)));
  log.warn("the host sent a message of type 0x{:02x}, which hosts do not send", type);
  reply(wireError(0, protocol::WireError::BadRequest, "unexpected message type " + std::to_string(type)));
}

void SimulatedSuit::Impl::handle(const protocol::StartStream& m) {
  if (phase != Phase::Streaming) {
    streamer->start(rate_hz);
    setPhase(Phase::Streaming);
    log.info("streaming at {} Hz", rate_hz);
    if (!streamed_this_session) {
      streamed_this_session = true;
      armDisconnect();
    }
    if (!first_stream) {
      first_stream = std::chrono::steady_clock::now();
      armCut();
    }
  }
  reply(protocol::Ack{m.request_id});
  sendStatus();
}

void SimulatedSuit::Impl::handle(const protocol::StopStream& m) {
  if (phase == Phase::Streaming) {
    streamer->stop();
    setPhase(Phase::Connected);
    log.info("streaming stopped after {} frames", streamer->framesThisSession());
  }
  reply(protocol::Ack{m.request_id});
  sendStatus();
}

void SimulatedSuit::Impl::handle(const protocol::SetSampleRate& m) {
  const auto& rates = params.sample_rates_hz;
  if (std::find(rates.begin(), rates.end(), m.rate_hz) == rates.end()) {
    log.info("refused sample rate {} Hz", m.rate_hz);
    reply(wireError(m.request_id, protocol::WireError::UnsupportedRate,
                    "sample rate " + std::to_string(m.rate_hz) + " Hz is not supported (supported: " +
                        rateList(rates) + " Hz)"));
    return;
  }
  if (m.rate_hz != rate_hz) log.info("sample rate {} Hz", m.rate_hz);
  rate_hz = m.rate_hz;
  streamer->setRate(rate_hz);
  reply(protocol::Ack{m.request_id});
  sendStatus();
}

void SimulatedSuit::Impl::handle(const protocol::ReadCalibration& m) {
  if (m.channel >= protocol::kChannelCount) {
    reply(wireError(m.request_id, protocol::WireError::BadChannel, badChannelText(m.channel)));
    return;
  }
  reply(protocol::CalibrationData{m.request_id, m.channel, flash->read(m.channel)});
}

void SimulatedSuit::Impl::handle(const protocol::WriteCalibration& m) {
  if (m.channel >= protocol::kChannelCount) {
    reply(wireError(m.request_id, protocol::WireError::BadChannel, badChannelText(m.channel)));
    return;
  }
  if (m.blob.size() > protocol::kMaxCalibrationBlob) {
    reply(wireError(m.request_id, protocol::WireError::BadRequest, "a calibration blob holds at most 1024 bytes"));
    return;
  }
  if (Status s = flash->write(m.channel, m.blob); !s) {
    log.warn("calibration of channel {} not stored: {}", m.channel, s.error().message);
    reply(wireError(m.request_id, protocol::WireError::StorageFailed, "flash write failed: " + s.error().message));
    return;
  }
  counters.add(&SuitCounters::calibration_writes);
  log.debug("stored {} calibration bytes for channel {}", m.blob.size(), m.channel);
  reply(protocol::Ack{m.request_id});
}

void SimulatedSuit::Impl::handle(const protocol::Goodbye& m) {
  log.info("the host said goodbye (reason {}); session {} over", static_cast<unsigned>(m.reason), session_id);
  endSession(std::nullopt);
}

void SimulatedSuit::Impl::handle(const protocol::ErrorMessage& m) {
  log.warn("the host reported error {} (request {}): {}", static_cast<unsigned>(m.code), m.request_id, m.text);
}

void SimulatedSuit::Impl::sendStatus() {
  if (conn) conn->send(buildStatus());
}

protocol::Hello SimulatedSuit::Impl::buildHello() const {
  protocol::Hello hello;
  hello.device_id = params.device_id;
  hello.session_id = session_id;
  hello.name = params.name;
  hello.firmware = params.firmware;
  hello.channel_count = static_cast<std::uint8_t>(protocol::kChannelCount);
  hello.fitted_mask = params.fitted_mask;
  hello.sample_rate_hz = rate_hz;
  hello.mag_rate_hz = params.mag_rate_hz;
  hello.ranges = params.ranges;
  hello.sample_rates_hz = params.sample_rates_hz;
  return hello;
}

protocol::Status SimulatedSuit::Impl::buildStatus() {
  const SteadyTime now = std::chrono::steady_clock::now();
  status_model.advance(now, phase == Phase::Streaming);
  protocol::Status s;
  s.device_time_us = deviceTimeUs();
  s.state = deviceState();
  s.sample_rate_hz = rate_hz;
  s.battery_percent = status_model.batteryPercent();
  s.battery_mv = status_model.batteryMv();
  s.charging = 0;
  s.board_temp_cdeg = status_model.boardTempCdeg();
  if (params.board_readings) {
    const BoardReadings board = params.board_readings();
    if (board.battery_percent) s.battery_percent = *board.battery_percent;
    if (board.battery_mv) s.battery_mv = *board.battery_mv;
    if (board.charging) s.charging = *board.charging ? 1 : 0;
    if (board.board_temp_cdeg) s.board_temp_cdeg = *board.board_temp_cdeg;
  }
  s.wifi_rssi_dbm = status_model.rssiDbm();
  s.uptime_s = static_cast<std::uint32_t>(std::chrono::duration_cast<std::chrono::seconds>(now - boot).count());
  // Sequence numbers used in this session: an injected loss stands for loss on the network, so it counts as sent.
  s.frames_sent = static_cast<std::uint32_t>(streamer->framesThisSession());
  const std::uint64_t dropouts = streamer->dropoutMask(now);
  const std::uint64_t saturated = streamer->takeSaturatedMask();
  const FrameSource& source = streamer->source();
  for (std::size_t c = 0; c < protocol::kChannelCount; ++c) {
    const std::uint64_t bit = std::uint64_t{1} << c;
    const protocol::NodeHealth sensor = source.health(c);
    if ((params.fitted_mask & bit) == 0) {
      s.node_health[c] = protocol::NodeHealth::NotFitted;
    } else if (sensor != protocol::NodeHealth::Ok) {
      s.node_health[c] = sensor;  // the sensor's own report (the daemon's driver health) comes first
    } else if ((dropouts & bit) != 0) {
      s.node_health[c] = protocol::NodeHealth::NotResponding;
    } else if ((saturated & bit) != 0) {
      s.node_health[c] = protocol::NodeHealth::Saturated;
    } else {
      s.node_health[c] = protocol::NodeHealth::Ok;
    }
  }
  return s;
}

}  // namespace imucap::sim
