#pragma once
// The object behind the opaque imucap_session handle: the caller's configuration, the runtime session (once
// connected), the built-in simulator (when asked for), the channel that poll reads, the log queue and the
// per-thread error texts. Thread rules: imucap.h.

#include "imucap/imucap.h"
#include "log_queue.hpp"
#include "outcome.hpp"

#include "imucap/core/result.hpp"
#include "imucap/core/time.hpp"
#include "imucap/runtime/session.hpp"
#include "imucap/sim/simulated_suit.hpp"

#include <atomic>
#include <cstdint>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <unordered_map>

namespace imucap::capi {

/// Checks a caller's configuration (sizes, ranges, text termination).
Outcome validateConfig(const imucap_session_config& config);

class SessionHandle {
 public:
  explicit SessionHandle(const imucap_session_config& config);
  ~SessionHandle();
  SessionHandle(const SessionHandle&) = delete;
  SessionHandle& operator=(const SessionHandle&) = delete;

  Outcome connect(const std::string& device);
  Outcome connectSimulator(const imucap_simulator_config& config);
  void disconnect();

  /// 1 new, 0 the same (or nothing), IMUCAP_ERROR_BUSY when another poll runs.
  std::int32_t poll(imucap_frame& out);

  Outcome calibrate(runtime::CalibrationStep step);
  Outcome cancelCalibration();
  Outcome loadScene(std::string scene_json);
  /// A tracker's hand pose (empty: released); never waits for the control calls.
  Outcome setHandPose(body::Side side, std::optional<body::HandPose> pose);
  Outcome startRecording(const std::string& path);
  Outcome stopRecording();
  void stats(imucap_stats& out);
  bool nextLog(imucap_log_message& out);

  /// Keeps the text as the calling thread's last error; lastError() returns it.
  void setError(std::string message);
  const char* lastError();

 private:
  runtime::SessionParams sessionParams() const;
  /// Creates, (opens,) subscribes and starts; `before_start` runs after open() (the simulator needs the port).
  template <typename BeforeStart>
  Outcome startSession(runtime::SessionParams params, BeforeStart&& before_start);
  void stopLocked();
  imucap_stats collectLocked() const;
  Outcome requireConnected() const;

  const imucap_session_config config_;
  SteadyClock clock_;
  LogQueue log_;          // outlives everything that logs into it (declared before them)
  Logger logger_;

  std::mutex control_mutex_;  // connect, disconnect, commands, stats
  std::unique_ptr<sim::SimulatedSuit> suit_;
  std::unique_ptr<runtime::Session> session_;
  std::string scene_json_;    // the scene of the next connection
  bool recording_ = false;
  imucap_stats last_stats_{};

  std::mutex channel_mutex_;  // held only to copy or swap the pointers, or to hand a pose to the session
  std::shared_ptr<runtime::SnapshotChannel> channel_;
  runtime::Session* pose_target_ = nullptr;  // session_ while it runs, for setHandPose (under channel_mutex_)
  std::mutex poll_mutex_;     // polls never wait for each other: try_lock
  std::atomic<std::uint64_t> polls_{0};

  std::mutex error_mutex_;
  std::unordered_map<std::thread::id, std::string> errors_;
};

}  // namespace imucap::capi

/// The opaque handle of the C ABI.
struct imucap_session final : imucap::capi::SessionHandle {
  using SessionHandle::SessionHandle;
};
