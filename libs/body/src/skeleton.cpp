#include "imucap/body/skeleton.hpp"

#include <cmath>

namespace imucap::body {
namespace {

// Palm geometry as fractions of hand length (along the hand) and hand width (across, towards the thumb):
// metacarpophalangeal joints of index..little, and the thumb's carpometacarpal joint.
constexpr std::array<double, 4> kMcpAlong{0.48, 0.50, 0.48, 0.44};
constexpr std::array<double, 4> kMcpAcross{0.27, 0.0, -0.24, -0.46};  // the middle finger on the hand axis
constexpr double kCmcAlong = 0.10;
constexpr double kCmcAcross = 0.30;
constexpr double kCmcPalmar = 0.10;  // fraction of hand width below the back of the hand's plane
// Direction of the straight thumb in hand coordinates (along, across, dorsal): ~36 deg towards the thumb side and
// ~22 deg towards the palm.
const Vec3 kThumbDirection = Vec3(0.75, 0.55, -0.35).normalized();

// Clavicle geometry as fractions of the shoulder width / chest length.
constexpr double kSternoclavicularAcross = 0.07;
constexpr double kSternoclavicularBelowNeck = 0.05;
// Ankle position along the foot (fraction of foot length from the heel).
constexpr double kAnkleFromHeel = 0.25;

bool isArmChain(NodeId n) {
  const SegmentKind k = kindOf(n);
  return k == SegmentKind::UpperArm || k == SegmentKind::Forearm || k == SegmentKind::Hand ||
         k == SegmentKind::Phalanx;
}

}  // namespace

std::string_view toString(RestPose pose) { return pose == RestPose::TPose ? "T-pose" : "N-pose"; }

Quat bodyToWorld(double heading_rad) { return Quat::fromAxisAngle(Vec3::UnitZ(), heading_rad); }

double wrapAngle(double a) {
  a = std::remainder(a, 2.0 * kPi);
  if (a <= -kPi) a += 2.0 * kPi;
  return a;
}

double headingOf(const Quat& q) {
  const Vec3 x = q * Vec3::UnitX();
  if (std::hypot(x.x(), x.y()) > 0.02) return std::atan2(x.y(), x.x());
  const Vec3 y = q * Vec3::UnitY();
  return wrapAngle(std::atan2(y.y(), y.x()) - 0.5 * kPi);
}

Skeleton::Skeleton(const BodyProfile& p) : profile_(p) {
  auto set = [this](NodeId n, const Vec3& v) { joint_offset_[index(n)] = v; };
  set(NodeId::Pelvis, Vec3(0, 0, p.hipHeight_m()));
  set(NodeId::Chest, Vec3(0, 0, p.pelvis_length_m));
  set(NodeId::Head, Vec3(0, 0, p.chest_length_m));
  end_offset_[index(NodeId::Head)] = Vec3(0, 0, p.head_length_m);

  for (const Side side : {Side::Left, Side::Right}) {
    const double s = side == Side::Left ? 1.0 : -1.0;
    const bool left = side == Side::Left;
    const double sc_y = kSternoclavicularAcross * p.shoulder_width_m;
    const double sc_z = (1.0 - kSternoclavicularBelowNeck) * p.chest_length_m;
    set(left ? NodeId::LeftShoulder : NodeId::RightShoulder, Vec3(0, s * sc_y, sc_z));
    set(left ? NodeId::LeftUpperArm : NodeId::RightUpperArm,
        Vec3(0, s * (0.5 * p.shoulder_width_m - sc_y), p.chest_length_m - sc_z));
    set(left ? NodeId::LeftForearm : NodeId::RightForearm, Vec3(0, s * p.upper_arm_length_m, 0));
    set(handOf(side), Vec3(0, s * p.forearm_length_m, 0));

    set(left ? NodeId::LeftThigh : NodeId::RightThigh, Vec3(0, s * 0.5 * p.hip_width_m, 0));
    set(left ? NodeId::LeftShank : NodeId::RightShank, Vec3(0, 0, -p.thigh_length_m));
    const NodeId foot = left ? NodeId::LeftFoot : NodeId::RightFoot;
    set(foot, Vec3(0, 0, -p.shank_length_m));
    end_offset_[index(foot)] = toeOffset(side);

    // Hand coordinates (along the fingers, across towards the thumb, out of the back of the hand) in the T-pose
    // body frame: along = +-y, across = +x (thumbs forward), dorsal = +z (palms down).
    const HandProfile& h = left ? p.left_hand : p.right_hand;
    auto hand = [s](double along, double across, double dorsal) { return Vec3(across, s * along, dorsal); };
    const Vec3 thumb_dir = hand(kThumbDirection.x(), kThumbDirection.y(), kThumbDirection.z());
    set(fingerNode(side, Finger::Thumb, 0),
        hand(kCmcAlong * h.length_m, kCmcAcross * h.width_m, -kCmcPalmar * h.width_m));
    set(fingerNode(side, Finger::Thumb, 1), h.phalanx_m[0][0] * thumb_dir);
    set(fingerNode(side, Finger::Thumb, 2), h.phalanx_m[0][1] * thumb_dir);
    end_offset_[index(fingerNode(side, Finger::Thumb, 2))] = h.phalanx_m[0][2] * thumb_dir;
    for (std::size_t f = 1; f < kFingerCount; ++f) {
      const auto finger = static_cast<Finger>(f);
      set(fingerNode(side, finger, 0), hand(kMcpAlong[f - 1] * h.length_m, kMcpAcross[f - 1] * h.width_m, 0));
      set(fingerNode(side, finger, 1), hand(h.phalanx_m[f][0], 0, 0));
      set(fingerNode(side, finger, 2), hand(h.phalanx_m[f][1], 0, 0));
      end_offset_[index(fingerNode(side, finger, 2))] = hand(h.phalanx_m[f][2], 0, 0);
    }
  }
}

Vec3 Skeleton::heelOffset(Side) const {
  return Vec3(-kAnkleFromHeel * profile_.foot_length_m, 0, -profile_.ankle_height_m);
}

Vec3 Skeleton::toeOffset(Side) const {
  return Vec3((1.0 - kAnkleFromHeel) * profile_.foot_length_m, 0, -profile_.ankle_height_m);
}

Quat Skeleton::restOrientation(RestPose pose, NodeId node) {
  if (pose == RestPose::TPose || !isArmChain(node)) return Quat::identity();
  // N-pose: the left arm turns from +y down to -z (-90 deg about x), the right arm from -y to -z (+90 deg).
  const double angle = sideOf(node) == Side::Left ? -0.5 * kPi : 0.5 * kPi;
  return Quat::fromAxisAngle(Vec3::UnitX(), angle);
}

Quat Skeleton::restRelative(RestPose pose, NodeId node) {
  const auto parent = parentOf(node);
  if (!parent) return restOrientation(pose, node);
  return restOrientation(pose, *parent).inverse() * restOrientation(pose, node);
}

std::optional<Vec3> Skeleton::hingeAxis(NodeId node) {
  if (node == NodeId::LeftShank || node == NodeId::RightShank) return Vec3::UnitY();
  const auto finger = fingerOf(node);
  const auto phalanx = phalanxOf(node);
  if (finger && *finger != Finger::Thumb && phalanx && *phalanx > 0) return Vec3::UnitX();
  return std::nullopt;
}

}  // namespace imucap::body
