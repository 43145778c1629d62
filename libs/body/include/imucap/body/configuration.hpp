#pragma once
// Suit configurations (issue 8): which of the 47 nodes a suit has fitted. The named sets are the ones the suit is
// sold and worn in; any other set is written as a comma-separated list of node names (topology.hpp, nodeName()).
//
//   full        all 47 nodes
//   upper       pelvis, chest, head, both shoulders, upper arms and forearms, and both gloves       (41 nodes)
//   lower       pelvis, both thighs, shanks and feet                                                  (7 nodes)
//   hands       both gloves: back of hand and 15 phalanges each                                      (32 nodes)
//   left-hand   the left glove                                                                        (16 nodes)
//   right-hand  the right glove                                                                       (16 nodes)
//
// Segments without a sensor follow body::UndrivenParams (kinematics.hpp). Turning a node set into the suit's
// channel mask is the sensor map's job (SensorMap::channelMask).

#include "imucap/body/topology.hpp"
#include "imucap/core/result.hpp"

#include <array>
#include <string>
#include <string_view>

namespace imucap::body {

enum class SuitConfiguration : std::uint8_t { Full, Upper, Lower, Hands, LeftHand, RightHand };

inline constexpr std::array<SuitConfiguration, 6> kSuitConfigurations{
    SuitConfiguration::Full,  SuitConfiguration::Upper,    SuitConfiguration::Lower,
    SuitConfiguration::Hands, SuitConfiguration::LeftHand, SuitConfiguration::RightHand};

/// "full", "upper", "lower", "hands", "left-hand", "right-hand".
std::string_view toString(SuitConfiguration configuration);
/// The configuration with that name (exact match), or NotFound listing the names.
Result<SuitConfiguration> suitConfigurationFromName(std::string_view name);
/// The nodes a configuration has fitted.
NodeMask nodesOf(SuitConfiguration configuration);

/// A configuration name, or a comma-separated list of node names and configuration names (their union; spaces
/// around entries are ignored), e.g. "hands", "pelvis,chest,head", "lower, left-hand". Errors (InvalidArgument)
/// name the bad entry and list the valid names; an empty text or entry is an error.
Result<NodeMask> parseSuitConfiguration(std::string_view text);

/// The configuration's name when `nodes` is exactly one of them, else "N nodes" (for reports).
std::string describeNodes(const NodeMask& nodes);

}  // namespace imucap::body
