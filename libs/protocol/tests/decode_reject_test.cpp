// Every rejection reason from a crafted input, the order of the checks, and robustness against truncated,
// bit-flipped and random input.

#include "imucap/protocol/codec.hpp"
#include "test_messages.hpp"

#include <gtest/gtest.h>

#include <random>
#include <vector>

namespace imucap::protocol {
namespace {

using testing::payloadOf;
using testing::rawMessage;
using testing::reseal;
using testing::sampleDataFrame;
using testing::sampleMessages;

constexpr auto kPing = static_cast<std::uint8_t>(MessageType::Ping);

DecodeError decodeBytes(const std::vector<std::uint8_t>& bytes) {
  Message m;
  return decode(bytes, m);
}

/// A sample message's encoding with `edit` applied to its payload, resealed so the CRC check passes.
template <typename Edit>
std::vector<std::uint8_t> editedPayload(const Message& m, Edit edit) {
  std::vector<std::uint8_t> payload = payloadOf(encode(m));
  edit(payload);
  return rawMessage(static_cast<std::uint8_t>(typeOf(m)), payload);
}

void setLe64(std::vector<std::uint8_t>& p, std::size_t at, std::uint64_t v) {
  for (std::size_t i = 0; i < 8; ++i) p[at + i] = static_cast<std::uint8_t>(v >> (8 * i));
}

// ---- one crafted input per reason ----

TEST(DecodeReject, TooShort) {
  EXPECT_EQ(decodeBytes({}), DecodeError::TooShort);
  std::vector<std::uint8_t> ping = encode(Message{Ping{1, 2}});
  EXPECT_EQ(decodeBytes({ping.begin(), ping.begin() + 15}), DecodeError::TooShort) << "below header + CRC";
  ping.pop_back();
  EXPECT_EQ(decodeBytes(ping), DecodeError::TooShort) << "shorter than the length claims";
}

TEST(DecodeReject, TooLong) {
  std::vector<std::uint8_t> ping = encode(Message{Ping{1, 2}});
  ping.push_back(0);
  EXPECT_EQ(decodeBytes(ping), DecodeError::TooLong) << "longer than the length claims";
  std::vector<std::uint8_t> huge = encode(Message{Ping{1, 2}});
  huge[8] = 0xFF;
  huge[9] = 0xFF;
  huge[10] = 0xFF;
  huge[11] = 0xFF;
  EXPECT_EQ(decodeBytes(huge), DecodeError::TooLong) << "a length above the limit";
}

TEST(DecodeReject, BadMagic) {
  EXPECT_EQ(decodeBytes(rawMessage(kPing, std::vector<std::uint8_t>(12), kVersion, 0x43554D4Au)),
            DecodeError::BadMagic);
}

TEST(DecodeReject, BadVersion) {
  EXPECT_EQ(decodeBytes(rawMessage(kPing, std::vector<std::uint8_t>(12), 2)), DecodeError::BadVersion);
  EXPECT_EQ(decodeBytes(rawMessage(kPing, std::vector<std::uint8_t>(12), 0)), DecodeError::BadVersion);
}

TEST(DecodeReject, UnknownType) {
  for (const std::uint8_t type : std::initializer_list<std::uint8_t>{0x00, 0x03, 0x0F, 0x1D, 0x3F, 0x41, 0xFF}) {
    EXPECT_EQ(decodeBytes(rawMessage(type, std::vector<std::uint8_t>(4))), DecodeError::UnknownType) << int{type};
  }
}

TEST(DecodeReject, BadCrc) {
  std::vector<std::uint8_t> ping = encode(Message{Ping{1, 2}});
  ping.back() ^= 0x80;
  EXPECT_EQ(decodeBytes(ping), DecodeError::BadCrc);
}

TEST(DecodeReject, BadLengthForEveryType) {
  for (const Message& m : sampleMessages()) {
    SCOPED_TRACE(static_cast<int>(typeOf(m)));
    std::vector<std::uint8_t> payload = payloadOf(encode(m));
    payload.push_back(0);
    EXPECT_EQ(decodeBytes(rawMessage(static_cast<std::uint8_t>(typeOf(m)), payload)), DecodeError::BadLength)
        << "one byte too many";
    payload.resize(payload.size() - 2);
    EXPECT_EQ(decodeBytes(rawMessage(static_cast<std::uint8_t>(typeOf(m)), payload)), DecodeError::BadLength)
        << "one byte too few";
  }
}

TEST(DecodeReject, BadLengthForDataFrameRecordCount) {
  const Message frame{sampleDataFrame(0b111)};
  std::vector<std::uint8_t> payload = payloadOf(encode(frame));
  payload.resize(payload.size() - kNodeRecordSize);  // two records for three channels
  EXPECT_EQ(decodeBytes(rawMessage(0x40, payload)), DecodeError::BadLength);
  payload.resize(kDataFrameFixedSize - 1);
  EXPECT_EQ(decodeBytes(rawMessage(0x40, payload)), DecodeError::BadLength);
  DataFrame out;
  EXPECT_EQ(decodeDataFrame(rawMessage(0x40, payload), out), DecodeError::BadLength);
}

TEST(DecodeReject, BadLengthWhenAVariableFieldRunsPastTheEnd) {
  // A blob length of 10 with 3 bytes present.
  const std::vector<std::uint8_t> payload = {1, 0, 0, 0, 5, 10, 0, 0xAA, 0xBB, 0xCC};
  EXPECT_EQ(decodeBytes(rawMessage(static_cast<std::uint8_t>(MessageType::CalibrationData), payload)),
            DecodeError::BadLength);
}

TEST(DecodeReject, WrongType) {
  DataFrame out;
  EXPECT_EQ(decodeDataFrame(encode(Message{Ping{1, 2}}), out), DecodeError::WrongType);
  EXPECT_EQ(decodeDataFrame(encode(Message{Status{}}), out), DecodeError::WrongType);
}

// ---- BadField, one case per rule ----

Message sampleOf(MessageType type) {
  for (const Message& m : sampleMessages()) {
    if (typeOf(m) == type) return m;
  }
  ADD_FAILURE() << "no sample of type " << static_cast<int>(type);
  return Message{};
}

TEST(DecodeRejectField, NamesRatesBlobsAndTextOverTheirLimits) {
  // Announce: u64 device_id, then the name's length byte at payload offset 8.
  EXPECT_EQ(decodeBytes(editedPayload(sampleOf(MessageType::Announce),
                                      [](auto& p) {
                                        p[8] = static_cast<std::uint8_t>(kMaxNameLength + 1);
                                        p.insert(p.end(), 40, 'a');
                                      })),
            DecodeError::BadField);

  Announce nine_rates;
  nine_rates.sample_rates_hz = {1};
  EXPECT_EQ(decodeBytes(editedPayload(Message{nine_rates},
                                      [](auto& p) {
                                        // name "" then firmware, count, mask: the rate count is at 8+1+3+1+8.
                                        p[21] = 9;
                                        p.insert(p.end() - 1, 16, 0);
                                      })),
            DecodeError::BadField);

  WriteCalibration w;
  const auto big_blob = [](auto& p) {
    p[5] = static_cast<std::uint8_t>((kMaxCalibrationBlob + 1) & 0xFF);
    p[6] = static_cast<std::uint8_t>((kMaxCalibrationBlob + 1) >> 8);
    p.insert(p.end(), kMaxCalibrationBlob + 1, 0);
  };
  EXPECT_EQ(decodeBytes(editedPayload(Message{w}, big_blob)), DecodeError::BadField);
  EXPECT_EQ(decodeBytes(editedPayload(Message{CalibrationData{}}, big_blob)), DecodeError::BadField);

  ErrorMessage e;
  EXPECT_EQ(decodeBytes(editedPayload(Message{e},
                                      [](auto& p) {
                                        p[6] = static_cast<std::uint8_t>((kMaxErrorText + 1) & 0xFF);
                                        p[7] = static_cast<std::uint8_t>((kMaxErrorText + 1) >> 8);
                                        p.insert(p.end(), kMaxErrorText + 1, 'x');
                                      })),
            DecodeError::BadField);
}

TEST(DecodeRejectField, ChannelCountAndFittedMask) {
  // Announce with an empty name: channel_count at payload offset 12, fitted_mask at 13.
  // Hello with an empty name: channel_count at 16, fitted_mask at 17.
  Announce a;
  Hello h;
  for (const auto& [msg, at] : {std::pair{Message{a}, std::size_t{12}}, std::pair{Message{h}, std::size_t{16}}}) {
    SCOPED_TRACE(static_cast<int>(typeOf(msg)));
    for (const std::uint8_t count : std::initializer_list<std::uint8_t>{0, 48, 255}) {
      EXPECT_EQ(decodeBytes(editedPayload(msg, [at = at, count](auto& p) { p[at] = count; })),
                DecodeError::BadField);
    }
    EXPECT_EQ(decodeBytes(editedPayload(msg, [at = at](auto& p) { p[at] = 1; })), DecodeError::None);
    for (const int bit : {47, 63}) {
      EXPECT_EQ(
          decodeBytes(editedPayload(msg, [at = at, bit](auto& p) { setLe64(p, at + 1, std::uint64_t{1} << bit); })),
          DecodeError::BadField);
    }
  }
}

TEST(DecodeRejectField, UnknownEnumValues) {
  // Announce state: last byte. Status state: offset 8; node health: the last 47 bytes.
  EXPECT_EQ(decodeBytes(editedPayload(Message{Announce{}}, [](auto& p) { p.back() = 3; })), DecodeError::BadField);
  EXPECT_EQ(decodeBytes(editedPayload(Message{Status{}}, [](auto& p) { p[8] = 3; })), DecodeError::BadField);
  EXPECT_EQ(decodeBytes(editedPayload(Message{Status{}}, [](auto& p) { p.back() = 5; })), DecodeError::BadField);
  EXPECT_EQ(decodeBytes(editedPayload(Message{Goodbye{}}, [](auto& p) { p[0] = 4; })), DecodeError::BadField);
  for (const std::uint8_t code : std::initializer_list<std::uint8_t>{0, 7, 255}) {
    EXPECT_EQ(decodeBytes(editedPayload(Message{ErrorMessage{}}, [code](auto& p) { p[4] = code; })),
              DecodeError::BadField)
        << int{code};
  }
  // The largest valid value of each enum is accepted.
  EXPECT_EQ(decodeBytes(editedPayload(Message{Goodbye{}}, [](auto& p) { p[0] = 3; })), DecodeError::None);
  EXPECT_EQ(decodeBytes(editedPayload(Message{ErrorMessage{}}, [](auto& p) { p[4] = 6; })), DecodeError::None);
  EXPECT_EQ(decodeBytes(editedPayload(Message{Status{}}, [](auto& p) { p.back() = 4; })), DecodeError::None);
}

TEST(DecodeRejectField, ChargingMustBeZeroOrOne) {
  // Status: u64 time, u8 state, u16 rate, u8 percent, u16 mv, then charging at offset 14.
  EXPECT_EQ(decodeBytes(editedPayload(Message{Status{}}, [](auto& p) { p[14] = 2; })), DecodeError::BadField);
  EXPECT_EQ(decodeBytes(editedPayload(Message{Status{}}, [](auto& p) { p[14] = 1; })), DecodeError::None);
}

TEST(DecodeRejectField, ClaimSessionZero) {
  EXPECT_EQ(decodeBytes(editedPayload(Message{Claim{1, 5, 2, 3}}, [](auto& p) { p[8] = 0; })),
            DecodeError::BadField);
}

TEST(DecodeRejectField, DataFrameMasks) {
  const Message frame{sampleDataFrame(0b1)};
  DataFrame out;
  // presence bit 47 (the record count then still fits one channel; the mask is checked first)
  auto bytes = editedPayload(frame, [](auto& p) { setLe64(p, 16, (std::uint64_t{1} << 47)); });
  EXPECT_EQ(decodeBytes(bytes), DecodeError::BadField);
  EXPECT_EQ(decodeDataFrame(bytes, out), DecodeError::BadField);
  // mag_new_mask not a subset of presence_mask
  bytes = editedPayload(frame, [](auto& p) { setLe64(p, 24, 0b11); });
  EXPECT_EQ(decodeBytes(bytes), DecodeError::BadField);
  EXPECT_EQ(decodeDataFrame(bytes, out), DecodeError::BadField);
}

// ---- the order of the checks ----

TEST(DecodeOrder, EarlierChecksWin) {
  // Short beats everything: 15 bytes of garbage.
  EXPECT_EQ(decodeBytes(std::vector<std::uint8_t>(15, 0xFF)), DecodeError::TooShort);
  // Magic before version.
  EXPECT_EQ(decodeBytes(rawMessage(kPing, std::vector<std::uint8_t>(12), 9, 0)), DecodeError::BadMagic);
  // Version before type.
  EXPECT_EQ(decodeBytes(rawMessage(0xEE, std::vector<std::uint8_t>(12), 9)), DecodeError::BadVersion);
  // Type before length and CRC.
  auto unknown = rawMessage(0xEE, std::vector<std::uint8_t>(12));
  unknown.push_back(0);
  EXPECT_EQ(decodeBytes(unknown), DecodeError::UnknownType);
  // Length before CRC.
  auto longer = encode(Message{Ping{1, 2}});
  longer.push_back(0);
  longer[12] ^= 1;
  EXPECT_EQ(decodeBytes(longer), DecodeError::TooLong);
  // CRC before payload structure: a Claim with session 0 and a broken CRC.
  auto claim = editedPayload(Message{Claim{1, 5, 2, 3}}, [](auto& p) { p[8] = 0; });
  claim.back() ^= 1;
  EXPECT_EQ(decodeBytes(claim), DecodeError::BadCrc);
}

TEST(DecodeHeader, ChecksOnlyTheHeader) {
  const auto bytes = encode(Message{sampleDataFrame()});
  Header h;
  EXPECT_EQ(decodeHeader({bytes.data(), kHeaderSize - 1}, h), DecodeError::TooShort);
  ASSERT_EQ(decodeHeader({bytes.data(), kHeaderSize}, h), DecodeError::None);
  EXPECT_EQ(h.type, MessageType::DataFrame);
  EXPECT_EQ(h.payload_length, bytes.size() - kHeaderSize - kCrcSize);
  EXPECT_EQ(decodeHeader(bytes, h, h.payload_length - 1), DecodeError::TooLong);
  EXPECT_EQ(decodeHeader(bytes, h, h.payload_length), DecodeError::None);
}

TEST(DecodeHeader, FlagsAreReportedAndOtherwiseIgnored) {
  auto bytes = encode(Message{Ack{9}});
  bytes[6] = 0x34;
  bytes[7] = 0x12;
  reseal(bytes);
  Header h;
  ASSERT_EQ(decodeHeader(bytes, h), DecodeError::None);
  EXPECT_EQ(h.flags, 0x1234);
  Message m;
  ASSERT_EQ(decode(bytes, m), DecodeError::None);
  EXPECT_EQ(std::get<Ack>(m).request_id, 9u);
}

// ---- robustness ----

TEST(DecodeRobust, EveryTruncationIsRejected) {
  for (const Message& m : sampleMessages()) {
    const std::vector<std::uint8_t> bytes = encode(m);
    for (std::size_t len = 0; len < bytes.size(); ++len) {
      const std::span<const std::uint8_t> cut(bytes.data(), len);
      Message out;
      DataFrame frame;
      ASSERT_NE(decode(cut, out), DecodeError::None) << "type " << int{bytes[5]} << " length " << len;
      ASSERT_NE(decodeDataFrame(cut, frame), DecodeError::None) << "type " << int{bytes[5]} << " length " << len;
    }
  }
}

TEST(DecodeRobust, EverySingleBitFlipOfADataFrameIsRejected) {
  const std::vector<std::uint8_t> good = encode(Message{sampleDataFrame()});
  ASSERT_EQ(good.size(), 988u);
  std::vector<std::uint8_t> bytes = good;
  for (std::size_t bit = 0; bit < bytes.size() * 8; ++bit) {
    const std::size_t at = bit / 8;
    bytes[at] ^= static_cast<std::uint8_t>(1u << (bit % 8));
    DataFrame frame;
    Message m;
    const DecodeError fast = decodeDataFrame(bytes, frame);
    ASSERT_NE(fast, DecodeError::None) << "bit " << bit;
    ASSERT_EQ(decode(bytes, m), fast) << "bit " << bit;
    // Outside magic, version, type and length, only the CRC can notice.
    const bool framing_byte = at < 6 || (at >= 8 && at < 12);
    if (!framing_byte) {
      ASSERT_EQ(fast, DecodeError::BadCrc) << "bit " << bit;
    }
    bytes[at] ^= static_cast<std::uint8_t>(1u << (bit % 8));
  }
  ASSERT_EQ(bytes, good);
}

TEST(DecodeRobust, RandomBytesNeverDecode) {
  std::mt19937 rng(7u);
  std::uniform_int_distribution<int> byte(0, 255);
  std::uniform_int_distribution<std::size_t> length(0, 1100);
  for (int i = 0; i < 3000; ++i) {
    std::vector<std::uint8_t> bytes(length(rng));
    for (auto& b : bytes) b = static_cast<std::uint8_t>(byte(rng));
    if (i % 2 == 0 && bytes.size() >= 5) {  // half of them get past the magic and version checks
      bytes[0] = 'I';
      bytes[1] = 'M';
      bytes[2] = 'U';
      bytes[3] = 'C';
      bytes[4] = kVersion;
    }
    Message m;
    DataFrame f;
    ASSERT_NE(decode(bytes, m), DecodeError::None);
    ASSERT_NE(decodeDataFrame(bytes, f), DecodeError::None);
  }
}

// Random payloads under a valid header and CRC reach the payload checks. Anything accepted must be exactly what
// encode() writes for the decoded message: the encoding is canonical, so "accepted" means "valid".
TEST(DecodeRobust, RandomPayloadsAreAcceptedOnlyWhenValid) {
  std::mt19937 rng(11u);
  std::uniform_int_distribution<int> byte(0, 255);
  const std::vector<Message> samples = sampleMessages();
  std::size_t accepted = 0;
  for (int i = 0; i < 20000; ++i) {
    const Message& sample = samples[static_cast<std::size_t>(i) % samples.size()];
    std::vector<std::uint8_t> payload = payloadOf(encode(sample));
    // Mutate a few bytes, sometimes the length too.
    const int edits = 1 + byte(rng) % 4;
    for (int e = 0; e < edits && !payload.empty(); ++e) {
      payload[static_cast<std::size_t>(byte(rng) * 256 + byte(rng)) % payload.size()] =
          static_cast<std::uint8_t>(byte(rng));
    }
    if (byte(rng) < 32) payload.resize(static_cast<std::size_t>(byte(rng)) % (payload.size() + 8));
    const std::vector<std::uint8_t> bytes = rawMessage(static_cast<std::uint8_t>(typeOf(sample)), payload);
    Message m;
    if (decode(bytes, m) == DecodeError::None) {
      ++accepted;
      ASSERT_EQ(encode(m), bytes) << "iteration " << i;
    }
  }
  EXPECT_GT(accepted, 1000u) << "the mutations should often leave a valid message";
}

}  // namespace
}  // namespace imucap::protocol
