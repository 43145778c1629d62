#include "session_handle.hpp"

#include "frame_convert.hpp"
#include "simulator.hpp"

#include "imucap/interact/interaction.hpp"
#include "imucap/link/suit_link.hpp"

#include <algorithm>
#include <chrono>
#include <cstring>
#include <utility>

namespace imucap::capi {
namespace {

Outcome invalid(std::string message) { return failure(IMUCAP_ERROR_INVALID_ARGUMENT, std::move(message)); }
Outcome stateError(std::string message) { return failure(IMUCAP_ERROR_STATE, std::move(message)); }

template <std::size_t N>
void copyText(char (&dst)[N], std::string_view src) {
  const std::size_t n = std::min(src.size(), N - 1);
  std::memcpy(dst, src.data(), n);
  std::memset(dst + n, 0, N - n);
}

bool terminated(const char* text, std::size_t size) { return std::memchr(text, '\0', size) != nullptr; }

bool validRate(std::uint16_t hz, bool zero_ok) {
  if (hz == 0) return zero_ok;
  return hz == 100 || hz == 200 || hz == 400 || hz == 500 || hz == 1000;
}

bool validSeconds(float s) { return s > 0.0f && s <= 600.0f; }

LogLevel toLogLevel(std::uint8_t level) {
  switch (level) {
    case IMUCAP_LOG_TRACE: return LogLevel::Trace;
    case IMUCAP_LOG_DEBUG: return LogLevel::Debug;
    case IMUCAP_LOG_INFO: return LogLevel::Info;
    case IMUCAP_LOG_WARN: return LogLevel::Warn;
    case IMUCAP_LOG_ERROR: return LogLevel::Error;
    default: return LogLevel::Off;
  }
}

Duration milliseconds(std::uint32_t ms) { return std::chrono::milliseconds(ms); }

}  // namespace

Outcome validateConfig(const imucap_session_config& c) {
  if (!validRate(c.sample_rate_hz, true)) {
    return invalid("sample_rate_hz must be 0 (the suit's) or one of 100, 200, 400, 500, 1000, not " +
                   std::to_string(c.sample_rate_hz));
  }
  if (c.find_timeout_ms == 0 || c.find_timeout_ms > 600000) {
    return invalid("find_timeout_ms must be 1..600000, not " + std::to_string(c.find_timeout_ms));
  }
  if (c.discovery_window_ms > 60000) {
    return invalid("discovery_window_ms must be 0..60000, not " + std::to_string(c.discovery_window_ms));
  }
  if (!validSeconds(c.gyro_calibration_s) || !validSeconds(c.mag_calibration_s) ||
      !validSeconds(c.pose_calibration_s)) {
    return invalid("the calibration durations must be in (0, 600] s");
  }
  if (c.reconnect > 1 || c.load_calibration_from_suit > 1 || c.store_calibration_on_suit > 1 ||
      c.log_to_stderr > 1) {
    return invalid("the 0/1 flags of imucap_session_config must be 0 or 1");
  }
  if (c.log_level > IMUCAP_LOG_OFF) return invalid("log_level must be IMUCAP_LOG_TRACE..IMUCAP_LOG_OFF");
  if (!terminated(c.bind_address, sizeof(c.bind_address))) return invalid("bind_address is not NUL-terminated");
  return success();
}

SessionHandle::SessionHandle(const imucap_session_config& config)
    : config_(config),
      log_(config.log_to_stderr != 0),
      logger_(&log_, "imucap", toLogLevel(config.log_level)) {}

SessionHandle::~SessionHandle() { disconnect(); }

runtime::SessionParams SessionHandle::sessionParams() const {
  runtime::SessionParams p;
  p.link.sample_rate_hz = config_.sample_rate_hz;
  p.link.discovery.discovery_port = config_.discovery_port;
  if (config_.bind_address[0] != '\0') p.link.discovery.bind_address = config_.bind_address;
  p.link.find_timeout = milliseconds(config_.find_timeout_ms);
  p.link.discovery_window = milliseconds(config_.discovery_window_ms);
  p.link.reconnect = config_.reconnect != 0;
  p.solver.gyro_calibration_s = static_cast<double>(config_.gyro_calibration_s);
  p.solver.mag_calibration_s = static_cast<double>(config_.mag_calibration_s);
  p.solver.pose_calibration_s = static_cast<double>(config_.pose_calibration_s);
  p.load_calibration_from_suit = config_.load_calibration_from_suit != 0;
  p.store_calibration_on_suit = config_.store_calibration_on_suit != 0;
  p.scene_json = scene_json_;
  return p;
}

template <typename BeforeStart>
Outcome SessionHandle::startSession(runtime::SessionParams params, BeforeStart&& before_start) {
  auto created = runtime::Session::create(std::move(params), clock_, logger_.child("session"));
  if (!created) return fromError(created.error());
  std::unique_ptr<runtime::Session> session = std::move(created).value();
  if (Status s = session->open(); !s) return fromError(s.error());
  if (Status s = before_start(*session); !s) return fromError(s.error());
  std::shared_ptr<runtime::SnapshotChannel> channel = session->subscribe();
  if (!channel) return failure(IMUCAP_ERROR_INTERNAL, "the session gave no snapshot channel");
  if (Status s = session->start(); !s) {
    session->stop();
    return fromError(s.error());
  }
  session_ = std::move(session);
  last_stats_ = imucap_stats{};
  const std::lock_guard lock(channel_mutex_);
  channel_ = std::move(channel);
  pose_target_ = session_.get();
  return success();
}

Outcome SessionHandle::connect(const std::string& device) {
  const std::lock_guard lock(control_mutex_);
  if (session_) return stateError("already connected; call imucap_session_disconnect first");
  auto selector = link::parseDeviceSelector(device);
  if (!selector) return fromError(selector.error());
  runtime::SessionParams params = sessionParams();
  params.link.device = *selector;
  return startSession(std::move(params), [](runtime::Session&) { return ok(); });
}

Outcome SessionHandle::connectSimulator(const imucap_simulator_config& config) {
  const std::lock_guard lock(control_mutex_);
  if (session_) return stateError("already connected; call imucap_session_disconnect first");
  runtime::SessionParams params = sessionParams();
  // Only the session's own discovery socket on loopback: an ephemeral port that the simulator announces to.
  params.link.discovery.bind_address = "127.0.0.1";
  params.link.discovery.discovery_port = 0;
  params.link.discovery_window = std::chrono::milliseconds(300);
  std::unique_ptr<sim::SimulatedSuit> suit;
  auto before_start = [&](runtime::Session& session) -> Status {
    auto suit_params = simulatorParams(config, session.link().discoveryPort());
    if (!suit_params) return suit_params.error();
    suit = std::make_unique<sim::SimulatedSuit>(std::move(suit_params).value(), logger_.child("sim"));
    return suit->start();
  };
  // The device id is the simulator's (not "auto"): nothing else can be chosen by mistake.
  params.link.device.automatic = false;
  params.link.device.device_id = sim::SuitParams{}.device_id;
  Outcome started = startSession(std::move(params), before_start);
  if (!started.ok()) {
    if (suit) suit->stop();
    return started;
  }
  suit_ = std::move(suit);
  return success();
}

void SessionHandle::stopLocked() {
  {
    const std::lock_guard lock(channel_mutex_);
    channel_.reset();
    pose_target_ = nullptr;
  }
  if (session_) {
    last_stats_ = collectLocked();
    session_->stop();
    session_.reset();
  }
  if (suit_) {
    suit_->stop();
    suit_.reset();
  }
  recording_ = false;
}

void SessionHandle::disconnect() {
  const std::lock_guard lock(control_mutex_);
  stopLocked();
}

std::int32_t SessionHandle::poll(imucap_frame& out) {
  const std::unique_lock poll_lock(poll_mutex_, std::try_to_lock);
  if (!poll_lock.owns_lock()) return IMUCAP_ERROR_BUSY;
  std::shared_ptr<runtime::SnapshotChannel> channel;
  {
    const std::lock_guard lock(channel_mutex_);
    channel = channel_;
  }
  if (!channel) {
    stoppedFrame(out);
    return 0;
  }
  const bool fresh = channel->take();
  const runtime::Snapshot& snapshot = channel->front();
  toFrame(snapshot, out);
  out.age_us = snapshot.published == SteadyTime{} ? 0 : toMicroseconds(clock_.now() - snapshot.published);
  if (fresh) polls_.fetch_add(1, std::memory_order_relaxed);
  return fresh ? 1 : 0;
}

Outcome SessionHandle::requireConnected() const {
  if (!session_) return stateError("not connected; call imucap_session_connect or imucap_session_connect_simulator");
  return success();
}

Outcome SessionHandle::calibrate(runtime::CalibrationStep step) {
  const std::lock_guard lock(control_mutex_);
  if (Outcome o = requireConnected(); !o.ok()) return o;
  return fromStatus(session_->calibrate(step));
}

Outcome SessionHandle::cancelCalibration() {
  const std::lock_guard lock(control_mutex_);
  if (Outcome o = requireConnected(); !o.ok()) return o;
  return fromStatus(session_->cancelCalibration());
}

Outcome SessionHandle::loadScene(std::string scene_json) {
  const std::lock_guard lock(control_mutex_);
  if (session_) {
    if (Status s = session_->loadScene(scene_json); !s) return fromError(s.error());
  } else {
    auto scene = interact::parseScene(scene_json);
    if (!scene) return fromError(scene.error());
  }
  scene_json_ = std::move(scene_json);
  return success();
}

Outcome SessionHandle::setHandPose(body::Side side, std::optional<body::HandPose> pose) {
  // Not under control_mutex_ (connect holds it for seconds): the session only keeps the pose for its next frame,
  // and stopLocked() clears pose_target_ under channel_mutex_ before it stops the session.
  const std::lock_guard lock(channel_mutex_);
  if (pose_target_ == nullptr) {
    return stateError("not connected; call imucap_session_connect or imucap_session_connect_simulator");
  }
  return fromStatus(pose_target_->setHandPose(side, std::move(pose)));
}

Outcome SessionHandle::startRecording(const std::string& path) {
  const std::lock_guard lock(control_mutex_);
  if (Outcome o = requireConnected(); !o.ok()) return o;
  if (recording_) return stateError("a recording is running; call imucap_session_stop_recording first");
  if (Status s = session_->startRecording(path); !s) return fromError(s.error());
  recording_ = true;
  return success();
}

Outcome SessionHandle::stopRecording() {
  const std::lock_guard lock(control_mutex_);
  if (Outcome o = requireConnected(); !o.ok()) return o;
  if (!recording_) return stateError("no recording is running");
  recording_ = false;
  return fromStatus(session_->stopRecording());
}

imucap_stats SessionHandle::collectLocked() const {
  imucap_stats out{};
  if (!session_) return last_stats_;
  const runtime::SessionStats s = session_->stats();
  const link::LinkCounters c = session_->link().counters();
  out.frames_solved = s.frames_solved;
  out.frames_dropped = s.frames_dropped;
  out.commands_applied = s.commands_applied;
  out.calibration_writes = s.calibration_writes;
  out.calibration_write_errors = s.calibration_write_errors;
  out.frames_received = c.frames_received;
  out.frames_lost = c.frames_lost;
  out.crc_errors = c.crc_errors;
  out.malformed = c.malformed;
  out.reconnects = c.reconnects;
  return out;
}

void SessionHandle::stats(imucap_stats& out) {
  const std::uint32_t size = out.struct_size;
  {
    const std::lock_guard lock(control_mutex_);
    out = collectLocked();
  }
  out.struct_size = size;
  out.polls = polls_.load(std::memory_order_relaxed);
  out.log_lines_dropped = log_.dropped();
}

bool SessionHandle::nextLog(imucap_log_message& out) {
  auto line = log_.take();
  if (!line) return false;
  out.level = static_cast<std::int32_t>(line->level);
  copyText(out.component, line->component);
  copyText(out.text, line->text);
  return true;
}

void SessionHandle::setError(std::string message) {
  const std::lock_guard lock(error_mutex_);
  errors_[std::this_thread::get_id()] = std::move(message);
}

const char* SessionHandle::lastError() {
  const std::lock_guard lock(error_mutex_);
  const auto it = errors_.find(std::this_thread::get_id());
  return it == errors_.end() ? "" : it->second.c_str();
}

}  // namespace imucap::capi
