#pragma once
// The sensor map: the one table that renames the suit's hardware channels (0..46) to logical nodes. Nothing above
// libs/body sees a hardware channel; rewiring a suit changes this table only.

#include "imucap/body/topology.hpp"
#include "imucap/core/result.hpp"

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

namespace imucap::body {

/// Hardware channels on the suit (matches protocol::kChannelCount).
inline constexpr std::size_t kChannelCount = 47;

class SensorMap {
 public:
  /// The default wiring: channel c carries node c (channels 0..14 the body in NodeId order, 15..30 the left glove,
  /// 31..46 the right glove).
  static SensorMap defaultMap();
  /// A map with no channel assigned.
  static SensorMap empty();

  /// From JSON text:
  ///   {"base": "default" | "empty", "channels": {"12": "left_forearm", "13": null, ...}}
  /// "base" (default "default") is the starting table; each entry of "channels" then sets one channel (a decimal
  /// key 0..46) to a node name, or to null for an unused channel. The result must carry every node at most once.
  static Result<SensorMap> fromJson(std::string_view json);
  /// The complete table as JSON ("base": "empty" plus every assigned channel), readable by fromJson().
  std::string toJson() const;

  /// Assigns channel to node (or clears it with nullopt). Fails on a channel out of range or a node already on
  /// another channel.
  Status assign(std::size_t channel, std::optional<NodeId> node);

  std::optional<NodeId> nodeOfChannel(std::size_t channel) const;
  std::optional<std::size_t> channelOfNode(NodeId node) const;

  /// Which nodes are present, given the suit's channel presence (or fitted) mask: bit c of channel_mask set and
  /// channel c mapped to node n sets bit n. Bits above 46 and unmapped channels are ignored.
  NodeMask nodeMask(std::uint64_t channel_mask) const;
  /// The inverse: the channel mask that carries the given nodes.
  std::uint64_t channelMask(const NodeMask& nodes) const;

  friend bool operator==(const SensorMap&, const SensorMap&) = default;

 private:
  std::array<std::optional<NodeId>, kChannelCount> node_of_channel_{};
};

}  // namespace imucap::body
