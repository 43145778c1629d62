#pragma once
// Pieces shared by the encoder, the decoders and the stream framer. Internal to libs/protocol.

#include "imucap/protocol/codec.hpp"
#include "imucap/protocol/messages.hpp"

#include <cstddef>
#include <cstdint>
#include <type_traits>

namespace imucap::protocol::internal {

/// The wire type of each alternative of Message.
template <typename T>
constexpr MessageType messageTypeFor() noexcept {
  if constexpr (std::is_same_v<T, Announce>) return MessageType::Announce;
  else if constexpr (std::is_same_v<T, Claim>) return MessageType::Claim;
  else if constexpr (std::is_same_v<T, Hello>) return MessageType::Hello;
  else if constexpr (std::is_same_v<T, Status>) return MessageType::Status;
  else if constexpr (std::is_same_v<T, StartStream>) return MessageType::StartStream;
  else if constexpr (std::is_same_v<T, StopStream>) return MessageType::StopStream;
  else if constexpr (std::is_same_v<T, SetSampleRate>) return MessageType::SetSampleRate;
  else if constexpr (std::is_same_v<T, ReadCalibration>) return MessageType::ReadCalibration;
  else if constexpr (std::is_same_v<T, CalibrationData>) return MessageType::CalibrationData;
  else if constexpr (std::is_same_v<T, WriteCalibration>) return MessageType::WriteCalibration;
  else if constexpr (std::is_same_v<T, Ack>) return MessageType::Ack;
  else if constexpr (std::is_same_v<T, ErrorMessage>) return MessageType::Error;
  else if constexpr (std::is_same_v<T, Ping>) return MessageType::Ping;
  else if constexpr (std::is_same_v<T, Pong>) return MessageType::Pong;
  else if constexpr (std::is_same_v<T, Goodbye>) return MessageType::Goodbye;
  else {
    static_assert(std::is_same_v<T, DataFrame>, "every Message alternative needs a wire type");
    return MessageType::DataFrame;
  }
}

constexpr bool isKnownType(std::uint8_t type) noexcept {
  return (type >= 0x01 && type <= 0x02) || (type >= 0x10 && type <= 0x1C) || type == 0x40;
}

/// The magic as it appears on the wire, byte by byte.
inline constexpr std::uint8_t kMagicBytes[4] = {'I', 'M', 'U', 'C'};
static_assert(kMagic == (std::uint32_t{'I'} | std::uint32_t{'M'} << 8 | std::uint32_t{'U'} << 16 |
                         std::uint32_t{'C'} << 24));

/// Offsets inside the 12-byte header.
inline constexpr std::size_t kVersionOffset = 4;
inline constexpr std::size_t kTypeOffset = 5;
inline constexpr std::size_t kFlagsOffset = 6;
inline constexpr std::size_t kLengthOffset = 8;

/// Bytes on the wire for a payload of `payload_length` bytes.
constexpr std::size_t messageSize(std::size_t payload_length) noexcept {
  return kHeaderSize + payload_length + kCrcSize;
}

/// Writes the 12-byte header (flags 0) at `p`.
void writeHeader(std::uint8_t* p, MessageType type, std::uint32_t payload_length) noexcept;
/// Computes the CRC of the first `size - kCrcSize` bytes of a message and stores it in the last four.
void sealMessage(std::uint8_t* p, std::size_t size) noexcept;

/// Header, length and CRC checks of one whole message (in the documented order). On None, `header` is filled and
/// `payload` views the payload bytes inside `bytes`.
DecodeError checkFrame(std::span<const std::uint8_t> bytes, Header& header,
                       std::span<const std::uint8_t>& payload) noexcept;

}  // namespace imucap::protocol::internal
