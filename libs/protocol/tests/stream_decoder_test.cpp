// TCP framing: the same messages however the bytes are split, skipping of damaged messages, sticky framing errors
// and a bounded buffer.

#include "imucap/protocol/codec.hpp"
#include "test_messages.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <random>
#include <vector>

namespace imucap::protocol {
namespace {

using testing::rawMessage;
using testing::sampleMessages;

struct Pulled {
  std::vector<DecodeError> results;
  std::vector<Message> messages;  // the successful ones, in order
};

void drain(StreamDecoder& d, Pulled& into) {
  Message m;
  while (const auto r = d.next(m)) {
    into.results.push_back(*r);
    if (*r == DecodeError::None) into.messages.push_back(m);
  }
}

std::vector<std::uint8_t> concatenated(const std::vector<Message>& messages) {
  std::vector<std::uint8_t> stream;
  for (const Message& m : messages) {
    const auto bytes = encode(m);
    stream.insert(stream.end(), bytes.begin(), bytes.end());
  }
  return stream;
}

/// Feeds `stream` in chunks of the given sizes (cycled), pulling messages after every chunk.
Pulled feedInChunks(const std::vector<std::uint8_t>& stream, const std::vector<std::size_t>& sizes) {
  StreamDecoder d;
  Pulled out;
  std::size_t pos = 0;
  for (std::size_t i = 0; pos < stream.size(); ++i) {
    const std::size_t n = std::min(sizes[i % sizes.size()], stream.size() - pos);
    d.feed({stream.data() + pos, n});
    pos += n;
    drain(d, out);
  }
  EXPECT_EQ(d.buffered(), 0u);
  EXPECT_FALSE(d.broken());
  return out;
}

TEST(StreamDecoder, WholeStreamAtOnce) {
  const auto messages = sampleMessages();
  StreamDecoder d;
  d.feed(concatenated(messages));
  Pulled out;
  drain(d, out);
  EXPECT_EQ(out.messages, messages);
  EXPECT_EQ(d.buffered(), 0u);
}

TEST(StreamDecoder, ByteByByteGivesTheSameMessages) {
  const auto messages = sampleMessages();
  const Pulled out = feedInChunks(concatenated(messages), {1});
  EXPECT_EQ(out.messages, messages);
  EXPECT_EQ(out.results.size(), messages.size());
}

TEST(StreamDecoder, RandomChunkSizesGiveTheSameMessages) {
  const auto messages = sampleMessages();
  const auto stream = concatenated(messages);
  std::mt19937 rng(3u);
  std::uniform_int_distribution<std::size_t> size(1, 700);
  for (int trial = 0; trial < 20; ++trial) {
    std::vector<std::size_t> sizes(64);
    for (auto& s : sizes) s = size(rng);
    EXPECT_EQ(feedInChunks(stream, sizes).messages, messages) << "trial " << trial;
  }
}

TEST(StreamDecoder, WaitsForTheWholeMessage) {
  const auto bytes = encode(Message{Ping{5, 6}});
  StreamDecoder d;
  Message m;
  d.feed({bytes.data(), bytes.size() - 1});
  EXPECT_FALSE(d.next(m).has_value());
  EXPECT_EQ(d.buffered(), bytes.size() - 1);
  d.feed({bytes.data() + bytes.size() - 1, 1});
  ASSERT_EQ(d.next(m), DecodeError::None);
  EXPECT_EQ(std::get<Ping>(m), (Ping{5, 6}));
  EXPECT_FALSE(d.next(m).has_value());
}

TEST(StreamDecoder, SkipsAMessageWithABadCrcAndCarriesOn) {
  std::vector<std::uint8_t> stream = encode(Message{Ack{1}});
  auto damaged = encode(Message{Ack{2}});
  damaged[13] ^= 0x10;
  stream.insert(stream.end(), damaged.begin(), damaged.end());
  const auto tail = concatenated(sampleMessages());
  stream.insert(stream.end(), tail.begin(), tail.end());

  for (const std::vector<std::size_t>& sizes : {std::vector<std::size_t>{1}, std::vector<std::size_t>{7, 300, 2}}) {
    const Pulled out = feedInChunks(stream, sizes);
    ASSERT_GE(out.results.size(), 2u);
    EXPECT_EQ(out.results[0], DecodeError::None);
    EXPECT_EQ(out.results[1], DecodeError::BadCrc);
    ASSERT_EQ(out.messages.size(), 1 + sampleMessages().size());
    EXPECT_EQ(out.messages.front(), Message{Ack{1}});
    EXPECT_EQ(std::vector<Message>(out.messages.begin() + 1, out.messages.end()), sampleMessages());
  }
}

TEST(StreamDecoder, SkipsUnknownTypesAndBadFields) {
  std::vector<std::uint8_t> stream = rawMessage(0x7E, std::vector<std::uint8_t>(9, 1));
  const auto bad_field = rawMessage(static_cast<std::uint8_t>(MessageType::Goodbye), std::vector<std::uint8_t>{9});
  stream.insert(stream.end(), bad_field.begin(), bad_field.end());
  const auto ping = encode(Message{Ping{1, 1}});
  stream.insert(stream.end(), ping.begin(), ping.end());
  const Pulled out = feedInChunks(stream, {5});
  EXPECT_EQ(out.results,
            (std::vector<DecodeError>{DecodeError::UnknownType, DecodeError::BadField, DecodeError::None}));
}

TEST(StreamDecoder, BadMagicBreaksTheStreamForGood) {
  StreamDecoder d;
  const auto ping = encode(Message{Ping{1, 1}});
  d.feed(ping);
  const std::vector<std::uint8_t> garbage = {'I', 'M', 'X'};
  d.feed(garbage);
  d.feed(ping);
  Message m;
  EXPECT_EQ(d.next(m), DecodeError::None);
  EXPECT_EQ(d.next(m), DecodeError::BadMagic);
  EXPECT_TRUE(d.broken());
  EXPECT_EQ(d.brokenReason(), DecodeError::BadMagic);
  EXPECT_FALSE(d.next(m).has_value()) << "reported once";
  d.feed(ping);
  EXPECT_FALSE(d.next(m).has_value()) << "nothing after a framing error";
  EXPECT_EQ(d.buffered(), 0u);
}

TEST(StreamDecoder, BadMagicIsSeenFromTheFirstByte) {
  StreamDecoder d;
  const std::vector<std::uint8_t> one = {'X'};
  d.feed(one);
  Message m;
  EXPECT_EQ(d.next(m), DecodeError::BadMagic);
}

TEST(StreamDecoder, BadVersionBreaksTheStream) {
  StreamDecoder d;
  d.feed(rawMessage(static_cast<std::uint8_t>(MessageType::Ping), std::vector<std::uint8_t>(12), 2));
  Message m;
  EXPECT_EQ(d.next(m), DecodeError::BadVersion);
  EXPECT_TRUE(d.broken());
}

TEST(StreamDecoder, OversizedLengthBreaksTheStream) {
  StreamDecoder d;
  std::vector<std::uint8_t> header = encode(Message{Ack{1}});
  header.resize(kHeaderSize);
  const auto too_long = static_cast<std::uint32_t>(kMaxControlMessageSize + 1);
  for (std::size_t i = 0; i < 4; ++i) header[8 + i] = static_cast<std::uint8_t>(too_long >> (8 * i));
  d.feed(header);
  Message m;
  EXPECT_EQ(d.next(m), DecodeError::TooLong);
  EXPECT_EQ(d.brokenReason(), DecodeError::TooLong);
}

TEST(StreamDecoder, LargestAllowedLengthIsFramed) {
  // A length of exactly kMaxControlMessageSize frames (and then fails as a Ping of the wrong size).
  StreamDecoder d;
  d.feed(rawMessage(static_cast<std::uint8_t>(MessageType::Ping), std::vector<std::uint8_t>(kMaxControlMessageSize)));
  Message m;
  EXPECT_EQ(d.next(m), DecodeError::BadLength);
  EXPECT_FALSE(d.broken());
}

TEST(StreamDecoder, BufferStaysBoundedOverALongStream) {
  const auto messages = sampleMessages();
  const auto stream = concatenated(messages);
  StreamDecoder d;
  std::mt19937 rng(5u);
  std::uniform_int_distribution<std::size_t> size(1, 1500);
  std::size_t pulled = 0;
  std::size_t largest_store = 0;
  for (int round = 0; round < 200; ++round) {
    std::size_t pos = 0;
    while (pos < stream.size()) {
      const std::size_t n = std::min(size(rng), stream.size() - pos);
      d.feed({stream.data() + pos, n});
      pos += n;
      Message m;
      while (const auto r = d.next(m)) {
        ASSERT_EQ(*r, DecodeError::None);
        ++pulled;
      }
      largest_store = std::max(largest_store, d.storedBytes());
    }
  }
  EXPECT_EQ(pulled, 200 * messages.size());
  // At most one partial message (the largest sample is ~1 KiB) twice over, plus one chunk.
  EXPECT_LE(largest_store, 2 * 1100 + 1500);
}

}  // namespace
}  // namespace imucap::protocol
