#pragma once
// What the link's I/O thread publishes for other threads to read: state, counters, the suit's status, the frame
// rate. One mutex guards it all; the I/O thread holds it only to copy a few numbers.

#include "imucap/core/time.hpp"
#include "imucap/link/suit_link.hpp"

#include <cstddef>
#include <mutex>
#include <optional>
#include <vector>

namespace imucap::link {

/// Frames per second over the last second, from the delivery times of recent frames.
class RateMeter {
 public:
  /// `capacity`: the most deliveries remembered (at least one second's worth at the highest rate).
  explicit RateMeter(std::size_t capacity = 4096) : times_(capacity) {}

  void record(SteadyTime t) {
    times_[head_] = t;
    head_ = (head_ + 1) % times_.size();
    if (count_ < times_.size()) ++count_;
  }

  double rateHz(SteadyTime now) const {
    const SteadyTime since = now - std::chrono::seconds(1);
    std::size_t recent = 0;
    for (std::size_t i = 0; i < count_; ++i) {
      const std::size_t index = (head_ + times_.size() - 1 - i) % times_.size();
      if (times_[index] <= since) break;
      ++recent;
    }
    return static_cast<double>(recent);
  }

 private:
  std::vector<SteadyTime> times_;
  std::size_t head_ = 0;
  std::size_t count_ = 0;
};

struct LinkShared {
  mutable std::mutex mutex;
  LinkState state = LinkState::Stopped;
  LinkCounters counters;
  std::optional<HardwareStatus> hardware;
  RateMeter rate;
};

}  // namespace imucap::link
