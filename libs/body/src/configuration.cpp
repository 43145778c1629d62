#include "imucap/body/configuration.hpp"

#include <initializer_list>

namespace imucap::body {
namespace {

std::string_view trim(std::string_view s) {
  const auto space = [](char c) { return c == ' ' || c == '\t' || c == '\n' || c == '\r'; };
  while (!s.empty() && space(s.front())) s.remove_prefix(1);
  while (!s.empty() && space(s.back())) s.remove_suffix(1);
  return s;
}

std::string configurationNames() {
  std::string out;
  for (const SuitConfiguration c : kSuitConfigurations) {
    if (!out.empty()) out += ", ";
    out += toString(c);
  }
  return out;
}

std::string nodeNames() {
  std::string out;
  for (std::size_t i = 0; i < kNodeCount; ++i) {
    if (!out.empty()) out += ", ";
    out += nodeName(nodeAt(i));
  }
  return out;
}

NodeMask nodes(std::initializer_list<NodeId> ids) {
  NodeMask m;
  for (const NodeId id : ids) m.set(index(id));
  return m;
}

}  // namespace

std::string_view toString(SuitConfiguration configuration) {
  switch (configuration) {
    case SuitConfiguration::Full: return "full";
    case SuitConfiguration::Upper: return "upper";
    case SuitConfiguration::Lower: return "lower";
    case SuitConfiguration::Hands: return "hands";
    case SuitConfiguration::LeftHand: return "left-hand";
    case SuitConfiguration::RightHand: return "right-hand";
  }
  return "?";
}

Result<SuitConfiguration> suitConfigurationFromName(std::string_view name) {
  for (const SuitConfiguration c : kSuitConfigurations) {
    if (toString(c) == name) return c;
  }
  return makeError(ErrorCode::NotFound,
                   "unknown suit configuration '" + std::string(name) + "' (expected one of: " + configurationNames() +
                       ")");
}

NodeMask nodesOf(SuitConfiguration configuration) {
  switch (configuration) {
    case SuitConfiguration::Full: return allNodesMask();
    case SuitConfiguration::Upper:
      return nodes({NodeId::Pelvis, NodeId::Chest, NodeId::Head, NodeId::LeftShoulder, NodeId::LeftUpperArm,
                    NodeId::LeftForearm, NodeId::RightShoulder, NodeId::RightUpperArm, NodeId::RightForearm}) |
             gloveNodesMask(Side::Left) | gloveNodesMask(Side::Right);
    case SuitConfiguration::Lower:
      return nodes({NodeId::Pelvis, NodeId::LeftThigh, NodeId::LeftShank, NodeId::LeftFoot, NodeId::RightThigh,
                    NodeId::RightShank, NodeId::RightFoot});
    case SuitConfiguration::Hands: return gloveNodesMask(Side::Left) | gloveNodesMask(Side::Right);
    case SuitConfiguration::LeftHand: return gloveNodesMask(Side::Left);
    case SuitConfiguration::RightHand: return gloveNodesMask(Side::Right);
  }
  return {};
}

Result<NodeMask> parseSuitConfiguration(std::string_view text) {
  const std::string_view whole = trim(text);
  if (whole.empty()) {
    return makeError(ErrorCode::InvalidArgument,
                     "empty suit configuration (expected one of " + configurationNames() +
                         ", or a comma-separated list of node names)");
  }
  NodeMask mask;
  std::string_view rest = whole;
  while (true) {
    const std::size_t comma = rest.find(',');
    const std::string_view entry = trim(rest.substr(0, comma));
    if (entry.empty()) {
      return makeError(ErrorCode::InvalidArgument,
                       "empty entry in the suit configuration '" + std::string(whole) +
                           "' (entries are separated by single commas)");
    }
    if (auto c = suitConfigurationFromName(entry)) {
      mask |= nodesOf(*c);
    } else if (auto node = nodeFromName(entry)) {
      mask.set(index(*node));
    } else {
      return makeError(ErrorCode::InvalidArgument,
                       "unknown entry '" + std::string(entry) + "' in the suit configuration '" + std::string(whole) +
                           "': expected a configuration (" + configurationNames() + ") or node names (" +
                           nodeNames() + ")");
    }
    if (comma == std::string_view::npos) break;
    rest.remove_prefix(comma + 1);
  }
  return mask;
}

std::string describeNodes(const NodeMask& nodes) {
  for (const SuitConfiguration c : kSuitConfigurations) {
    if (nodesOf(c) == nodes) return std::string(toString(c));
  }
  return std::to_string(nodes.count()) + " nodes";
}

}  // namespace imucap::body
