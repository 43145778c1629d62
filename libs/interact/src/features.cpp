#include "imucap/interact/features.hpp"

#include <algorithm>
#include <cmath>

namespace imucap::interact {
namespace {

double angleBetween(const Vec3& a, const Vec3& b) {
  const double na = a.norm();
  const double nb = b.norm();
  if (na < 1e-12 || nb < 1e-12) return 0.0;
  return std::acos(std::clamp(a.dot(b) / (na * nb), -1.0, 1.0));
}

}  // namespace

HandFeatures computeFeatures(const HandJoints& hand) {
  HandFeatures out;
  const double size = hand.size_m();
  out.hand_size_m = size;
  if (!(size > 1e-6)) return out;
  const double inv = 1.0 / size;
  const Vec3 palm = hand.palmCentre();
  const Vec3 palm_axis = hand.root(Finger::Middle) - hand.wrist_m;
  for (std::size_t f = 0; f < body::kFingerCount; ++f) {
    const auto& p = hand.point_m[f];
    out.value[f] = (p[3] - p[0]).norm() * inv;
    out.value[5 + f] = (p[3] - palm).norm() * inv;
    double flex = angleBetween(p[1] - p[0], p[2] - p[1]) + angleBetween(p[2] - p[1], p[3] - p[2]);
    if (f > 0) flex += angleBetween(palm_axis, p[1] - p[0]);
    out.value[11 + f] = flex / kPi;
  }
  out.value[10] = (hand.tip(Finger::Thumb) - hand.tip(Finger::Index)).norm() * inv;
  return out;
}

std::string_view featureName(std::size_t i) {
  constexpr std::array<std::string_view, kFeatureCount> kNames{
      "tip_root_thumb", "tip_root_index", "tip_root_middle", "tip_root_ring", "tip_root_little",
      "tip_palm_thumb", "tip_palm_index", "tip_palm_middle", "tip_palm_ring", "tip_palm_little",
      "thumb_index_tips", "flex_thumb", "flex_index", "flex_middle", "flex_ring", "flex_little"};
  return i < kFeatureCount ? kNames[i] : std::string_view("?");
}

}  // namespace imucap::interact
