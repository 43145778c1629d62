// Hand colliders, the uniform grid and contact queries (collision.hpp).
#include "imucap/interact/collision.hpp"

#include <algorithm>
#include <cmath>

namespace imucap::interact {
namespace {

constexpr std::array<double, body::kFingerCount> kFingerScale{1.15, 1.0, 1.0, 0.95, 0.85};

void capsule(const Vec3& a, const Vec3& b, double r, HandPart part, bool skip_first, std::vector<HandCollider>& out) {
  const double len = (b - a).norm();
  const int n = std::max(1, static_cast<int>(std::ceil(len / r)));
  for (int i = skip_first ? 1 : 0; i <= n; ++i) out.push_back({{a + (b - a) * (static_cast<double>(i) / n), r}, part});
}

Sphere boundsOf(const std::vector<HandCollider>& hand) {
  Vec3 c = Vec3::Zero();
  for (const auto& h : hand) c += h.sphere.centre_m;
  c /= static_cast<double>(std::max<std::size_t>(hand.size(), 1));
  double r = 0.0;
  for (const auto& h : hand) r = std::max(r, (h.sphere.centre_m - c).norm() + h.sphere.radius_m);
  return {c, r};
}

Sphere worldBounds(const PlacedShape& s) {
  return {s.position_m + s.q_world_object * s.shape->bounds.centre_m, s.shape->bounds.radius_m};
}

}  // namespace

std::vector<HandCollider> handColliders(const HandJoints& hand, const HandColliderParams& params) {
  std::vector<HandCollider> out;
  const double width = (hand.root(Finger::Index) - hand.root(Finger::Little)).norm() / 0.73;
  for (std::size_t f = 0; f < body::kFingerCount; ++f) {
    const double r = params.finger_radius_ratio * width * kFingerScale[f];
    const auto part = static_cast<HandPart>(f + 1);
    for (std::size_t k = 0; k < 3; ++k) capsule(hand.point_m[f][k], hand.point_m[f][k + 1], r, part, k > 0, out);
  }
  const double rp = params.palm_radius_ratio * width;
  for (std::size_t f = 1; f < body::kFingerCount; ++f)
    for (const double u : {0.35, 0.75})
      out.push_back({{hand.wrist_m + u * (hand.point_m[f][0] - hand.wrist_m), rp}, HandPart::Palm});
  return out;
}

bool touches(const Sphere& w, const PlacedShape& shape, double* depth_m) {
  const Vec3 local = shape.q_world_object.inverse() * (w.centre_m - shape.position_m);
  const Sphere& b = shape.shape->bounds;
  if ((local - b.centre_m).squaredNorm() > (w.radius_m + b.radius_m) * (w.radius_m + b.radius_m)) return false;
  bool hit = false;
  double deepest = -1.0;
  for (const auto& s : shape.shape->spheres) {
    const double reach = w.radius_m + s.radius_m;
    const double d2 = (local - s.centre_m).squaredNorm();
    if (d2 <= reach * reach) {
      hit = true;
      if (depth_m == nullptr) return true;
      deepest = std::max(deepest, reach - std::sqrt(d2));
    }
  }
  if (hit && depth_m != nullptr) *depth_m = deepest;
  return hit;
}

bool touches(const PlacedShape& a, const PlacedShape& b) {
  const Sphere ba = worldBounds(a), bb = worldBounds(b);
  if ((ba.centre_m - bb.centre_m).norm() > ba.radius_m + bb.radius_m) return false;
  for (const auto& s : a.shape->spheres)
    if (touches(Sphere{a.position_m + a.q_world_object * s.centre_m, s.radius_m}, b)) return true;
  return false;
}

void UniformGrid::clear() { cells_.clear(); }

std::int64_t UniformGrid::key(std::int64_t x, std::int64_t y, std::int64_t z) const {
  constexpr std::int64_t kOffset = 1 << 20;
  constexpr std::int64_t kMask = (1 << 21) - 1;
  return (((x + kOffset) & kMask) << 42) | (((y + kOffset) & kMask) << 21) | ((z + kOffset) & kMask);
}

void UniformGrid::insert(std::uint32_t id, const Sphere& s) {
  const Vec3 lo = (s.centre_m.array() - s.radius_m) / cell_m_;
  const Vec3 hi = (s.centre_m.array() + s.radius_m) / cell_m_;
  for (auto x = static_cast<std::int64_t>(std::floor(lo.x())); x <= static_cast<std::int64_t>(std::floor(hi.x())); ++x)
    for (auto y = static_cast<std::int64_t>(std::floor(lo.y())); y <= static_cast<std::int64_t>(std::floor(hi.y()));
         ++y)
      for (auto z = static_cast<std::int64_t>(std::floor(lo.z())); z <= static_cast<std::int64_t>(std::floor(hi.z()));
           ++z)
        cells_[key(x, y, z)].push_back(id);
  if (stamp_.size() <= id) stamp_.resize(id + 1U, 0);
}

void UniformGrid::query(const Sphere& s, std::vector<std::uint32_t>& out) const {
  out.clear();
  if (++epoch_ == 0) {
    std::fill(stamp_.begin(), stamp_.end(), 0U);
    epoch_ = 1;
  }
  const Vec3 lo = (s.centre_m.array() - s.radius_m) / cell_m_;
  const Vec3 hi = (s.centre_m.array() + s.radius_m) / cell_m_;
  for (auto x = static_cast<std::int64_t>(std::floor(lo.x())); x <= static_cast<std::int64_t>(std::floor(hi.x())); ++x)
    for (auto y = static_cast<std::int64_t>(std::floor(lo.y())); y <= static_cast<std::int64_t>(std::floor(hi.y()));
         ++y)
      for (auto z = static_cast<std::int64_t>(std::floor(lo.z())); z <= static_cast<std::int64_t>(std::floor(hi.z()));
           ++z) {
        const auto it = cells_.find(key(x, y, z));
        if (it == cells_.end()) continue;
        for (const auto id : it->second)
          if (stamp_[id] != epoch_) {
            stamp_[id] = epoch_;
            out.push_back(id);
          }
      }
}

Sphere handBounds(const std::vector<HandCollider>& hand) { return boundsOf(hand); }

std::vector<Contact> handContacts(const std::vector<HandCollider>& hand, const std::vector<PlacedShape>& objects,
                                  const UniformGrid* grid) {
  if (hand.empty()) return {};
  std::vector<std::uint32_t> candidates;
  if (grid != nullptr) {
    grid->query(boundsOf(hand), candidates);
  } else {
    for (std::size_t i = 0; i < objects.size(); ++i) candidates.push_back(static_cast<std::uint32_t>(i));
  }
  return handContacts(hand, objects, candidates);
}

std::vector<Contact> handContacts(const std::vector<HandCollider>& hand, const std::vector<PlacedShape>& objects,
                                  const std::vector<std::uint32_t>& candidates) {
  std::vector<Contact> out;
  if (hand.empty()) return out;
  const Sphere hb = boundsOf(hand);
  for (const auto id : candidates) {
    const PlacedShape& obj = objects[id];
    const Sphere ob = worldBounds(obj);
    if ((ob.centre_m - hb.centre_m).norm() > ob.radius_m + hb.radius_m) continue;
    Contact c{id, HandPart::Palm, -1.0};
    bool hit = false;
    for (const auto& h : hand) {
      double depth = 0.0;
      if (touches(h.sphere, obj, &depth) && depth > c.depth_m) {
        hit = true;
        c.depth_m = depth;
        c.part = h.part;
      }
    }
    if (hit) out.push_back(c);
  }
  std::sort(out.begin(), out.end(), [](const Contact& a, const Contact& b) { return a.object < b.object; });
  return out;
}

}  // namespace imucap::interact
