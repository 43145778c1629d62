// Encode then decode gives back the same message; golden bytes pin the format; encode keeps to what decode accepts.

#include "imucap/protocol/codec.hpp"
#include "test_messages.hpp"

#include <gtest/gtest.h>

#include <bit>
#include <set>
#include <string>
#include <vector>

namespace imucap::protocol {
namespace {

using testing::payloadOf;
using testing::sampleDataFrame;
using testing::sampleMessages;

TEST(Codec, SampleMessagesCoverEveryType) {
  std::set<MessageType> types;
  for (const Message& m : sampleMessages()) types.insert(typeOf(m));
  EXPECT_EQ(types.size(), std::variant_size_v<Message>);
}

TEST(Codec, TypeOfMatchesTheVariantAlternative) {
  EXPECT_EQ(typeOf(Message{Announce{}}), MessageType::Announce);
  EXPECT_EQ(typeOf(Message{ErrorMessage{}}), MessageType::Error);
  EXPECT_EQ(typeOf(Message{Goodbye{}}), MessageType::Goodbye);
  EXPECT_EQ(typeOf(Message{DataFrame{}}), MessageType::DataFrame);
}

TEST(Codec, EveryMessageTypeRoundTrips) {
  for (const Message& original : sampleMessages()) {
    SCOPED_TRACE(static_cast<int>(typeOf(original)));
    const std::vector<std::uint8_t> bytes = encode(original);
    ASSERT_GE(bytes.size(), kHeaderSize + kCrcSize);
    EXPECT_EQ(bytes[5], static_cast<std::uint8_t>(typeOf(original)));

    Message decoded;
    ASSERT_EQ(decode(bytes, decoded), DecodeError::None);
    EXPECT_EQ(decoded, original);
    EXPECT_TRUE(encodesLosslessly(original));
    // The encoding is canonical: encoding the decoded message gives the same bytes.
    EXPECT_EQ(encode(decoded), bytes);
  }
}

TEST(Codec, HeaderCarriesMagicVersionTypeAndLength) {
  const std::vector<std::uint8_t> bytes = encode(Message{Ack{42}});
  Header h;
  ASSERT_EQ(decodeHeader(bytes, h), DecodeError::None);
  EXPECT_EQ(h.version, kVersion);
  EXPECT_EQ(h.type, MessageType::Ack);
  EXPECT_EQ(h.flags, 0);
  EXPECT_EQ(h.payload_length, 4u);
  EXPECT_EQ(bytes.size(), kHeaderSize + 4 + kCrcSize);
}

// Golden bytes: a change to the byte layout, the header or the CRC must show up here.
TEST(Codec, GoldenPing) {
  const std::vector<std::uint8_t> expected = {
      0x49, 0x4D, 0x55, 0x43, 0x01, 0x1A, 0x00, 0x00, 0x0C, 0x00, 0x00, 0x00,  // header
      0x04, 0x03, 0x02, 0x01,                                                  // nonce
      0x88, 0x77, 0x66, 0x55, 0x44, 0x33, 0x22, 0x11,                          // sender_time_us
      0x8A, 0xF5, 0xF6, 0x4B};                                                 // CRC-32C
  EXPECT_EQ(encode(Message{Ping{0x01020304u, 0x1122334455667788ull}}), expected);
  Message m;
  ASSERT_EQ(decode(expected, m), DecodeError::None);
  EXPECT_EQ(std::get<Ping>(m), (Ping{0x01020304u, 0x1122334455667788ull}));
}

TEST(Codec, GoldenOneChannelDataFrame) {
  const std::vector<std::uint8_t> expected = {
      0x49, 0x4D, 0x55, 0x43, 0x01, 0x40, 0x00, 0x00, 0x34, 0x00, 0x00, 0x00,  // header, 52-byte payload
      0x07, 0x00, 0x00, 0x00,                                                  // session
      0x03, 0x00, 0x00, 0x00,                                                  // sequence
      0xE8, 0x03, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00,                          // device_time_us 1000
      0x20, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00,                          // presence: channel 5
      0x20, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00,                          // mag_new: channel 5
      0x01, 0x00, 0xFE, 0xFF, 0x03, 0x00,                                      // acc 1 -2 3
      0xFC, 0xFF, 0x05, 0x00, 0xFA, 0xFF,                                      // gyr -4 5 -6
      0x07, 0x00, 0xF8, 0xFF, 0x09, 0x00,                                      // mag 7 -8 9
      0xF6, 0xFF,                                                              // temperature -10
      0x4F, 0x59, 0x1C, 0x4B};                                                 // CRC-32C
  DataFrame f;
  f.session_id = 7;
  f.sequence = 3;
  f.device_time_us = 1000;
  f.presence_mask = 1u << 5;
  f.mag_new_mask = 1u << 5;
  f.nodes[5] = NodeSample{{1, -2, 3}, {-4, 5, -6}, {7, -8, 9}, -10};
  EXPECT_EQ(encode(Message{f}), expected);
  std::vector<std::uint8_t> out(expected.size());
  EXPECT_EQ(encodeDataFrame(f, out), expected.size());
  EXPECT_EQ(out, expected);
}

TEST(Codec, DataFramePresenceWithNoneOneAndAllChannels) {
  for (const std::uint64_t presence : {std::uint64_t{0}, std::uint64_t{1} << 46, std::uint64_t{1}, kAllChannelsMask}) {
    SCOPED_TRACE(presence);
    const DataFrame original = sampleDataFrame(presence);
    const std::size_t expected_size =
        kHeaderSize + kDataFrameFixedSize + kNodeRecordSize * static_cast<std::size_t>(std::popcount(presence)) +
        kCrcSize;
    ASSERT_EQ(encodedDataFrameSize(presence), expected_size);

    std::vector<std::uint8_t> buffer(kMaxDatagramSize);
    ASSERT_EQ(encodeDataFrame(original, buffer), expected_size);
    buffer.resize(expected_size);
    EXPECT_EQ(buffer, encode(Message{original}));

    DataFrame fast;
    ASSERT_EQ(decodeDataFrame(buffer, fast), DecodeError::None);
    EXPECT_EQ(fast, original);
    Message generic;
    ASSERT_EQ(decode(buffer, generic), DecodeError::None);
    EXPECT_EQ(std::get<DataFrame>(generic), original);
  }
  EXPECT_EQ(encodedDataFrameSize(0), 48u);
  EXPECT_EQ(encodedDataFrameSize(kAllChannelsMask), 988u);
}

TEST(Codec, EncodeDataFrameRefusesASmallBuffer) {
  const DataFrame f = sampleDataFrame();
  std::vector<std::uint8_t> out(encodedDataFrameSize(f.presence_mask) - 1, 0xEE);
  EXPECT_EQ(encodeDataFrame(f, out), 0u);
  EXPECT_EQ(out, std::vector<std::uint8_t>(out.size(), 0xEE)) << "nothing written";
  EXPECT_EQ(encodeDataFrame(f, {}), 0u);
}

TEST(Codec, AbsentChannelsAreNotSentAndDecodeAsZero) {
  DataFrame f = sampleDataFrame(0b1010);
  f.nodes[0].acc = {111, 222, 333};  // channel 0 is absent: not on the wire
  std::vector<std::uint8_t> bytes = encode(Message{f});
  EXPECT_EQ(bytes.size(), encodedDataFrameSize(0b1010));

  DataFrame decoded = sampleDataFrame();  // stale values everywhere must be overwritten
  ASSERT_EQ(decodeDataFrame(bytes, decoded), DecodeError::None);
  EXPECT_EQ(decoded.nodes[0], NodeSample{});
  EXPECT_EQ(decoded.nodes[2], NodeSample{});
  EXPECT_EQ(decoded.nodes[1], f.nodes[1]);
  EXPECT_EQ(decoded.nodes[3], f.nodes[3]);
  EXPECT_FALSE(encodesLosslessly(Message{f}));
}

TEST(Codec, RecordsAreInAscendingChannelOrder) {
  DataFrame f;
  f.presence_mask = (std::uint64_t{1} << 46) | (std::uint64_t{1} << 2);
  f.nodes[2].temperature = 0x0102;
  f.nodes[46].temperature = 0x0304;
  const std::vector<std::uint8_t> bytes = encode(Message{f});
  const std::size_t first = kHeaderSize + kDataFrameFixedSize;
  EXPECT_EQ(bytes[first + 18], 0x02);  // channel 2's temperature, low byte
  EXPECT_EQ(bytes[first + kNodeRecordSize + 18], 0x04);  // then channel 46's
}

// ---- encode keeps within what decode accepts ----

Message roundTrip(const Message& m) {
  Message back;
  EXPECT_EQ(decode(encode(m), back), DecodeError::None);
  return back;
}

TEST(CodecClamp, LongNameIsCutAtACharacterBoundary) {
  Announce a;
  a.sample_rates_hz = {200};
  // 33 bytes, the last character two bytes wide (append, not operator+: with the tests' precompiled header g++ 12
  // -O2 reports a false -Warray-bounds inside libstdc++'s concatenation).
  a.name = std::string(31, 'x').append("\xC3\xA9");
  EXPECT_FALSE(encodesLosslessly(Message{a}));
  EXPECT_EQ(std::get<Announce>(roundTrip(Message{a})).name, std::string(31, 'x'));
  a.name = std::string(40, 'y');
  EXPECT_EQ(std::get<Announce>(roundTrip(Message{a})).name, std::string(kMaxNameLength, 'y'));
  a.name = std::string(kMaxNameLength, 'z');
  EXPECT_TRUE(encodesLosslessly(Message{a}));
}

TEST(CodecClamp, ChannelCountAndMasksAreClamped) {
  Hello h;
  h.channel_count = 0;
  h.fitted_mask = ~std::uint64_t{0};
  auto back = std::get<Hello>(roundTrip(Message{h}));
  EXPECT_EQ(back.channel_count, 1);
  EXPECT_EQ(back.fitted_mask, kAllChannelsMask);
  h.channel_count = 200;
  EXPECT_EQ(std::get<Hello>(roundTrip(Message{h})).channel_count, kChannelCount);

  DataFrame f = sampleDataFrame();
  f.presence_mask = ~std::uint64_t{0};
  f.mag_new_mask = ~std::uint64_t{0};
  const auto frame = std::get<DataFrame>(roundTrip(Message{f}));
  EXPECT_EQ(frame.presence_mask, kAllChannelsMask);
  EXPECT_EQ(frame.mag_new_mask, kAllChannelsMask);
  f.presence_mask = 0b11;
  f.mag_new_mask = 0b110;
  EXPECT_EQ(std::get<DataFrame>(roundTrip(Message{f})).mag_new_mask, 0b10u);
}

TEST(CodecClamp, ListsBlobsAndTextAreTruncated) {
  Announce a;
  a.sample_rates_hz = {1, 2, 3, 4, 5, 6, 7, 8, 9, 10};
  EXPECT_EQ(std::get<Announce>(roundTrip(Message{a})).sample_rates_hz,
            (std::vector<std::uint16_t>{1, 2, 3, 4, 5, 6, 7, 8}));

  WriteCalibration w;
  w.blob.assign(kMaxCalibrationBlob + 10, 0x42);
  EXPECT_EQ(std::get<WriteCalibration>(roundTrip(Message{w})).blob.size(), kMaxCalibrationBlob);

  ErrorMessage e;
  e.text = std::string(kMaxErrorText + 100, 'e');
  EXPECT_EQ(std::get<ErrorMessage>(roundTrip(Message{e})).text.size(), kMaxErrorText);
}

TEST(CodecClamp, FlagsSessionAndEnumsStayDecodable) {
  Status s;
  s.charging = 7;
  EXPECT_EQ(std::get<Status>(roundTrip(Message{s})).charging, 1);
  s.charging = 0;
  s.state = static_cast<DeviceState>(9);
  s.node_health[3] = static_cast<NodeHealth>(200);
  const auto status = std::get<Status>(roundTrip(Message{s}));
  EXPECT_EQ(status.state, DeviceState::Idle);
  EXPECT_EQ(status.node_health[3], NodeHealth::Fault);

  EXPECT_EQ(std::get<Claim>(roundTrip(Message{Claim{1, 0, 2, 3}})).session_id, 1u);
  EXPECT_EQ(std::get<Goodbye>(roundTrip(Message{Goodbye{static_cast<GoodbyeReason>(9)}})).reason,
            GoodbyeReason::Error);
  EXPECT_EQ(std::get<ErrorMessage>(roundTrip(Message{ErrorMessage{1, static_cast<WireError>(0), "x"}})).code,
            WireError::BadRequest);
}

TEST(Codec, DecodeErrorNamesAreDistinct) {
  std::set<std::string_view> names;
  for (std::size_t i = 0; i < kDecodeErrorCount; ++i) names.insert(toString(static_cast<DecodeError>(i)));
  EXPECT_EQ(names.size(), kDecodeErrorCount);
  EXPECT_EQ(toString(DecodeError::BadCrc), "bad crc");
}

}  // namespace
}  // namespace imucap::protocol
