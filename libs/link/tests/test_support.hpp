#pragma once
// Shared bits of the link tests: waiting for a condition, link parameters for loopback, a frame builder.

#include "imucap/link/suit_link.hpp"
#include "imucap/protocol/codec.hpp"

#include <chrono>
#include <functional>
#include <thread>

namespace imucap::link::testing {

/// Polls `condition` every 10 ms until it holds or `within` has passed; returns its last value.
inline bool waitUntil(const std::function<bool()>& condition, std::chrono::milliseconds within) {
  const auto end = std::chrono::steady_clock::now() + within;
  while (!condition()) {
    if (std::chrono::steady_clock::now() >= end) return condition();
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return true;
}

/// Loopback, ephemeral ports everywhere, short waits.
inline LinkParams loopbackParams(DeviceSelector device) {
  LinkParams p;
  p.device = device;
  p.discovery.bind_address = "127.0.0.1";
  p.discovery.discovery_port = 0;
  p.discovery_window = std::chrono::milliseconds(300);
  p.find_timeout = std::chrono::seconds(3);
  p.claim_timeout = std::chrono::seconds(2);
  p.request_timeout = std::chrono::seconds(2);
  return p;
}

inline protocol::DataFrame makeFrame(std::uint32_t session_id, std::uint32_t sequence,
                                     std::uint64_t presence = protocol::kAllChannelsMask) {
  protocol::DataFrame f;
  f.session_id = session_id;
  f.sequence = sequence;
  f.device_time_us = 1000ull * sequence;
  f.presence_mask = presence;
  for (std::size_t c = 0; c < protocol::kChannelCount; ++c) {
    if ((presence >> c) & 1u) f.nodes[c].acc = {1, 2, static_cast<std::int16_t>(c)};
  }
  return f;
}

}  // namespace imucap::link::testing
