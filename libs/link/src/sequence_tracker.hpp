#pragma once
// Puts the data stream back in sequence order and counts what went wrong on the way: loss, duplicates, frames that
// arrived out of order (in time, or too late). No sockets and no clock, so that the rules can be tested alone.

#include "imucap/protocol/messages.hpp"

#include <cstddef>
#include <cstdint>
#include <functional>
#include <vector>

namespace imucap::link {

struct SequenceCounters {
  std::uint64_t delivered = 0;   ///< frames handed on, each sequence number once
  std::uint64_t lost = 0;        ///< sequence numbers given up on (a gap older than the window, or open at flush)
  std::uint64_t duplicates = 0;  ///< a number already delivered or held
  std::uint64_t reordered = 0;   ///< a frame that arrived after a later one and was still put in order
  std::uint64_t late = 0;        ///< a frame whose number had already been given up on (dropped)
};

/// Sequence numbers are the wire's u32, extended internally to 64 bits relative to the newest frame seen, so that the
/// wrap at 2^32 is just the next number.
///
/// Rules, for a frame with number s and `next` the lowest number neither delivered nor given up on:
/// - s == next: delivered at once, followed by every held frame that is now in order;
/// - s > next: held until the gap before it fills; when more than `reorder_window` frames are held, the oldest gap is
///   given up on (lost) and the held frames after it are delivered;
/// - s < next: a duplicate when s was delivered, late when s had been given up on;
/// - a frame is reordered when a frame with a higher number had arrived before it (and it was not late or a copy).
class SequenceTracker {
 public:
  using Deliver = std::function<void(const protocol::DataFrame&)>;

  /// `reorder_window`: frames held at most while waiting for a gap to fill (0: a gap is loss at once).
  explicit SequenceTracker(std::size_t reorder_window);

  /// Starts a new stream whose first number is `first_sequence`. Held frames must have been flushed; the counters
  /// carry on.
  void reset(std::uint32_t first_sequence = 0);
  /// Takes one frame (already checked for CRC and session); calls `deliver` for each frame now in order.
  void push(const protocol::DataFrame& frame, const Deliver& deliver);
  /// Delivers every held frame in order; the gaps between them count as lost. Gaps after the newest frame seen are
  /// not counted (nothing says those numbers were ever sent).
  void flush(const Deliver& deliver);

  const SequenceCounters& counters() const noexcept { return counters_; }
  std::size_t held() const noexcept { return held_.size(); }

 private:
  /// What became of a number below next_ (kept for the last kHistory numbers).
  enum class Fate : std::uint8_t { Unknown = 0, Delivered, Lost };
  static constexpr std::uint64_t kHistory = 4096;  // a power of two

  struct Held {
    std::uint64_t sequence = 0;
    protocol::DataFrame frame;
  };

  /// The 64-bit number of `sequence`, or -1 when it lies before the start of the stream.
  std::int64_t extend(std::uint32_t sequence) const noexcept;
  void deliverOne(const protocol::DataFrame& frame, std::uint64_t sequence, const Deliver& deliver);
  /// Delivers held frames from the front while they are in order.
  void releaseInOrder(const Deliver& deliver);
  /// Gives up on every number from next_ up to (not including) `until`.
  void giveUpUntil(std::uint64_t until);
  Fate& fate(std::uint64_t sequence) noexcept { return history_[sequence & (kHistory - 1)]; }

  std::size_t window_;
  std::uint64_t start_ = 0;  ///< first number of the stream
  std::uint64_t next_ = 0;   ///< lowest number neither delivered nor given up on
  std::uint64_t end_ = 0;    ///< one past the highest number seen
  std::vector<Held> held_;   ///< ascending numbers, all above next_
  std::vector<Fate> history_;
  SequenceCounters counters_;
};

}  // namespace imucap::link
