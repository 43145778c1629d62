#pragma once
// The two implementations behind protocol::crc32c(), exposed so that tests and benchmarks can compare them.
// Not part of the stable interface: use imucap::protocol::crc32c().

#include <cstdint>
#include <span>

namespace imucap::protocol::detail {

/// Portable CRC-32C, slice-by-8 over tables computed at compile time. Works on any CPU and byte order.
std::uint32_t crc32cSoftware(std::span<const std::uint8_t> bytes) noexcept;

/// True when this CPU has the SSE4.2 crc32 instruction (always false on other architectures).
bool crc32cHardwareAvailable() noexcept;

/// CRC-32C with the SSE4.2 crc32 instruction. Precondition: crc32cHardwareAvailable(); where it is false this
/// falls back to crc32cSoftware(), so calling it is never undefined.
std::uint32_t crc32cHardware(std::span<const std::uint8_t> bytes) noexcept;

}  // namespace imucap::protocol::detail
