#pragma once
// The suit's calibration flash: one opaque blob per hardware channel, kept in a file so that it survives restarts.
//
// File format, version 1 (JSON, UTF-8):
//   {
//     "format": "imucap-sim-flash",
//     "version": 1,
//     "channels": [ {"channel": 3, "blob": "0a1bff"}, ... ],   // ascending channel, lower-case hex, never empty
//     "crc32c": "0x1234abcd"
//   }
// "crc32c" is the CRC-32C of the entries' canonical binary form: for each entry in ascending channel order,
// u8 channel | u16 little-endian blob length | blob bytes (the empty store has the CRC of no bytes, 0x00000000).
// The file is Corrupt when it does not parse, has another format or version, a channel >= 47, a channel twice,
// a blob that is not hex, empty or longer than 1024 bytes, or a CRC that does not match. A corrupt file is
// reported, never wiped.
//
// Writes are durable: the whole new content goes to "<file>.tmp" in the same directory, is fsync'ed, renamed over
// the file, and the directory is fsync'ed. A failed write leaves the file and the in-memory copy as they were.

#include "imucap/core/result.hpp"
#include "imucap/protocol/messages.hpp"

#include <array>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

namespace imucap::sim {

using CalibrationBlobs = std::array<std::vector<std::uint8_t>, protocol::kChannelCount>;

/// The file's text for these blobs.
std::string serialiseFlash(const CalibrationBlobs& blobs);
/// Parses a file's text; Corrupt with the reason when it is not a valid version 1 flash file.
Result<CalibrationBlobs> parseFlash(const std::string& text);

class FlashStore {
 public:
  /// Reads `file` when it exists (a missing file is an empty store, created on the first write). An empty path
  /// keeps the store in memory only.
  static Result<FlashStore> open(const std::filesystem::path& file);

  /// The blob stored for `channel` (< 47); empty when nothing is stored.
  const std::vector<std::uint8_t>& read(std::uint8_t channel) const { return blobs_[channel]; }
  /// Stores `blob` for `channel` (< 47; an empty blob erases it) and returns once it is durably written.
  Status write(std::uint8_t channel, const std::vector<std::uint8_t>& blob);

  const std::filesystem::path& file() const { return file_; }

 private:
  FlashStore() = default;
  std::filesystem::path file_;
  CalibrationBlobs blobs_{};
};

}  // namespace imucap::sim
