#include "imucap/core/math.hpp"

#include <algorithm>

namespace imucap {

void Quat::normalise() {
  const double n = q_.norm();
  if (!(n > 1e-300) || !std::isfinite(n)) {
    q_ = Eigen::Quaterniond::Identity();
    return;
  }
  q_.coeffs() /= n;
}

Quat Quat::fromAxisAngle(const Vec3& axis, double angle_rad) {
  const double n = axis.norm();
  if (!(n > 0.0)) return {};
  return Quat(Eigen::Quaterniond(Eigen::AngleAxisd(angle_rad, axis / n)));
}

Quat Quat::exp(const Vec3& v) {
  const double angle = v.norm();
  const double half = 0.5 * angle;
  // sin(half)/angle, with its Taylor series near zero so that small rotations keep full precision.
  const double k = angle < 1e-8 ? 0.5 - angle * angle / 48.0 : std::sin(half) / angle;
  return Quat(std::cos(half), k * v.x(), k * v.y(), k * v.z());
}

Vec3 Quat::log() const {
  // Use the representative with w >= 0 so that the angle is in [0, pi].
  Eigen::Quaterniond q = q_;
  if (q.w() < 0.0) q.coeffs() = -q.coeffs();
  const Vec3 xyz = q.vec();
  const double s = xyz.norm();
  if (s < 1e-12) return 2.0 * xyz;  // first-order: angle ~ 2 s
  const double angle = 2.0 * std::atan2(s, q.w());
  return xyz * (angle / s);
}

double Quat::angle() const {
  const double s = q_.vec().norm();
  return 2.0 * std::atan2(s, std::abs(q_.w()));
}

Quat Quat::fromTwoVectors(const Vec3& from, const Vec3& to) {
  return Quat(Eigen::Quaterniond::FromTwoVectors(from, to));
}

Quat Quat::slerp(const Quat& a, const Quat& b, double t) {
  return Quat(a.q_.slerp(std::clamp(t, 0.0, 1.0), b.q_));
}

}  // namespace imucap
