#pragma once
// Messages with non-trivial field values for every type, and helpers that craft raw bytes. Shared by the tests and
// the fuzz seed corpus generator.

#include "imucap/protocol/codec.hpp"
#include "imucap/protocol/messages.hpp"

#include <cstdint>
#include <span>
#include <vector>

namespace imucap::protocol::testing {

/// A data frame with distinct values in every field; channels not in `presence` are zero.
inline DataFrame sampleDataFrame(std::uint64_t presence = kAllChannelsMask) {
  DataFrame f;
  f.session_id = 0xC0FFEE01u;
  f.sequence = 0xFFFFFFF0u;
  f.device_time_us = 0x0123456789ABCDEFull;
  f.presence_mask = presence;
  f.mag_new_mask = presence & 0x5555555555555555ull;
  for (std::size_t c = 0; c < kChannelCount; ++c) {
    if ((presence >> c & 1u) == 0) continue;
    const auto base = static_cast<int>(c) * 97;
    NodeSample& s = f.nodes[c];
    for (std::size_t k = 0; k < 3; ++k) {
      const auto kk = static_cast<int>(k);
      s.acc[k] = static_cast<std::int16_t>(base + kk - 2048);
      s.gyr[k] = static_cast<std::int16_t>(-base * 3 - kk * 1000 - 7);
      s.mag[k] = static_cast<std::int16_t>(base * 5 + kk * 11 - 30000);
    }
    s.temperature = static_cast<std::int16_t>(c % 2 == 0 ? -32768 + base : 32767 - base);
  }
  return f;
}

/// One message of every type (in Message's alternative order), every field away from its default.
inline std::vector<Message> sampleMessages() {
  std::vector<Message> all;
  Announce a;
  a.device_id = 0x8877665544332211ull;
  a.name = "suit-\xC3\xA9t\xC3\xA9-42";  // UTF-8 with two-byte characters
  a.firmware = {2, 7, 13};
  a.channel_count = 47;
  a.fitted_mask = kAllChannelsMask & ~(std::uint64_t{1} << 17);
  a.sample_rates_hz = {100, 200, 400, 1000};
  a.state = DeviceState::Claimed;
  all.emplace_back(a);

  all.emplace_back(Claim{0x0102030405060708ull, 0xDEADBEEFu, 50123, 50124});

  Hello h;
  h.device_id = 0x8877665544332211ull;
  h.session_id = 0xDEADBEEFu;
  h.name = "left glove rig";
  h.firmware = {1, 0, 255};
  h.channel_count = 32;
  h.fitted_mask = 0xFFFFFFFFull;
  h.sample_rate_hz = 400;
  h.mag_rate_hz = 50;
  h.ranges = {8, 1000};
  h.sample_rates_hz = {60, 120, 200, 400, 500, 800, 1000, 1125};
  all.emplace_back(h);

  Status s;
  s.device_time_us = 987654321012ull;
  s.state = DeviceState::Streaming;
  s.sample_rate_hz = 400;
  s.battery_percent = 87;
  s.battery_mv = 3987;
  s.charging = 1;
  s.board_temp_cdeg = -1234;
  s.wifi_rssi_dbm = -67;
  s.uptime_s = 86400 * 3 + 5;
  s.frames_sent = 123456789u;
  for (std::size_t c = 0; c < kChannelCount; ++c) s.node_health[c] = static_cast<NodeHealth>(c % 5);
  all.emplace_back(s);

  all.emplace_back(StartStream{0x11111111u});
  all.emplace_back(StopStream{0x22222222u});
  all.emplace_back(SetSampleRate{0x33333333u, 1000});
  all.emplace_back(ReadCalibration{0x44444444u, 46});

  CalibrationData cd;
  cd.request_id = 0x55555555u;
  cd.channel = 12;
  for (int i = 0; i < 300; ++i) cd.blob.push_back(static_cast<std::uint8_t>(i * 7 + 3));
  all.emplace_back(cd);

  WriteCalibration wc;
  wc.request_id = 0x66666666u;
  wc.channel = 3;
  wc.blob.assign(kMaxCalibrationBlob, 0xA5);
  wc.blob.front() = 0x00;
  wc.blob.back() = 0xFF;
  all.emplace_back(wc);

  all.emplace_back(Ack{0x77777777u});
  all.emplace_back(ErrorMessage{0x88888888u, WireError::StorageFailed, "flash write failed at sector 12"});
  all.emplace_back(Ping{0x99999999u, 0x1122334455667788ull});
  all.emplace_back(Pong{0xAAAAAAAAu, 0x1122334455667788ull, 0x8877665544332211ull});
  all.emplace_back(Goodbye{GoodbyeReason::Timeout});
  all.emplace_back(sampleDataFrame(kAllChannelsMask & 0x00F0F0F0F0F0F0F1ull));
  return all;
}

/// A message with any type byte and payload, and a correct CRC (magic and version may be overridden).
inline std::vector<std::uint8_t> rawMessage(std::uint8_t type, std::span<const std::uint8_t> payload,
                                            std::uint8_t version = kVersion, std::uint32_t magic = kMagic) {
  std::vector<std::uint8_t> out;
  const auto put32 = [&out](std::uint32_t v) {
    for (int i = 0; i < 4; ++i) out.push_back(static_cast<std::uint8_t>(v >> (8 * i)));
  };
  put32(magic);
  out.push_back(version);
  out.push_back(type);
  out.push_back(0);
  out.push_back(0);
  put32(static_cast<std::uint32_t>(payload.size()));
  out.insert(out.end(), payload.begin(), payload.end());
  put32(crc32c(out));
  return out;
}

/// Recomputes the CRC of a message in place (for crafting inputs that must get past the CRC check).
inline void reseal(std::vector<std::uint8_t>& bytes) {
  if (bytes.size() < kCrcSize) return;
  const std::size_t covered = bytes.size() - kCrcSize;
  const std::uint32_t crc = crc32c(std::span<const std::uint8_t>(bytes.data(), covered));
  for (std::size_t i = 0; i < 4; ++i) bytes[covered + i] = static_cast<std::uint8_t>(crc >> (8 * i));
}

/// The payload bytes of an encoded message.
inline std::vector<std::uint8_t> payloadOf(const std::vector<std::uint8_t>& bytes) {
  return {bytes.begin() + static_cast<std::ptrdiff_t>(kHeaderSize),
          bytes.end() - static_cast<std::ptrdiff_t>(kCrcSize)};
}

}  // namespace imucap::protocol::testing
