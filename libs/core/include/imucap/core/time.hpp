#pragma once
// Clocks are passed in, never read from a global: tests drive a ManualClock.

#include <atomic>
#include <chrono>
#include <cstdint>

namespace imucap {

using SteadyTime = std::chrono::steady_clock::time_point;
using Duration = std::chrono::steady_clock::duration;
using std::chrono::microseconds;
using std::chrono::milliseconds;
using std::chrono::seconds;

/// A monotonic time source.
class Clock {
 public:
  virtual ~Clock() = default;
  virtual SteadyTime now() const = 0;
};

/// The host's steady clock.
class SteadyClock final : public Clock {
 public:
  SteadyTime now() const override { return std::chrono::steady_clock::now(); }
};

/// A clock that moves only when told to; safe to read from several threads.
class ManualClock final : public Clock {
 public:
  explicit ManualClock(SteadyTime start = SteadyTime{}) : ticks_(start.time_since_epoch().count()) {}
  SteadyTime now() const override { return SteadyTime(Duration(ticks_.load(std::memory_order_acquire))); }
  void advance(Duration d) { ticks_.fetch_add(d.count(), std::memory_order_acq_rel); }
  void set(SteadyTime t) { ticks_.store(t.time_since_epoch().count(), std::memory_order_release); }

 private:
  std::atomic<Duration::rep> ticks_;
};

/// Microseconds since an arbitrary epoch, as a plain integer (device timestamps on the wire are in this unit).
inline std::int64_t toMicroseconds(Duration d) { return std::chrono::duration_cast<microseconds>(d).count(); }
inline double toSeconds(Duration d) { return std::chrono::duration<double>(d).count(); }

}  // namespace imucap
