#pragma once
// Small helpers around Asio addresses.

#include "imucap/core/result.hpp"

#include "link_asio.hpp"

#include <string>

namespace imucap::link {

/// "ip:port".
template <typename Endpoint>
std::string formatEndpoint(const Endpoint& endpoint) {
  return endpoint.address().to_string() + ":" + std::to_string(endpoint.port());
}

/// A numeric IPv4 or IPv6 address, or InvalidArgument.
inline Result<asio::ip::address> parseAddress(const std::string& text) {
  asio::error_code ec;
  const asio::ip::address address = asio::ip::make_address(text, ec);
  if (ec) return makeError(ErrorCode::InvalidArgument, "bind address '" + text + "' is not a numeric IP address");
  return address;
}

}  // namespace imucap::link
