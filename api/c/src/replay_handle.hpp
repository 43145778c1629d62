#pragma once
// The object behind the opaque imucap_replay handle: a runtime::Replay solved on a worker thread that hands its
// frames, converted to imucap_frame, through a short bounded queue to imucap_replay_next(). The worker waits while
// the queue is full, so a slow reader holds at most kQueuedFrames frames in memory whatever the recording's length.

#include "imucap/imucap.h"
#include "outcome.hpp"

#include "imucap/core/time.hpp"
#include "imucap/runtime/replay.hpp"

#include <atomic>
#include <condition_variable>
#include <cstddef>
#include <cstdint>
#include <deque>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

namespace imucap::capi {

class ReplayHandle {
 public:
  static constexpr std::size_t kQueuedFrames = 32;

  /// Takes the opened replay and starts the worker.
  explicit ReplayHandle(std::unique_ptr<runtime::Replay> replay);
  /// Stops the worker (cancelling the replay) and joins it.
  ~ReplayHandle();
  ReplayHandle(const ReplayHandle&) = delete;
  ReplayHandle& operator=(const ReplayHandle&) = delete;

  /// 1 a frame copied into `out`, 0 the end, a negative code at an end with an error (see error()).
  std::int32_t next(imucap_frame& out);
  const char* error() const { return error_.c_str(); }
  void setError(std::string message) { error_ = std::move(message); }

 private:
  void work();

  std::unique_ptr<runtime::Replay> replay_;
  SteadyClock clock_;
  std::atomic<bool> cancel_{false};

  std::mutex mutex_;
  std::condition_variable changed_;
  std::deque<imucap_frame> queue_;  // under mutex_
  bool finished_ = false;           // under mutex_: the worker has ended; end_ holds how
  Outcome end_;                     // under mutex_
  std::string error_;               // the reader's side only

  std::thread worker_;  // last: started once everything above exists
};

}  // namespace imucap::capi

/// The opaque handle of the C ABI.
struct imucap_replay final : imucap::capi::ReplayHandle {
  using ReplayHandle::ReplayHandle;
};
