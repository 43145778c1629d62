#include "imucap/body/bvh_export.hpp"

#include <algorithm>
#include <array>

namespace imucap::body {
namespace {

constexpr double kCmPerM = 100.0;

constexpr std::array<std::string_view, kBodyNodeCount> kBodyNames{
    "Hips", "Spine", "Head", "LeftShoulder", "LeftArm", "LeftForeArm", "RightShoulder", "RightArm", "RightForeArm",
    "LeftUpLeg", "LeftLeg", "LeftFoot", "RightUpLeg", "RightLeg", "RightFoot"};
constexpr std::array<std::string_view, 2 * kHandNodeCount> kHandNames{
    "LeftHand",
    "LeftHandThumb1", "LeftHandThumb2", "LeftHandThumb3",
    "LeftHandIndex1", "LeftHandIndex2", "LeftHandIndex3",
    "LeftHandMiddle1", "LeftHandMiddle2", "LeftHandMiddle3",
    "LeftHandRing1", "LeftHandRing2", "LeftHandRing3",
    "LeftHandPinky1", "LeftHandPinky2", "LeftHandPinky3",
    "RightHand",
    "RightHandThumb1", "RightHandThumb2", "RightHandThumb3",
    "RightHandIndex1", "RightHandIndex2", "RightHandIndex3",
    "RightHandMiddle1", "RightHandMiddle2", "RightHandMiddle3",
    "RightHandRing1", "RightHandRing2", "RightHandRing3",
    "RightHandPinky1", "RightHandPinky2", "RightHandPinky3"};

constexpr std::array<BvhChannel, 3> kRotationChannels{BvhChannel::Zrotation, BvhChannel::Xrotation,
                                                      BvhChannel::Yrotation};

/// A joint below the root with position channels (a hand, with BvhExportParams::hand_positions): three position
/// channels before its three rotations.
bool hasHandPositions(const BvhJoint& joint) { return joint.parent && joint.channels.size() == 6; }

}  // namespace

std::string_view bvhJointName(NodeId node) {
  const std::size_t i = index(node);
  return i < kBodyNodeCount ? kBodyNames[i] : kHandNames[i - kBodyNodeCount];
}

BvhWriter::BvhWriter(const Skeleton& skeleton, BvhExportParams params) : params_(params) {
  Mat3 b;
  b << 0, 1, 0,  //
      0, 0, 1,   //
      1, 0, 0;
  b_ = Quat(b);
  c_ = b_ * bodyToWorld(params_.forward_heading_rad).inverse();
  clip_.frame_time_s = params_.frame_time_s;

  auto included = [this](NodeId n) { return params_.include_fingers || kindOf(n) != SegmentKind::Phalanx; };
  // Depth-first over our tree, children in NodeId order.
  std::vector<NodeId> todo{NodeId::Pelvis};
  while (!todo.empty()) {
    const NodeId node = todo.back();
    todo.pop_back();
    BvhJoint joint;
    joint.name = std::string(bvhJointName(node));
    const auto parent = parentOf(node);
    if (parent) {
      joint.parent = joint_of_[index(*parent)];
      joint.offset = kCmPerM * (b_ * skeleton.jointOffset(node));
      if (params_.hand_positions && kindOf(node) == SegmentKind::Hand) {
        joint.channels = {BvhChannel::Xposition, BvhChannel::Yposition, BvhChannel::Zposition};
      }
      joint.channels.insert(joint.channels.end(), kRotationChannels.begin(), kRotationChannels.end());
    } else {
      joint.channels = {BvhChannel::Xposition, BvhChannel::Yposition, BvhChannel::Zposition};
      joint.channels.insert(joint.channels.end(), kRotationChannels.begin(), kRotationChannels.end());
    }
    if (const auto& end = skeleton.endOffset(node)) joint.end_site = kCmPerM * (b_ * *end);
    if (kindOf(node) == SegmentKind::Hand) {
      // A hand without its fingers ends at the tip of the straight middle finger.
      const Side side = sideOf(node);
      const NodeId mp = fingerNode(side, Finger::Middle, 0);
      const Vec3 tip = skeleton.jointOffset(mp) + skeleton.jointOffset(fingerNode(side, Finger::Middle, 1)) +
                       skeleton.jointOffset(fingerNode(side, Finger::Middle, 2)) +
                       *skeleton.endOffset(fingerNode(side, Finger::Middle, 2));
      leaf_end_[index(node)] = kCmPerM * (b_ * tip);
      if (!params_.include_fingers) joint.end_site = leaf_end_[index(node)];
    }
    joint_of_[index(node)] = clip_.addJoint(std::move(joint));
    node_of_joint_.push_back(node);
    for (std::size_t k = kNodeCount; k-- > 0;) {
      const NodeId child = nodeAt(k);
      if (parentOf(child) == node && included(child)) todo.push_back(child);
    }
  }
}

Vec3 BvhWriter::toBvhPosition_cm(const Vec3& world_m) const { return kCmPerM * (c_ * world_m); }
Quat BvhWriter::toBvhRotation(const Quat& q) const { return c_ * q * b_.inverse(); }
Quat BvhWriter::fromBvhRotation(const Quat& g) const { return c_.inverse() * g * b_; }

NodeMask BvhWriter::jointsOf(const NodeMask& keep) const {
  NodeMask out = keep;
  out.set(index(NodeId::Pelvis));
  // Children come after their parents in NodeId order: one pass from the leaves up marks every ancestor.
  for (std::size_t n = kNodeCount; n-- > 1;) {
    if (out.test(n)) out.set(index(*parentOf(nodeAt(n))));
  }
  for (std::size_t n = 0; n < kNodeCount; ++n) {
    if (!joint_of_[n]) out.reset(n);  // not in this writer's hierarchy (fingers left out)
  }
  return out;
}

BvhClip BvhWriter::clipOf(const NodeMask& keep, bool hand_positions) const {
  const NodeMask kept = jointsOf(keep);
  BvhClip out;
  out.frame_time_s = clip_.frame_time_s;
  out.frame_count = clip_.frame_count;
  std::vector<std::optional<std::size_t>> new_index(clip_.joints.size());
  std::vector<std::size_t> sources;  // old joint index of each new joint
  for (std::size_t j = 0; j < clip_.joints.size(); ++j) {
    if (!kept.test(index(node_of_joint_[j]))) continue;
    BvhJoint joint = clip_.joints[j];
    if (joint.parent) joint.parent = new_index[*joint.parent];
    if (!hand_positions && hasHandPositions(joint)) {
      joint.channels.erase(joint.channels.begin(), joint.channels.begin() + 3);  // a hand's position channels
    }
    if (!joint.end_site) {
      const std::vector<std::size_t> children = clip_.children(j);
      const bool all_left_out = std::none_of(children.begin(), children.end(), [&](std::size_t c) {
        return kept.test(index(node_of_joint_[c]));
      });
      if (!children.empty() && all_left_out) {
        const std::size_t n = index(node_of_joint_[j]);
        joint.end_site = leaf_end_[n] ? *leaf_end_[n] : clip_.joints[children.front()].offset;
      }
    }
    new_index[j] = out.addJoint(std::move(joint));
    sources.push_back(j);
  }
  const std::size_t old_channels = clip_.channelCount();
  out.values.reserve(out.frame_count * out.channelCount());
  for (std::size_t f = 0; f < clip_.frame_count; ++f) {
    const double* row = clip_.values.data() + f * old_channels;
    for (const std::size_t j : sources) {
      const BvhJoint& joint = clip_.joints[j];
      const std::size_t skip = !hand_positions && hasHandPositions(joint) ? 3 : 0;
      out.values.insert(out.values.end(), row + joint.first_channel + skip,
                        row + joint.first_channel + joint.channels.size());
    }
  }
  return out;
}

void BvhWriter::addFrame(const SegmentOrientations& q_world_segment, const Vec3& root_m,
                         const std::array<Vec3, kNodeCount>* joint_m) {
  std::array<Quat, kNodeCount> g{};
  for (std::size_t i = 0; i < kNodeCount; ++i) g[i] = toBvhRotation(q_world_segment[i]);
  for (std::size_t j = 0; j < node_of_joint_.size(); ++j) {
    const NodeId node = node_of_joint_[j];
    const auto parent = parentOf(node);
    const BvhJoint& joint = clip_.joints[j];
    const Quat local = parent ? g[index(*parent)].inverse() * g[index(node)] : g[index(node)];
    if (!parent) {
      const Vec3 p = toBvhPosition_cm(root_m);
      clip_.values.insert(clip_.values.end(), {p.x(), p.y(), p.z()});
    } else if (hasHandPositions(joint)) {
      // A hand's position channels: its joint in its parent's frame (the file's units), replacing the offset.
      Vec3 t = joint.offset;
      if (joint_m != nullptr) {
        const Vec3 d = kCmPerM * (c_ * ((*joint_m)[index(node)] - (*joint_m)[index(*parent)]));
        t = g[index(*parent)].inverse() * d;
      }
      clip_.values.insert(clip_.values.end(), {t.x(), t.y(), t.z()});
    }
    const auto e = quatToEulerZXY(local);
    clip_.values.insert(clip_.values.end(), e.begin(), e.end());
  }
  ++clip_.frame_count;
}

}  // namespace imucap::body
