#pragma once
// "host:port" text, as in SuitParams::announce_targets.

#include "imucap/core/result.hpp"

#include <charconv>
#include <cstdint>
#include <string>
#include <string_view>

namespace imucap::sim {

struct HostPort {
  std::string host;
  std::uint16_t port = 0;
};

/// Splits "host:port" at the last colon; the host must be non-empty and the port a number in 1..65535.
inline Result<HostPort> parseHostPort(std::string_view text) {
  const auto colon = text.rfind(':');
  if (colon == std::string_view::npos || colon == 0 || colon + 1 == text.size()) {
    return makeError(ErrorCode::InvalidArgument, "\"" + std::string(text) + "\" is not host:port");
  }
  const std::string_view port_text = text.substr(colon + 1);
  unsigned value = 0;
  const auto [end, ec] = std::from_chars(port_text.data(), port_text.data() + port_text.size(), value);
  if (ec != std::errc{} || end != port_text.data() + port_text.size() || value == 0 || value > 65535) {
    return makeError(ErrorCode::InvalidArgument,
                     "\"" + std::string(text) + "\": the port must be a number in 1..65535");
  }
  return HostPort{std::string(text.substr(0, colon)), static_cast<std::uint16_t>(value)};
}

}  // namespace imucap::sim
