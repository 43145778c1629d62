#pragma once
// Quat4: a raw quaternion (w, x, y, z) for filter state. Plain data, so that a filter's whole state can be copied,
// saved and restored bit for bit. Convert to imucap::Quat (which keeps the unit invariant) at the boundary.

#include "imucap/core/math.hpp"

namespace imucap::fusion {

struct Quat4 {
  double w = 1.0, x = 0.0, y = 0.0, z = 0.0;

  Quat toQuat() const { return {w, x, y, z}; }
  static Quat4 from(const Quat& q) { return {q.w(), q.x(), q.y(), q.z()}; }
  friend bool operator==(const Quat4&, const Quat4&) = default;
};

}  // namespace imucap::fusion
