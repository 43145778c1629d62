#pragma once
// SuitCounters shared between the suit's thread (writer) and callers of SimulatedSuit::counters() (readers).

#include "imucap/sim/simulated_suit.hpp"

#include <cstdint>
#include <mutex>

namespace imucap::sim {

class CounterBoard {
 public:
  void add(std::uint64_t SuitCounters::*field, std::uint64_t n = 1) {
    std::lock_guard lock(mutex_);
    counters_.*field += n;
  }
  SuitCounters snapshot() const {
    std::lock_guard lock(mutex_);
    return counters_;
  }

 private:
  mutable std::mutex mutex_;
  SuitCounters counters_;
};

}  // namespace imucap::sim
