#pragma once
// Per-frame fault decisions for the data stream, from a seeded RNG.
//
// One uniform draw per frame picks at most one fault: [0, loss) drop, then reorder, duplicate, corrupt and the start
// of a loss burst in turn, the rest clean, so each fault happens with exactly its probability; the frames of a burst
// after its first are dropped without a draw. The decision for the following frame is
// drawn one frame ahead: a reorder (hold this frame, send it right after the next) is only kept when the next frame
// is clean, so that a held frame is never paired with a lost, duplicated, corrupted or held successor and the
// counters stay exact; otherwise the frame goes out clean.

#include "imucap/sim/simulated_suit.hpp"

#include <cstddef>
#include <cstdint>
#include <optional>
#include <random>

namespace imucap::sim {

enum class FrameFault : std::uint8_t { None, Drop, Reorder, Duplicate, Corrupt };

class FaultInjector {
 public:
  FaultInjector(const FaultParams& params, std::uint64_t seed);

  /// The fault of the next frame in sequence order.
  FrameFault next();
  /// For a corrupted datagram of `size` bytes: the offset of the byte to flip (within the payload, so that the
  /// header still frames the datagram and the CRC check fails) and a non-zero XOR mask.
  std::size_t corruptOffset(std::size_t size);
  std::uint8_t corruptMask();

  /// Bit c set: channel c is in a dropout `t_s` seconds after streaming started.
  std::uint64_t dropoutMask(double t_s) const;

 private:
  FrameFault draw();

  FaultParams params_;
  std::mt19937_64 rng_;
  std::optional<FrameFault> lookahead_;
  std::uint32_t burst_left_ = 0;  ///< frames still to drop in the current burst
};

}  // namespace imucap::sim
