// The link's life: open, start, stop, the session from its Hello to its end, reconnect; the public face.
// The search for the suit and its claim are in claim.cpp.

#include "link_impl.hpp"

#include "net.hpp"

#include <fmt/format.h>

#include <algorithm>

namespace imucap::link {
namespace {

/// How long stop() waits for the Goodbye to be written.
constexpr auto kStopGuard = std::chrono::milliseconds(500);

std::string ratesText(const std::vector<std::uint16_t>& rates) {
  std::string text;
  for (const std::uint16_t rate : rates) text += (text.empty() ? "" : ", ") + std::to_string(rate);
  return text + " Hz";
}

}  // namespace

SuitLink::Impl::Impl(LinkParams params, const Clock& clock, Logger logger)
    : params_(std::move(params)),
      clock_(clock),
      log_(std::move(logger)),
      discovery_(io_, clock_, log_.child("discovery")),
      data_(io_, params_.reorder_window, shared_, log_.child("data")),
      acceptor_(io_),
      tick_timer_(io_),
      accept_retry_timer_(io_),
      stop_guard_timer_(io_),
      rng_(std::random_device{}()) {}

SuitLink::Impl::~Impl() { stop(); }

// ---------------------------------------------------------------------------------------------- owner's thread

Status SuitLink::Impl::open() {
  const std::lock_guard api(api_mutex_);
  if (opened_) return ok();
  if (stopped_) return makeError(ErrorCode::InvalidArgument, "the link was stopped; a link runs once");
  auto address = parseAddress(params_.discovery.bind_address);
  if (!address) return address.error();
  if (Status s = discovery_.open(params_.discovery); !s) return s;
  if (Status s = data_.open(*address); !s) {
    discovery_.close();
    return s;
  }
  const asio::ip::tcp::endpoint local(*address, 0);
  asio::error_code ec;
  acceptor_.open(local.protocol(), ec);
  if (!ec) acceptor_.bind(local, ec);
  if (!ec) acceptor_.listen(asio::socket_base::max_listen_connections, ec);
  if (ec) {
    discovery_.close();
    data_.close();
    acceptor_.close(ec);
    return makeError(ErrorCode::Io, "cannot open the TCP control port on " + address->to_string() + ": " +
                                        ec.message());
  }
  discovery_port_ = discovery_.port();
  data_port_ = data_.port();
  control_port_ = acceptor_.local_endpoint(ec).port();
  opened_ = true;
  log_.debug("ports: discovery {}, data {}, control {}", discovery_port_.load(), data_port_.load(),
             control_port_.load());
  return ok();
}

Status SuitLink::Impl::start() {
  std::future<Status> result;
  {
    std::unique_lock api(api_mutex_);
    if (started_ || stopped_) {
      return makeError(ErrorCode::InvalidArgument, "the link was already started; a link runs once");
    }
    if (!opened_) {
      api.unlock();
      if (Status s = open(); !s) return s;
      api.lock();
    }
    started_ = true;
    start_promise_.emplace();
    result = start_promise_->get_future();
    search_started_ = clock_.now();
    setState(LinkState::Searching);
    if (params_.device.automatic) {
      log_.info("looking for a suit on UDP port {}", discovery_port_.load());
    } else {
      log_.info("looking for suit {} on UDP port {}", formatDeviceId(params_.device.device_id),
                discovery_port_.load());
    }
    discovery_.start([this](const DiscoveredSuit& suit) { onAnnounce(suit); },
                     [this] {
                       const std::lock_guard lock(shared_.mutex);
                       ++shared_.counters.discovery_errors;
                     });
    data_.start([this](const protocol::DataFrame& frame) { onFrame(frame); });
    accept();
    scheduleTick();
    running_ = true;
    thread_ = std::thread([this] {
      io_thread_id_ = std::this_thread::get_id();
      io_.run();
    });
  }
  // Every path out of the search ends in the promise (timeouts bound each step); the bound here only guards
  // against a broken invariant.
  const Duration bound = params_.find_timeout + params_.discovery_window + params_.claim_timeout +
                         2 * params_.request_timeout + std::chrono::seconds(10);
  Status status = makeError(ErrorCode::Internal, "the link did not finish starting");
  if (result.wait_for(bound) == std::future_status::ready) status = result.get();
  if (!status) {
    stop();
    setState(LinkState::Failed);
  }
  return status;
}

void SuitLink::Impl::stop() {
  const std::lock_guard api(api_mutex_);
  if (stopped_) return;
  stopped_ = true;
  running_ = false;
  if (thread_.joinable()) {
    asio::post(io_, [this] { shutdownOnIo(); });
    thread_.join();
  } else {
    asio::error_code ec;
    discovery_.close();
    data_.close();
    acceptor_.close(ec);
  }
  const std::lock_guard lock(shared_.mutex);
  if (shared_.state != LinkState::Failed) shared_.state = LinkState::Stopped;
}

// ---------------------------------------------------------------------------------------------- the session

void SuitLink::Impl::establish(std::shared_ptr<ControlConnection> connection, const protocol::Hello& hello) {
  const std::uint32_t session_id = session_id_;
  session_ = std::make_shared<Session>(
      io_, std::move(connection), hello, session_id,
      SessionParams{params_.keepalive_interval, params_.link_timeout}, clock_, log_.child("session"), shared_,
      [this, session_id](const std::string& reason) { onSessionLost(session_id, reason); });
  {
    const std::lock_guard lock(shared_.mutex);
    HardwareStatus hardware;
    hardware.hello = hello;
    hardware.received = clock_.now();
    hardware.status.state = protocol::DeviceState::Claimed;
    hardware.status.sample_rate_hz = hello.sample_rate_hz;
    shared_.hardware = hardware;
  }
  session_->start();
  data_.beginSession(session_id);
  setState(LinkState::Connected);
  log_.info("suit {} '{}' (firmware {}.{}.{}) connected, session {:#010x}, {} Hz", formatDeviceId(hello.device_id),
            hello.name, hello.firmware.major, hello.firmware.minor, hello.firmware.patch, session_id,
            hello.sample_rate_hz);

  const std::uint16_t rate = params_.sample_rate_hz;
  if (rate == 0 || rate == hello.sample_rate_hz) {
    requestStart();
  } else if (std::find(hello.sample_rates_hz.begin(), hello.sample_rates_hz.end(), rate) ==
             hello.sample_rates_hz.end()) {
    onSetupFailed(makeError(ErrorCode::Unsupported, fmt::format("suit {} cannot sample at {} Hz; it offers {}",
                                                                formatDeviceId(hello.device_id), rate,
                                                                ratesText(hello.sample_rates_hz))));
  } else {
    requestRate(rate);
  }
}

void SuitLink::Impl::requestRate(std::uint16_t rate_hz) {
  const std::uint32_t session_id = session_id_;
  const std::uint32_t id = session_->nextRequestId();
  session_->request(id, protocol::SetSampleRate{id, rate_hz}, params_.request_timeout,
                    [this, session_id, rate_hz](Result<protocol::Message> reply) {
                      if (!isCurrent(session_id)) return;
                      if (!reply) {
                        onSetupFailed(makeError(reply.error().code,
                                                fmt::format("cannot set the sample rate to {} Hz: {}", rate_hz,
                                                            reply.error().message)));
                        return;
                      }
                      {
                        const std::lock_guard lock(shared_.mutex);
                        if (shared_.hardware) shared_.hardware->hello.sample_rate_hz = rate_hz;
                      }
                      requestStart();
                    });
}

void SuitLink::Impl::requestStart() {
  const std::uint32_t session_id = session_id_;
  const std::uint32_t id = session_->nextRequestId();
  session_->request(id, protocol::StartStream{id}, params_.request_timeout,
                    [this, session_id](Result<protocol::Message> reply) {
                      if (!isCurrent(session_id)) return;
                      if (!reply) {
                        onSetupFailed(makeError(reply.error().code,
                                                "cannot start the stream: " + reply.error().message));
                        return;
                      }
                      onStreaming();
                    });
}

void SuitLink::Impl::onStreaming() {
  ++sessions_established_;
  if (sessions_established_ > 1) {
    const std::lock_guard lock(shared_.mutex);
    ++shared_.counters.reconnects;
  }
  setState(LinkState::Streaming);
  log_.info("streaming from suit {}", formatDeviceId(target_id_));
  if (start_promise_) {
    start_promise_->set_value(ok());
    start_promise_.reset();
  }
}

void SuitLink::Impl::onSetupFailed(const Error& error) {
  if (start_promise_) {
    failStart(error);
    return;
  }
  log_.error("{}", error.message);
  endSession(protocol::GoodbyeReason::Released);
  // A refusal would repeat on every reconnect; a timeout may not.
  setState(error.code == ErrorCode::Timeout ? LinkState::Reconnecting : LinkState::Failed);
}

void SuitLink::Impl::onSessionLost(std::uint32_t session_id, const std::string& reason) {
  if (!isCurrent(session_id)) return;
  data_.endSession();
  releaseSession();
  {
    const std::lock_guard lock(shared_.mutex);
    if (shared_.hardware) shared_.hardware->presence_mask = 0;
  }
  if (start_promise_) {
    failStart(makeError(ErrorCode::Io, fmt::format("the session with suit {} ended while it was being set up: {}",
                                                   formatDeviceId(target_id_), reason)));
    return;
  }
  if (params_.reconnect) {
    log_.info("waiting for suit {} to announce itself again", formatDeviceId(target_id_));
    setState(LinkState::Reconnecting);
  } else {
    setState(LinkState::Failed);
  }
}

void SuitLink::Impl::endSession(protocol::GoodbyeReason reason) {
  if (!session_) return;
  data_.endSession();
  session_->close(reason);
  releaseSession();
  const std::lock_guard lock(shared_.mutex);
  if (shared_.hardware) shared_.hardware->presence_mask = 0;
}

void SuitLink::Impl::releaseSession() {
  if (session_) asio::post(io_, [released = std::move(session_)] {});
  session_.reset();
}

bool SuitLink::Impl::isCurrent(std::uint32_t session_id) const {
  return !stopping_ && session_ && session_->sessionId() == session_id;
}

void SuitLink::Impl::failStart(Error error) {
  endSession(protocol::GoodbyeReason::Released);
  setState(LinkState::Failed);
  if (start_promise_) {
    start_promise_->set_value(std::move(error));
    start_promise_.reset();
  }
}

void SuitLink::Impl::shutdownOnIo() {
  stopping_ = true;
  tick_timer_.cancel();
  accept_retry_timer_.cancel();
  if (start_promise_) {
    start_promise_->set_value(makeError(ErrorCode::Cancelled, "the link was stopped before a suit was connected"));
    start_promise_.reset();
  }
  for (auto& pending : pending_) pending.connection->close();
  pending_.clear();
  asio::error_code ec;
  acceptor_.close(ec);
  discovery_.close();
  // The frames still held for reordering are delivered before the thread ends.
  data_.endSession();

  const auto finish = [this] {
    if (stop_finished_) return;
    stop_finished_ = true;
    stop_guard_timer_.cancel();
    data_.close();
    io_.stop();
  };
  if (session_ && session_->isOpen()) {
    stop_guard_timer_.expires_after(kStopGuard);
    stop_guard_timer_.async_wait([finish](const asio::error_code& wait_ec) {
      if (!wait_ec) finish();
    });
    session_->close(protocol::GoodbyeReason::Shutdown, finish);
    session_.reset();
  } else {
    session_.reset();
    finish();
  }
}

void SuitLink::Impl::setState(LinkState state) {
  state_ = state;
  const std::lock_guard lock(shared_.mutex);
  shared_.state = state;
}

void SuitLink::Impl::onFrame(const protocol::DataFrame& frame) {
  {
    const std::lock_guard lock(shared_.mutex);
    shared_.rate.record(clock_.now());
    if (shared_.hardware) shared_.hardware->presence_mask = frame.presence_mask;
  }
  if (frame_handler_) frame_handler_(frame);
}

// ---------------------------------------------------------------------------------------------- the public face

SuitLink::SuitLink(LinkParams params, const Clock& clock, Logger logger)
    : impl_(std::make_unique<Impl>(std::move(params), clock, std::move(logger))) {}
SuitLink::~SuitLink() = default;

void SuitLink::setFrameHandler(FrameHandler handler) { impl_->frame_handler_ = std::move(handler); }
Status SuitLink::open() { return impl_->open(); }
std::uint16_t SuitLink::discoveryPort() const { return impl_->discovery_port_.load(); }
std::uint16_t SuitLink::dataPort() const { return impl_->data_port_.load(); }
std::uint16_t SuitLink::controlPort() const { return impl_->control_port_.load(); }
Status SuitLink::start() { return impl_->start(); }
void SuitLink::stop() { impl_->stop(); }

LinkState SuitLink::state() const {
  const std::lock_guard lock(impl_->shared_.mutex);
  return impl_->shared_.state;
}

LinkCounters SuitLink::counters() const {
  const std::lock_guard lock(impl_->shared_.mutex);
  return impl_->shared_.counters;
}

std::optional<HardwareStatus> SuitLink::hardwareStatus() const {
  const std::lock_guard lock(impl_->shared_.mutex);
  return impl_->shared_.hardware;
}

double SuitLink::frameRateHz() const {
  const SteadyTime now = impl_->clock_.now();
  const std::lock_guard lock(impl_->shared_.mutex);
  return impl_->shared_.rate.rateHz(now);
}

}  // namespace imucap::link
