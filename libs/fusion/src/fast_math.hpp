#pragma once
// Small inline helpers for the per-sample paths: no trigonometric library calls, no normalising constructors.
// Internal to libs/fusion.

#include "imucap/fusion/quat4.hpp"

#include <cmath>

namespace imucap::fusion::detail {

inline Quat4 mul(const Quat4& a, const Quat4& b) {
  return {a.w * b.w - a.x * b.x - a.y * b.y - a.z * b.z, a.w * b.x + a.x * b.w + a.y * b.z - a.z * b.y,
          a.w * b.y - a.x * b.z + a.y * b.w + a.z * b.x, a.w * b.z + a.x * b.y - a.y * b.x + a.z * b.w};
}

inline Quat4 conj(const Quat4& q) { return {q.w, -q.x, -q.y, -q.z}; }

/// v' = q v q*, for a unit q (t = 2 q_v x v; v' = v + w t + q_v x t).
inline Vec3 rotate(const Quat4& q, const Vec3& v) {
  const double tx = 2.0 * (q.y * v.z() - q.z * v.y());
  const double ty = 2.0 * (q.z * v.x() - q.x * v.z());
  const double tz = 2.0 * (q.x * v.y() - q.y * v.x());
  return {v.x() + q.w * tx + (q.y * tz - q.z * ty), v.y() + q.w * ty + (q.z * tx - q.x * tz),
          v.z() + q.w * tz + (q.x * ty - q.y * tx)};
}

/// Inverse rotation: q* v q.
inline Vec3 rotateInv(const Quat4& q, const Vec3& v) { return rotate(conj(q), v); }

/// Brings a nearly unit quaternion back to unit norm with one Newton step (no square root); exact normalisation
/// when it has drifted far.
inline Quat4 renormalise(const Quat4& q) {
  const double n2 = q.w * q.w + q.x * q.x + q.y * q.y + q.z * q.z;
  const double k = std::abs(n2 - 1.0) < 1e-3 ? 1.5 - 0.5 * n2 : 1.0 / std::sqrt(n2);
  return {q.w * k, q.x * k, q.y * k, q.z * k};
}

inline Quat4 normalise(const Quat4& q) {
  const double n2 = q.w * q.w + q.x * q.x + q.y * q.y + q.z * q.z;
  const double k = 1.0 / std::sqrt(n2);
  return {q.w * k, q.x * k, q.y * k, q.z * k};
}

/// exp of a rotation vector (angle |v| about v/|v|); a series up to the 4th order for small angles.
inline Quat4 expRot(const Vec3& v) {
  const double t2 = 0.25 * v.squaredNorm();  // (angle / 2)^2
  if (t2 < 1e-3) {
    const double c = 1.0 - t2 * (0.5 - t2 * (1.0 / 24.0));
    const double s = 0.5 * (1.0 - t2 * (1.0 / 6.0 - t2 * (1.0 / 120.0)));  // sin(a/2) / a
    return {c, s * v.x(), s * v.y(), s * v.z()};
  }
  const double half = std::sqrt(t2);
  const double s = 0.5 * std::sin(half) / half;
  return {std::cos(half), s * v.x(), s * v.y(), s * v.z()};
}

/// atan2 with an absolute error below 2e-6 rad, from a minimax polynomial of atan on [0, 1].
inline double fastAtan2(double y, double x) {
  const double ax = std::abs(x), ay = std::abs(y);
  const double mx = ax > ay ? ax : ay;
  const double mn = ax > ay ? ay : ax;
  if (mx == 0.0) return 0.0;
  const double a = mn / mx;
  const double s = a * a;
  double r = ((((((-0.0040540580 * s + 0.0218612288) * s - 0.0559098861) * s + 0.0964200441) * s - 0.1390853351) * s +
               0.1994653599) * s - 0.3332985605) * s * a + a;
  if (ay > ax) r = 1.57079632679489662 - r;
  if (x < 0.0) r = 3.14159265358979324 - r;
  return y < 0.0 ? -r : r;
}

/// sin(x) for |x| <= pi/2 by its Taylor series to x^11 (error below 6e-8).
inline double fastSin(double x) {
  const double x2 = x * x;
  return x * (1.0 - x2 / 6.0 * (1.0 - x2 / 20.0 * (1.0 - x2 / 42.0 * (1.0 - x2 / 72.0 * (1.0 - x2 / 110.0)))));
}

/// atan2(y, x) for the small angles of a converged heading error: atan(r), r = y / x, by its series to r^5 when
/// |r| < 0.25 (error < 1e-5 rad); fastAtan2 otherwise.
inline double smallAtan2(double y, double x) {
  if (x > 0.0 && std::abs(y) < 0.25 * x) {
    const double r = y / x;
    const double r2 = r * r;
    return r * (1.0 - r2 * (1.0 / 3.0 - r2 * (1.0 / 5.0)));
  }
  return fastAtan2(y, x);
}

/// A second-order Butterworth low-pass in transposed direct form II, for a 3-vector. Coefficients b0..b2, a1, a2.
struct Biquad {
  double b0 = 1.0, b1 = 0.0, b2 = 0.0, a1 = 0.0, a2 = 0.0;

  /// Butterworth low-pass with cutoff `fc_hz` at sample interval `dt_s` (bilinear transform, pre-warped).
  static Biquad butterworth(double fc_hz, double dt_s) {
    const double k = std::tan(3.14159265358979324 * fc_hz * dt_s);
    const double r2 = 1.41421356237309505;
    const double n = 1.0 / (1.0 + r2 * k + k * k);
    Biquad f;
    f.b0 = k * k * n;
    f.b1 = 2.0 * f.b0;
    f.b2 = f.b0;
    f.a1 = 2.0 * (k * k - 1.0) * n;
    f.a2 = (1.0 - r2 * k + k * k) * n;
    return f;
  }
};

}  // namespace imucap::fusion::detail
