#include "imucap/body/topology.hpp"

#include <string>

namespace imucap::body {
namespace {

constexpr std::array<std::string_view, kNodeCount> kNames{
    "pelvis", "chest", "head",
    "left_shoulder", "left_upper_arm", "left_forearm",
    "right_shoulder", "right_upper_arm", "right_forearm",
    "left_thigh", "left_shank", "left_foot",
    "right_thigh", "right_shank", "right_foot",
    "left_hand",
    "left_thumb_metacarpal", "left_thumb_proximal", "left_thumb_distal",
    "left_index_proximal", "left_index_middle", "left_index_distal",
    "left_middle_proximal", "left_middle_middle", "left_middle_distal",
    "left_ring_proximal", "left_ring_middle", "left_ring_distal",
    "left_little_proximal", "left_little_middle", "left_little_distal",
    "right_hand",
    "right_thumb_metacarpal", "right_thumb_proximal", "right_thumb_distal",
    "right_index_proximal", "right_index_middle", "right_index_distal",
    "right_middle_proximal", "right_middle_middle", "right_middle_distal",
    "right_ring_proximal", "right_ring_middle", "right_ring_distal",
    "right_little_proximal", "right_little_middle", "right_little_distal",
};

constexpr std::size_t kLeftHandIndex = index(NodeId::LeftHand);
constexpr std::size_t kRightHandIndex = index(NodeId::RightHand);

bool isPhalanxIndex(std::size_t i) {
  return (i > kLeftHandIndex && i < kRightHandIndex) || i > kRightHandIndex;
}
std::size_t handBase(std::size_t i) { return i >= kRightHandIndex ? kRightHandIndex : kLeftHandIndex; }

}  // namespace

std::string_view nodeName(NodeId id) { return kNames.at(index(id)); }

Result<NodeId> nodeFromName(std::string_view name) {
  for (std::size_t i = 0; i < kNodeCount; ++i) {
    if (kNames[i] == name) return nodeAt(i);
  }
  return makeError(ErrorCode::NotFound,
                   "unknown node name '" + std::string(name) +
                       "' (expected one of the 47 snake_case names such as 'pelvis', 'left_upper_arm', "
                       "'right_index_distal'; see docs/body.md)");
}

std::optional<NodeId> parentOf(NodeId id) {
  switch (id) {
    case NodeId::Pelvis: return std::nullopt;
    case NodeId::Chest: return NodeId::Pelvis;
    case NodeId::Head: return NodeId::Chest;
    case NodeId::LeftShoulder: return NodeId::Chest;
    case NodeId::LeftUpperArm: return NodeId::LeftShoulder;
    case NodeId::LeftForearm: return NodeId::LeftUpperArm;
    case NodeId::RightShoulder: return NodeId::Chest;
    case NodeId::RightUpperArm: return NodeId::RightShoulder;
    case NodeId::RightForearm: return NodeId::RightUpperArm;
    case NodeId::LeftThigh: return NodeId::Pelvis;
    case NodeId::LeftShank: return NodeId::LeftThigh;
    case NodeId::LeftFoot: return NodeId::LeftShank;
    case NodeId::RightThigh: return NodeId::Pelvis;
    case NodeId::RightShank: return NodeId::RightThigh;
    case NodeId::RightFoot: return NodeId::RightShank;
    case NodeId::LeftHand: return NodeId::LeftForearm;
    case NodeId::RightHand: return NodeId::RightForearm;
    default: break;
  }
  const std::size_t i = index(id);
  const std::size_t local = i - handBase(i) - 1;  // 0..14
  if (local % kPhalanxCount == 0) return nodeAt(handBase(i));
  return nodeAt(i - 1);
}

Side sideOf(NodeId id) {
  const std::size_t i = index(id);
  if (i >= kRightHandIndex) return Side::Right;
  if (i >= kLeftHandIndex) return Side::Left;
  switch (id) {
    case NodeId::Pelvis:
    case NodeId::Chest:
    case NodeId::Head: return Side::Center;
    case NodeId::LeftShoulder:
    case NodeId::LeftUpperArm:
    case NodeId::LeftForearm:
    case NodeId::LeftThigh:
    case NodeId::LeftShank:
    case NodeId::LeftFoot: return Side::Left;
    default: return Side::Right;
  }
}

SegmentKind kindOf(NodeId id) {
  switch (id) {
    case NodeId::Pelvis: return SegmentKind::Pelvis;
    case NodeId::Chest: return SegmentKind::Chest;
    case NodeId::Head: return SegmentKind::Head;
    case NodeId::LeftShoulder:
    case NodeId::RightShoulder: return SegmentKind::Shoulder;
    case NodeId::LeftUpperArm:
    case NodeId::RightUpperArm: return SegmentKind::UpperArm;
    case NodeId::LeftForearm:
    case NodeId::RightForearm: return SegmentKind::Forearm;
    case NodeId::LeftThigh:
    case NodeId::RightThigh: return SegmentKind::Thigh;
    case NodeId::LeftShank:
    case NodeId::RightShank: return SegmentKind::Shank;
    case NodeId::LeftFoot:
    case NodeId::RightFoot: return SegmentKind::Foot;
    case NodeId::LeftHand:
    case NodeId::RightHand: return SegmentKind::Hand;
    default: return SegmentKind::Phalanx;
  }
}

std::optional<Finger> fingerOf(NodeId id) {
  const std::size_t i = index(id);
  if (!isPhalanxIndex(i)) return std::nullopt;
  return static_cast<Finger>((i - handBase(i) - 1) / kPhalanxCount);
}

std::optional<std::size_t> phalanxOf(NodeId id) {
  const std::size_t i = index(id);
  if (!isPhalanxIndex(i)) return std::nullopt;
  return (i - handBase(i) - 1) % kPhalanxCount;
}

NodeId handOf(Side side) { return side == Side::Right ? NodeId::RightHand : NodeId::LeftHand; }

NodeId fingerNode(Side side, Finger finger, std::size_t phalanx) {
  const std::size_t base = index(handOf(side));
  return nodeAt(base + 1 + static_cast<std::size_t>(finger) * kPhalanxCount + (phalanx % kPhalanxCount));
}

bool isBodyNode(NodeId id) { return index(id) < kBodyNodeCount; }
bool isGloveNode(NodeId id) { return index(id) >= kBodyNodeCount && index(id) < kNodeCount; }

bool isDescendantOf(NodeId a, NodeId b) {
  for (auto p = parentOf(a); p; p = parentOf(*p)) {
    if (*p == b) return true;
  }
  return false;
}

std::string_view toString(Side side) {
  switch (side) {
    case Side::Center: return "center";
    case Side::Left: return "left";
    case Side::Right: return "right";
  }
  return "?";
}

std::string_view toString(Finger finger) {
  switch (finger) {
    case Finger::Thumb: return "thumb";
    case Finger::Index: return "index";
    case Finger::Middle: return "middle";
    case Finger::Ring: return "ring";
    case Finger::Little: return "little";
  }
  return "?";
}

NodeMask allNodesMask() { return NodeMask{}.set(); }

NodeMask bodyNodesMask() {
  NodeMask m;
  for (std::size_t i = 0; i < kBodyNodeCount; ++i) m.set(i);
  return m;
}

NodeMask gloveNodesMask(Side side) {
  NodeMask m;
  const std::size_t base = index(handOf(side));
  for (std::size_t i = 0; i < kHandNodeCount; ++i) m.set(base + i);
  return m;
}

std::array<NodeId, kNodeCount> nodesInTreeOrder() {
  std::array<NodeId, kNodeCount> order{};
  for (std::size_t i = 0; i < kNodeCount; ++i) order[i] = nodeAt(i);
  return order;
}

}  // namespace imucap::body
