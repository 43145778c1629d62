#pragma once
// The 47-node topology of the suit's skeleton: 15 body segments and two gloves of 16 (the back of the hand plus
// three phalanges per finger). Every node is one rigid segment carrying at most one sensor; a node's joint is the
// proximal end of its segment, where it hangs from its parent. The hand segment is the node "back of hand".
//
//   pelvis (root)
//   +- chest
//   |  +- head                      (joint at the neck base; the segment spans neck and head)
//   |  +- left/right shoulder       (clavicle; joint at the sternoclavicular joint)
//   |     +- upper arm -> forearm -> hand
//   |                                 +- thumb metacarpal -> proximal -> distal
//   |                                 +- index / middle / ring / little: proximal -> middle -> distal
//   +- left/right thigh -> shank -> foot

#include "imucap/core/result.hpp"

#include <array>
#include <bitset>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string_view>

namespace imucap::body {

inline constexpr std::size_t kNodeCount = 47;
inline constexpr std::size_t kBodyNodeCount = 15;
inline constexpr std::size_t kHandNodeCount = 16;  ///< per glove: back of hand + 5 fingers x 3

/// Logical node index 0..46. The numbering is ours (not the suit's wiring; see SensorMap).
enum class NodeId : std::uint8_t {
  Pelvis = 0, Chest, Head,
  LeftShoulder, LeftUpperArm, LeftForearm,
  RightShoulder, RightUpperArm, RightForearm,
  LeftThigh, LeftShank, LeftFoot,
  RightThigh, RightShank, RightFoot,
  LeftHand = 15,
  LeftThumbMetacarpal, LeftThumbProximal, LeftThumbDistal,
  LeftIndexProximal, LeftIndexMiddle, LeftIndexDistal,
  LeftMiddleProximal, LeftMiddleMiddle, LeftMiddleDistal,
  LeftRingProximal, LeftRingMiddle, LeftRingDistal,
  LeftLittleProximal, LeftLittleMiddle, LeftLittleDistal,
  RightHand = 31,
  RightThumbMetacarpal, RightThumbProximal, RightThumbDistal,
  RightIndexProximal, RightIndexMiddle, RightIndexDistal,
  RightMiddleProximal, RightMiddleMiddle, RightMiddleDistal,
  RightRingProximal, RightRingMiddle, RightRingDistal,
  RightLittleProximal, RightLittleMiddle, RightLittleDistal,
};

enum class Side : std::uint8_t { Center, Left, Right };

enum class SegmentKind : std::uint8_t {
  Pelvis, Chest, Head, Shoulder, UpperArm, Forearm, Hand, Thigh, Shank, Foot,
  Phalanx,  ///< one of the 15 finger segments of a glove; see fingerOf() / phalanxOf()
};

enum class Finger : std::uint8_t { Thumb, Index, Middle, Ring, Little };
inline constexpr std::size_t kFingerCount = 5;
inline constexpr std::size_t kPhalanxCount = 3;  ///< per finger (thumb: metacarpal, proximal, distal)

/// One bit per logical node (bit i: NodeId i).
using NodeMask = std::bitset<kNodeCount>;

constexpr std::size_t index(NodeId id) { return static_cast<std::size_t>(id); }
/// The node with index i; i must be < kNodeCount.
constexpr NodeId nodeAt(std::size_t i) { return static_cast<NodeId>(i); }

/// "pelvis", "left_upper_arm", "right_index_middle", ...: snake_case, stable (used in JSON files).
std::string_view nodeName(NodeId id);
/// The node with that name (exact match), or NotFound listing where the names are documented.
Result<NodeId> nodeFromName(std::string_view name);
/// The parent segment; empty for the pelvis (the root).
std::optional<NodeId> parentOf(NodeId id);
Side sideOf(NodeId id);
SegmentKind kindOf(NodeId id);
/// The finger of a phalanx node; empty for the other nodes.
std::optional<Finger> fingerOf(NodeId id);
/// 0 (proximal: thumb metacarpal / finger proximal), 1, 2 (distal) for a phalanx node; empty otherwise.
std::optional<std::size_t> phalanxOf(NodeId id);
/// The hand node of a side (Left or Right).
NodeId handOf(Side side);
/// The phalanx node of side/finger/phalanx (0..2); side Left or Right.
NodeId fingerNode(Side side, Finger finger, std::size_t phalanx);
bool isBodyNode(NodeId id);   ///< one of the 15 body segments
bool isGloveNode(NodeId id);  ///< back of hand or a phalanx
/// True when a has b as an ancestor (a != b).
bool isDescendantOf(NodeId a, NodeId b);
std::string_view toString(Side side);
std::string_view toString(Finger finger);

/// Masks of common suit configurations (issue 8).
NodeMask allNodesMask();
NodeMask bodyNodesMask();
NodeMask gloveNodesMask(Side side);

/// Every node index; parents always come before their children (NodeId order has this property).
std::array<NodeId, kNodeCount> nodesInTreeOrder();

}  // namespace imucap::body
