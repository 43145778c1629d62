#include "sequence_tracker.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <initializer_list>
#include <vector>

namespace imucap::link {
namespace {

/// Feeds frames numbered as given and records the numbers delivered.
class Feed {
 public:
  explicit Feed(std::size_t window, std::uint32_t first = 0) : tracker_(window) { tracker_.reset(first); }

  Feed& push(std::initializer_list<std::uint32_t> sequences) {
    for (const std::uint32_t s : sequences) {
      protocol::DataFrame frame;
      frame.sequence = s;
      frame.device_time_us = s;  // lets the test check the frame itself travelled, not just its number
      tracker_.push(frame, [this](const protocol::DataFrame& f) { record(f); });
    }
    return *this;
  }
  Feed& flush() {
    tracker_.flush([this](const protocol::DataFrame& f) { record(f); });
    return *this;
  }
  const std::vector<std::uint32_t>& delivered() const { return delivered_; }
  const SequenceCounters& counters() const { return tracker_.counters(); }
  SequenceTracker& tracker() { return tracker_; }

 private:
  void record(const protocol::DataFrame& f) {
    EXPECT_EQ(f.device_time_us, f.sequence);
    delivered_.push_back(f.sequence);
  }
  SequenceTracker tracker_;
  std::vector<std::uint32_t> delivered_;
};

using Seq = std::vector<std::uint32_t>;

TEST(SequenceTracker, InOrderFramesAreDeliveredAtOnce) {
  Feed feed(4);
  feed.push({0, 1, 2, 3, 4});
  EXPECT_EQ(feed.delivered(), (Seq{0, 1, 2, 3, 4}));
  EXPECT_EQ(feed.counters().delivered, 5u);
  EXPECT_EQ(feed.counters().lost, 0u);
  EXPECT_EQ(feed.counters().reordered, 0u);
  EXPECT_EQ(feed.counters().duplicates, 0u);
  EXPECT_EQ(feed.counters().late, 0u);
  EXPECT_EQ(feed.tracker().held(), 0u);
}

TEST(SequenceTracker, ALostFrameIsGivenUpOnceTheWindowIsExceeded) {
  Feed feed(3);
  feed.push({0, 2, 3, 4});  // 1 missing; three frames held, the window is not exceeded yet
  EXPECT_EQ(feed.delivered(), (Seq{0}));
  EXPECT_EQ(feed.counters().lost, 0u);
  feed.push({5});  // four held: 1 is lost
  EXPECT_EQ(feed.delivered(), (Seq{0, 2, 3, 4, 5}));
  EXPECT_EQ(feed.counters().lost, 1u);
  EXPECT_EQ(feed.counters().reordered, 0u);
  EXPECT_EQ(feed.tracker().held(), 0u);
}

TEST(SequenceTracker, SeveralGapsAreCountedOneNumberEach) {
  Feed feed(2);
  feed.push({0, 3, 4, 7, 8, 9, 10});
  feed.flush();
  EXPECT_EQ(feed.delivered(), (Seq{0, 3, 4, 7, 8, 9, 10}));
  EXPECT_EQ(feed.counters().lost, 4u);  // 1, 2, 5, 6
  EXPECT_EQ(feed.counters().delivered, 7u);
}

TEST(SequenceTracker, ADuplicateOfADeliveredOrAHeldFrameIsCountedAndDropped) {
  Feed feed(4);
  feed.push({0, 1, 1, 0});  // copies of delivered frames
  feed.push({3, 3});        // a copy of a held frame
  feed.push({2});
  EXPECT_EQ(feed.delivered(), (Seq{0, 1, 2, 3}));
  EXPECT_EQ(feed.counters().duplicates, 3u);
  EXPECT_EQ(feed.counters().reordered, 1u);  // 2 came after 3
  EXPECT_EQ(feed.counters().lost, 0u);
}

TEST(SequenceTracker, AFrameSwappedWithItsSuccessorIsReorderedNotLost) {
  Feed feed(4);
  feed.push({0, 2, 1, 3, 5, 4, 6});
  EXPECT_EQ(feed.delivered(), (Seq{0, 1, 2, 3, 4, 5, 6}));
  EXPECT_EQ(feed.counters().reordered, 2u);
  EXPECT_EQ(feed.counters().lost, 0u);
  EXPECT_EQ(feed.counters().delivered, 7u);
}

TEST(SequenceTracker, AFrameSeveralPlacesLateIsStillPutInOrderWithinTheWindow) {
  Feed feed(4);
  feed.push({0, 2, 3, 4, 5, 1});  // 1 comes four frames late, the window holds four
  EXPECT_EQ(feed.delivered(), (Seq{0, 1, 2, 3, 4, 5}));
  EXPECT_EQ(feed.counters().reordered, 1u);
  EXPECT_EQ(feed.counters().lost, 0u);

  Feed reversed(4);
  reversed.push({3, 2, 1, 0});  // every frame but the first came after a later one
  EXPECT_EQ(reversed.delivered(), (Seq{0, 1, 2, 3}));
  EXPECT_EQ(reversed.counters().reordered, 3u);
}

TEST(SequenceTracker, AFrameThatArrivesAfterItWasGivenUpIsLate) {
  Feed feed(4);
  feed.push({0, 2, 3, 4, 5, 6});  // five held: 1 is given up
  EXPECT_EQ(feed.counters().lost, 1u);
  feed.push({1});
  EXPECT_EQ(feed.counters().late, 1u);
  EXPECT_EQ(feed.counters().duplicates, 0u);
  EXPECT_EQ(feed.counters().reordered, 0u);
  EXPECT_EQ(feed.delivered(), (Seq{0, 2, 3, 4, 5, 6}));
}

TEST(SequenceTracker, AZeroWindowGivesUpEveryGapAtOnce) {
  Feed feed(0);
  feed.push({0, 2, 1, 3});
  EXPECT_EQ(feed.delivered(), (Seq{0, 2, 3}));
  EXPECT_EQ(feed.counters().lost, 1u);
  EXPECT_EQ(feed.counters().late, 1u);
}

TEST(SequenceTracker, FramesBeforeTheFirstOneReceivedAreAGapToo) {
  Feed feed(4);
  feed.push({1, 0, 2});  // the stream starts at 0: frame 0 overtaken by frame 1
  EXPECT_EQ(feed.delivered(), (Seq{0, 1, 2}));
  EXPECT_EQ(feed.counters().reordered, 1u);
}

TEST(SequenceTracker, FlushDeliversHeldFramesAndCountsOnlyGapsBeforeThem) {
  Feed feed(8);
  feed.push({0, 1, 3, 5});
  EXPECT_EQ(feed.delivered(), (Seq{0, 1}));
  feed.flush();
  EXPECT_EQ(feed.delivered(), (Seq{0, 1, 3, 5}));
  EXPECT_EQ(feed.counters().lost, 2u);  // 2 and 4; nothing is known about 6 and on
  EXPECT_EQ(feed.tracker().held(), 0u);

  Feed clean(8);
  clean.push({0, 1, 2}).flush();
  EXPECT_EQ(clean.counters().lost, 0u);
}

TEST(SequenceTracker, ANewStreamStartsAgainAtZeroAndKeepsTheCounters) {
  Feed feed(4);
  feed.push({0, 1, 3}).flush();
  EXPECT_EQ(feed.counters().lost, 1u);
  feed.tracker().reset(0);
  feed.push({0, 1, 2});
  EXPECT_EQ(feed.delivered(), (Seq{0, 1, 3, 0, 1, 2}));
  EXPECT_EQ(feed.counters().delivered, 6u);
  EXPECT_EQ(feed.counters().duplicates, 0u);
  EXPECT_EQ(feed.counters().lost, 1u);
}

TEST(SequenceTracker, TheWrapAt2To32IsJustTheNextNumber) {
  Feed feed(4, 0xFFFFFFFDu);
  feed.push({0xFFFFFFFDu, 0xFFFFFFFEu, 0u, 0xFFFFFFFFu, 1u, 3u, 4u, 5u, 6u, 7u});
  EXPECT_EQ(feed.delivered(), (Seq{0xFFFFFFFDu, 0xFFFFFFFEu, 0xFFFFFFFFu, 0u, 1u, 3u, 4u, 5u, 6u, 7u}));
  EXPECT_EQ(feed.counters().reordered, 1u);  // 0xFFFFFFFF after 0
  EXPECT_EQ(feed.counters().lost, 1u);       // 2
  feed.push({0xFFFFFFFEu, 2u});              // old numbers from before and after the wrap
  EXPECT_EQ(feed.counters().duplicates, 1u);
  EXPECT_EQ(feed.counters().late, 1u);
}

TEST(SequenceTracker, ANumberFromBeforeTheStreamStartIsLate) {
  Feed feed(4);
  feed.push({0xFFFFFFFFu, 0});  // one before 0: cannot be part of a stream that starts at 0
  EXPECT_EQ(feed.counters().late, 1u);
  EXPECT_EQ(feed.delivered(), (Seq{0}));
}

TEST(SequenceTracker, ALongRunWithAKnownPatternCountsExactly) {
  // 10001 frames (the last one arrives): every 7th lost, every 11th sent twice, every 13th swapped with its successor.
  constexpr std::uint32_t kFrames = 10001;
  Feed feed(16);
  std::uint64_t lost = 0;
  std::uint64_t duplicated = 0;
  std::uint64_t swapped = 0;
  std::vector<std::uint32_t> wire;
  for (std::uint32_t s = 0; s < kFrames; ++s) {
    if (s % 7 == 3) {
      ++lost;
      continue;
    }
    if (s % 13 == 5 && (s + 1) % 7 != 3 && s + 1 < kFrames) {
      wire.push_back(s + 1);
      wire.push_back(s);
      ++swapped;
      ++s;
      continue;
    }
    wire.push_back(s);
    if (s % 11 == 0) {
      wire.push_back(s);
      ++duplicated;
    }
  }
  for (const std::uint32_t s : wire) feed.push({s});
  feed.flush();
  EXPECT_EQ(feed.counters().lost, lost);
  EXPECT_EQ(feed.counters().duplicates, duplicated);
  EXPECT_EQ(feed.counters().reordered, swapped);
  EXPECT_EQ(feed.counters().late, 0u);
  EXPECT_EQ(feed.counters().delivered + lost, kFrames);
  EXPECT_TRUE(std::is_sorted(feed.delivered().begin(), feed.delivered().end()));
}

}  // namespace
}  // namespace imucap::link
