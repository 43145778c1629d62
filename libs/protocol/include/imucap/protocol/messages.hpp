#pragma once
// The suit's wire format, version 1. docs/protocol.md is the prose description; this header and the codec in
// src/ are the authority. Every message, on UDP and on the TCP control connection alike, is
//
//   header (12 bytes) | payload (payload_length bytes) | CRC-32C of header and payload (4 bytes)
//
// with the header  u32 magic "IMUC" | u8 version | u8 type | u16 flags (0) | u32 payload_length, all little-endian.

#include <array>
#include <cstddef>
#include <cstdint>
#include <string>
#include <variant>
#include <vector>

namespace imucap::protocol {

inline constexpr std::uint32_t kMagic = 0x43554D49u;  ///< the bytes 'I' 'M' 'U' 'C' read as little-endian u32
inline constexpr std::uint8_t kVersion = 1;
inline constexpr std::size_t kHeaderSize = 12;
inline constexpr std::size_t kCrcSize = 4;
/// Hardware channels on the suit's embedded unit (0..46).
inline constexpr std::size_t kChannelCount = 47;
/// The largest UDP datagram either side sends (fits an Ethernet MTU without IP fragmentation).
inline constexpr std::size_t kMaxDatagramSize = 1472;
/// The largest control message accepted on the TCP connection; a longer length field breaks the connection.
inline constexpr std::size_t kMaxControlMessageSize = 16384;
/// The UDP port suits broadcast their announce to, unless configured otherwise.
inline constexpr std::uint16_t kDefaultDiscoveryPort = 47800;
/// Limits on variable-length fields.
inline constexpr std::size_t kMaxNameLength = 32;
inline constexpr std::size_t kMaxRates = 8;
inline constexpr std::size_t kMaxCalibrationBlob = 1024;
inline constexpr std::size_t kMaxErrorText = 256;
/// Size of one node record in a data frame.
inline constexpr std::size_t kNodeRecordSize = 20;
/// Fixed part of a data frame's payload, before the node records.
inline constexpr std::size_t kDataFrameFixedSize = 32;
/// A bit mask with one bit per hardware channel.
inline constexpr std::uint64_t kAllChannelsMask = (std::uint64_t{1} << kChannelCount) - 1;

enum class MessageType : std::uint8_t {
  // discovery (UDP)
  Announce = 0x01,
  Claim = 0x02,
  // control connection (TCP)
  Hello = 0x10,
  Status = 0x11,
  StartStream = 0x12,
  StopStream = 0x13,
  SetSampleRate = 0x14,
  ReadCalibration = 0x15,
  CalibrationData = 0x16,
  WriteCalibration = 0x17,
  Ack = 0x18,
  Error = 0x19,
  Ping = 0x1A,
  Pong = 0x1B,
  Goodbye = 0x1C,
  // data (UDP)
  DataFrame = 0x40,
};

struct FirmwareVersion {
  std::uint8_t major = 0;
  std::uint8_t minor = 0;
  std::uint8_t patch = 0;
  friend bool operator==(const FirmwareVersion&, const FirmwareVersion&) = default;
};

enum class DeviceState : std::uint8_t {
  Idle = 0,       ///< announcing, free to be claimed
  Claimed = 1,    ///< a host holds the session; not streaming
  Streaming = 2,  ///< a host holds the session and data frames flow
};

/// Suit -> broadcast, once a second, from the suit's device UDP port. The host claims by answering to the
/// datagram's source address and port.
struct Announce {
  std::uint64_t device_id = 0;
  std::string name;  ///< UTF-8, at most kMaxNameLength bytes
  FirmwareVersion firmware;
  std::uint8_t channel_count = kChannelCount;
  std::uint64_t fitted_mask = kAllChannelsMask;  ///< bit c set: a sensor is fitted on channel c
  std::vector<std::uint16_t> sample_rates_hz;    ///< supported rates, 1..kMaxRates entries
  DeviceState state = DeviceState::Idle;
  friend bool operator==(const Announce&, const Announce&) = default;
};

/// Host -> suit (unicast to the announce's source). The suit, when Idle and the id matches, connects to
/// control_port over TCP at the claim's source address and sends data frames to data_port there.
struct Claim {
  std::uint64_t device_id = 0;
  std::uint32_t session_id = 0;  ///< random, never 0
  std::uint16_t control_port = 0;
  std::uint16_t data_port = 0;
  friend bool operator==(const Claim&, const Claim&) = default;
};

/// Full-scale ranges of the ICM-20948 as configured by the suit.
struct SensorRanges {
  std::uint8_t acc_fsr_g = 16;      ///< 2, 4, 8 or 16
  std::uint16_t gyr_fsr_dps = 2000;  ///< 250, 500, 1000 or 2000
  friend bool operator==(const SensorRanges&, const SensorRanges&) = default;
};

/// Suit -> host, first message on the control connection.
struct Hello {
  std::uint64_t device_id = 0;
  std::uint32_t session_id = 0;  ///< echoes the claim
  std::string name;
  FirmwareVersion firmware;
  std::uint8_t channel_count = kChannelCount;
  std::uint64_t fitted_mask = kAllChannelsMask;
  std::uint16_t sample_rate_hz = 200;  ///< current rate of accelerometer and gyroscope
  std::uint8_t mag_rate_hz = 100;      ///< magnetometer rate (AK09916: 10, 20, 50 or 100)
  SensorRanges ranges;
  std::vector<std::uint16_t> sample_rates_hz;  ///< supported rates
  friend bool operator==(const Hello&, const Hello&) = default;
};

enum class NodeHealth : std::uint8_t {
  Ok = 0,
  NotFitted = 1,      ///< no sensor on this channel
  NotResponding = 2,  ///< fitted, but the bus read failed
  Saturated = 3,      ///< a reading sat at the full-scale limit
  Fault = 4,          ///< self-test or configuration failed
};

/// Suit -> host, once a second and after every state change.
struct Status {
  std::uint64_t device_time_us = 0;
  DeviceState state = DeviceState::Idle;
  std::uint16_t sample_rate_hz = 0;
  std::uint8_t battery_percent = 0;   ///< 0..100
  std::uint16_t battery_mv = 0;
  std::uint8_t charging = 0;          ///< 1 when on external power
  std::int16_t board_temp_cdeg = 0;   ///< embedded unit temperature, 0.01 degC
  std::int8_t wifi_rssi_dbm = 0;
  std::uint32_t uptime_s = 0;
  std::uint32_t frames_sent = 0;      ///< data frames sent in this session
  std::array<NodeHealth, kChannelCount> node_health{};
  friend bool operator==(const Status&, const Status&) = default;
};

/// Host -> suit requests carry a request id that the reply (Ack, Error, CalibrationData) echoes.
struct StartStream {
  std::uint32_t request_id = 0;
  friend bool operator==(const StartStream&, const StartStream&) = default;
};
struct StopStream {
  std::uint32_t request_id = 0;
  friend bool operator==(const StopStream&, const StopStream&) = default;
};
struct SetSampleRate {
  std::uint32_t request_id = 0;
  std::uint16_t rate_hz = 0;  ///< one of Hello::sample_rates_hz
  friend bool operator==(const SetSampleRate&, const SetSampleRate&) = default;
};
struct ReadCalibration {
  std::uint32_t request_id = 0;
  std::uint8_t channel = 0;  ///< 0..46
  friend bool operator==(const ReadCalibration&, const ReadCalibration&) = default;
};
/// Suit -> host, the answer to ReadCalibration. An empty blob means nothing is stored for the channel.
/// The blob is opaque to the wire: libs/fusion defines (and versions) its content.
struct CalibrationData {
  std::uint32_t request_id = 0;
  std::uint8_t channel = 0;
  std::vector<std::uint8_t> blob;  ///< at most kMaxCalibrationBlob bytes
  friend bool operator==(const CalibrationData&, const CalibrationData&) = default;
};
/// Host -> suit: store blob for the channel in the suit's flash; answered by Ack once stored, or Error.
struct WriteCalibration {
  std::uint32_t request_id = 0;
  std::uint8_t channel = 0;
  std::vector<std::uint8_t> blob;
  friend bool operator==(const WriteCalibration&, const WriteCalibration&) = default;
};
struct Ack {
  std::uint32_t request_id = 0;
  friend bool operator==(const Ack&, const Ack&) = default;
};

enum class WireError : std::uint16_t {
  BadRequest = 1,
  UnsupportedRate = 2,
  BadChannel = 3,
  StorageFailed = 4,
  WrongSession = 5,
  Busy = 6,
};

struct ErrorMessage {
  std::uint32_t request_id = 0;  ///< 0 when not the answer to a request
  WireError code = WireError::BadRequest;
  std::string text;  ///< at most kMaxErrorText bytes
  friend bool operator==(const ErrorMessage&, const ErrorMessage&) = default;
};

/// Keep-alive, either direction; the peer answers with Pong echoing nonce and sender_time_us.
struct Ping {
  std::uint32_t nonce = 0;
  std::uint64_t sender_time_us = 0;
  friend bool operator==(const Ping&, const Ping&) = default;
};
struct Pong {
  std::uint32_t nonce = 0;
  std::uint64_t echo_time_us = 0;       ///< the Ping's sender_time_us
  std::uint64_t responder_time_us = 0;  ///< the responder's clock when it answered
  friend bool operator==(const Pong&, const Pong&) = default;
};

enum class GoodbyeReason : std::uint8_t { Shutdown = 0, Released = 1, Timeout = 2, Error = 3 };
/// Either side, before it closes the control connection on purpose.
struct Goodbye {
  GoodbyeReason reason = GoodbyeReason::Shutdown;
  friend bool operator==(const Goodbye&, const Goodbye&) = default;
};

/// One channel's raw sample, in the chips' own units and axes (see protocol/units.hpp).
struct NodeSample {
  std::array<std::int16_t, 3> acc{};  ///< ICM-20948 accelerometer, LSB
  std::array<std::int16_t, 3> gyr{};  ///< ICM-20948 gyroscope, LSB
  std::array<std::int16_t, 3> mag{};  ///< AK09916 magnetometer, LSB, in the AK09916's axes
  std::int16_t temperature = 0;       ///< ICM-20948 TEMP_OUT, LSB
  friend bool operator==(const NodeSample&, const NodeSample&) = default;
};

/// Suit -> host over UDP. Only channels in presence_mask carry a record on the wire (ascending channel order);
/// entries of absent channels decode as zero.
struct DataFrame {
  std::uint32_t session_id = 0;
  std::uint32_t sequence = 0;        ///< +1 per frame within a session, starting at 0, wraps at 2^32
  std::uint64_t device_time_us = 0;  ///< the suit's clock at the sampling instant
  std::uint64_t presence_mask = 0;   ///< bit c: channel c was sampled (only bits 0..46 may be set)
  std::uint64_t mag_new_mask = 0;    ///< bit c: channel c's magnetometer value is a new sample (subset of presence)
  std::array<NodeSample, kChannelCount> nodes{};
  friend bool operator==(const DataFrame&, const DataFrame&) = default;
};

using Message = std::variant<Announce, Claim, Hello, Status, StartStream, StopStream, SetSampleRate, ReadCalibration,
                             CalibrationData, WriteCalibration, Ack, ErrorMessage, Ping, Pong, Goodbye, DataFrame>;

MessageType typeOf(const Message& message) noexcept;

}  // namespace imucap::protocol
