#include "sequence_tracker.hpp"

#include <algorithm>

namespace imucap::link {

SequenceTracker::SequenceTracker(std::size_t reorder_window)
    : window_(reorder_window), history_(kHistory, Fate::Unknown) {
  held_.reserve(window_ + 1);
}

void SequenceTracker::reset(std::uint32_t first_sequence) {
  held_.clear();
  std::fill(history_.begin(), history_.end(), Fate::Unknown);
  start_ = first_sequence;
  next_ = first_sequence;
  end_ = first_sequence;
}

std::int64_t SequenceTracker::extend(std::uint32_t sequence) const noexcept {
  // Signed distance from the newest number seen, modulo 2^32: frames within 2^31 either side are placed correctly.
  const auto distance = static_cast<std::int32_t>(sequence - static_cast<std::uint32_t>(end_));
  const std::int64_t extended = static_cast<std::int64_t>(end_) + distance;
  return extended < static_cast<std::int64_t>(start_) ? -1 : extended;
}

void SequenceTracker::push(const protocol::DataFrame& frame, const Deliver& deliver) {
  const std::int64_t extended = extend(frame.sequence);
  if (extended < 0) {  // before the stream began: nothing this stream could deliver
    ++counters_.late;
    return;
  }
  const auto sequence = static_cast<std::uint64_t>(extended);

  if (sequence < next_) {
    const bool remembered = next_ - sequence <= kHistory;
    if (remembered && fate(sequence) == Fate::Delivered) {
      ++counters_.duplicates;
    } else {
      ++counters_.late;
    }
    return;
  }

  const bool after_a_later_one = sequence < end_;
  if (sequence == next_) {
    if (after_a_later_one) ++counters_.reordered;
    deliverOne(frame, sequence, deliver);
    releaseInOrder(deliver);
    return;
  }

  const auto position = std::lower_bound(held_.begin(), held_.end(), sequence,
                                         [](const Held& held, std::uint64_t s) { return held.sequence < s; });
  if (position != held_.end() && position->sequence == sequence) {
    ++counters_.duplicates;
    return;
  }
  if (after_a_later_one) ++counters_.reordered;
  held_.insert(position, Held{sequence, frame});
  end_ = std::max(end_, sequence + 1);

  while (held_.size() > window_) {
    giveUpUntil(held_.front().sequence);
    releaseInOrder(deliver);
  }
}

void SequenceTracker::flush(const Deliver& deliver) {
  while (!held_.empty()) {
    giveUpUntil(held_.front().sequence);
    releaseInOrder(deliver);
  }
}

void SequenceTracker::deliverOne(const protocol::DataFrame& frame, std::uint64_t sequence, const Deliver& deliver) {
  fate(sequence) = Fate::Delivered;
  ++counters_.delivered;
  next_ = sequence + 1;
  end_ = std::max(end_, next_);
  if (deliver) deliver(frame);
}

void SequenceTracker::releaseInOrder(const Deliver& deliver) {
  std::size_t released = 0;
  while (released < held_.size() && held_[released].sequence == next_) {
    deliverOne(held_[released].frame, held_[released].sequence, deliver);
    ++released;
  }
  held_.erase(held_.begin(), held_.begin() + static_cast<std::ptrdiff_t>(released));
}

void SequenceTracker::giveUpUntil(std::uint64_t until) {
  if (until <= next_) return;
  counters_.lost += until - next_;
  // Only the last kHistory numbers are remembered; older ones count as late if they ever turn up.
  for (std::uint64_t s = std::max(next_, until > kHistory ? until - kHistory : 0); s < until; ++s) {
    fate(s) = Fate::Lost;
  }
  next_ = until;
}

}  // namespace imucap::link
