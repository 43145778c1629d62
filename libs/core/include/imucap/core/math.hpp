#pragma once
// Vector and rotation value types on Eigen.
//
// Frames are carried in variable names: q_world_sensor rotates vectors given in the sensor frame into the world
// frame (v_world = q_world_sensor * v_sensor). The world frame is ENU: x east, y north, z up.

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <cmath>

namespace imucap {

using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;

inline constexpr double kPi = 3.14159265358979323846;
inline constexpr double kDegPerRad = 180.0 / kPi;
inline constexpr double kRadPerDeg = kPi / 180.0;
/// Standard gravity, m/s^2.
inline constexpr double kStandardGravity_m_s2 = 9.80665;

constexpr double degToRad(double deg) { return deg * kRadPerDeg; }
constexpr double radToDeg(double rad) { return rad * kDegPerRad; }

/// A unit quaternion (Hamilton convention, w first). Every constructor normalises, so the invariant holds.
class Quat {
 public:
  /// The identity rotation.
  Quat() : q_(1.0, 0.0, 0.0, 0.0) {}
  /// From components; normalised. A zero quaternion becomes the identity.
  Quat(double w, double x, double y, double z) : q_(w, x, y, z) { normalise(); }
  explicit Quat(const Eigen::Quaterniond& q) : q_(q) { normalise(); }
  explicit Quat(const Mat3& rotation) : q_(rotation) { normalise(); }

  static Quat identity() { return {}; }
  /// Rotation of `angle_rad` about `axis` (need not be unit length; a zero axis gives the identity).
  static Quat fromAxisAngle(const Vec3& axis, double angle_rad);
  /// The exponential map: the rotation by |v| radians about v / |v|.
  static Quat exp(const Vec3& rotation_vector_rad);
  /// The rotation that takes direction `from` onto direction `to` by the shortest arc.
  static Quat fromTwoVectors(const Vec3& from, const Vec3& to);

  double w() const { return q_.w(); }
  double x() const { return q_.x(); }
  double y() const { return q_.y(); }
  double z() const { return q_.z(); }
  const Eigen::Quaterniond& eigen() const { return q_; }

  /// The rotation vector (axis times angle, angle in [0, pi]); inverse of exp().
  Vec3 log() const;
  Quat inverse() const { return Quat(q_.conjugate(), Trusted{}); }
  Mat3 matrix() const { return q_.toRotationMatrix(); }
  /// Rotation angle in [0, pi] radians.
  double angle() const;
  /// Angle of the rotation between this and other, in [0, pi] radians.
  double angleTo(const Quat& other) const { return (inverse() * other).angle(); }

  Quat operator*(const Quat& rhs) const { return Quat(q_ * rhs.q_); }
  Vec3 operator*(const Vec3& v) const { return q_ * v; }
  Vec3 rotate(const Vec3& v) const { return q_ * v; }

  /// Spherical linear interpolation along the shorter arc; t = 0 gives a, t = 1 gives b.
  static Quat slerp(const Quat& a, const Quat& b, double t);

  bool isApprox(const Quat& other, double tolerance_rad = 1e-9) const { return angleTo(other) <= tolerance_rad; }

 private:
  struct Trusted {};
  Quat(const Eigen::Quaterniond& q, Trusted) : q_(q) {}
  void normalise();

  Eigen::Quaterniond q_;
};

}  // namespace imucap
