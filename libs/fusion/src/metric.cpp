#include "imucap/fusion/metric.hpp"

#include <algorithm>
#include <cmath>

namespace imucap::fusion {
namespace {

struct ErrQuat {
  double w, x, y, z;
};

// q_est * conj(q_ref) on raw components (Hamilton product).
ErrQuat errorQuat(const Quat& e, const RawQuat& r) {
  const double rw = r.w, rx = -r.x, ry = -r.y, rz = -r.z;
  return {e.w() * rw - e.x() * rx - e.y() * ry - e.z() * rz,
          e.w() * rx + e.x() * rw + e.y() * rz - e.z() * ry,
          e.w() * ry - e.x() * rz + e.y() * rw + e.z() * rx,
          e.w() * rz + e.x() * ry - e.y() * rx + e.z() * rw};
}

ErrQuat normalised(ErrQuat q) {
  const double n = std::sqrt(q.w * q.w + q.x * q.x + q.y * q.y + q.z * q.z);
  return {q.w / n, q.x / n, q.y / n, q.z / n};
}

OrientationError errorOf(const ErrQuat& qe) {
  const double aw = std::min(1.0, std::abs(qe.w));
  OrientationError out;
  out.total_rad = 2.0 * std::acos(aw);
  // 2 atan(|z/w|), written with atan2 so that w = 0 gives pi instead of a division by zero.
  out.heading_rad = 2.0 * std::atan2(std::abs(qe.z), std::abs(qe.w));
  out.inclination_rad = 2.0 * std::acos(std::min(1.0, std::sqrt(qe.w * qe.w + qe.z * qe.z)));
  return out;
}

bool finite(const RawQuat& r) {
  return std::isfinite(r.w) && std::isfinite(r.x) && std::isfinite(r.y) && std::isfinite(r.z) &&
         (r.w * r.w + r.x * r.x + r.y * r.y + r.z * r.z) > 1e-12;
}

RawQuat unit(const RawQuat& r) {
  const double n = std::sqrt(r.w * r.w + r.x * r.x + r.y * r.y + r.z * r.z);
  return {r.w / n, r.x / n, r.y / n, r.z / n};
}

RawQuat raw(const Quat& q) { return {q.w(), q.x(), q.y(), q.z()}; }

}  // namespace

OrientationError orientationError(const Quat& q_est, const Quat& q_ref) {
  return errorOf(normalised(errorQuat(q_est, raw(q_ref))));
}

double signedHeadingError(const Quat& q_est, const Quat& q_ref) {
  const ErrQuat qe = errorQuat(q_est, raw(q_ref));
  double h = 2.0 * std::atan2(qe.z, qe.w);
  if (h > kPi) h -= 2.0 * kPi;
  if (h <= -kPi) h += 2.0 * kPi;
  return h;
}

TrialScore scoreTrial(std::span<const Quat> estimate, std::span<const RawQuat> reference,
                      std::span<const std::uint8_t> scored, bool remove_heading_offset) {
  TrialScore score;
  const std::size_t n = std::min({estimate.size(), reference.size(), scored.size()});
  auto use = [&](std::size_t i) { return scored[i] != 0 && finite(reference[i]); };

  Quat correction;  // identity unless a heading offset is removed
  if (remove_heading_offset) {
    double s = 0.0, c = 0.0;
    for (std::size_t i = 0; i < n; ++i) {
      if (!use(i)) continue;
      const ErrQuat qe = errorQuat(estimate[i], unit(reference[i]));
      const double h = 2.0 * std::atan2(qe.z, qe.w);
      s += std::sin(h);
      c += std::cos(h);
    }
    const double mean = std::atan2(s, c);
    score.removed_heading_offset_deg = radToDeg(mean);
    correction = Quat::fromAxisAngle(Vec3::UnitZ(), -mean);
  }

  double st = 0.0, sh = 0.0, si = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    if (!use(i)) continue;
    const Quat est = remove_heading_offset ? correction * estimate[i] : estimate[i];
    const OrientationError e = errorOf(normalised(errorQuat(est, unit(reference[i]))));
    st += e.total_rad * e.total_rad;
    sh += e.heading_rad * e.heading_rad;
    si += e.inclination_rad * e.inclination_rad;
    ++score.scored_samples;
  }
  if (score.scored_samples > 0) {
    const double k = 1.0 / static_cast<double>(score.scored_samples);
    score.total_deg = radToDeg(std::sqrt(st * k));
    score.heading_deg = radToDeg(std::sqrt(sh * k));
    score.inclination_deg = radToDeg(std::sqrt(si * k));
  }
  return score;
}

TrialScore scoreTrial(std::span<const Quat> estimate, std::span<const Quat> reference,
                      std::span<const std::uint8_t> scored, bool remove_heading_offset) {
  std::vector<RawQuat> raw_ref;
  raw_ref.reserve(reference.size());
  for (const Quat& q : reference) raw_ref.push_back(raw(q));
  return scoreTrial(estimate, std::span<const RawQuat>(raw_ref), scored, remove_heading_offset);
}

}  // namespace imucap::fusion
