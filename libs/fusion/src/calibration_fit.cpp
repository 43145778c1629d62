#include "imucap/fusion/calibration_fit.hpp"

#include <Eigen/Dense>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <string>

namespace imucap::fusion {
namespace {

std::string fmt2(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.3g", v);
  return buf;
}

/// Relative standard deviation of the norms of `v` (optionally transformed).
template <typename F>
double relativeNormSpread(std::span<const Vec3> v, F transform) {
  double s = 0.0, s2 = 0.0;
  for (const Vec3& x : v) {
    const double n = transform(x).norm();
    s += n;
    s2 += n * n;
  }
  const double k = 1.0 / static_cast<double>(v.size());
  const double mean = s * k;
  return mean > 0.0 ? std::sqrt(std::max(0.0, s2 * k - mean * mean)) / mean : 0.0;
}

}  // namespace

Result<GyroBiasResult> estimateGyroBias(std::span<const ImuSample> samples, const GyroBiasParams& p) {
  const auto window = static_cast<std::size_t>(std::max(2.0, std::round(p.window_s * p.sample_rate_hz)));
  Vec3 sum = Vec3::Zero();
  std::size_t used = 0;
  for (std::size_t start = 0; start + window <= samples.size(); start += window) {
    Vec3 g = Vec3::Zero(), g2 = Vec3::Zero(), a = Vec3::Zero(), a2 = Vec3::Zero();
    for (std::size_t i = start; i < start + window; ++i) {
      g += samples[i].gyr_rad_s;
      g2 += samples[i].gyr_rad_s.cwiseAbs2();
      a += samples[i].acc_m_s2;
      a2 += samples[i].acc_m_s2.cwiseAbs2();
    }
    const double k = 1.0 / static_cast<double>(window);
    const Vec3 gm = g * k, am = a * k;
    const Vec3 gstd = (g2 * k - gm.cwiseAbs2()).cwiseMax(0.0).cwiseSqrt();
    const Vec3 astd = (a2 * k - am.cwiseAbs2()).cwiseMax(0.0).cwiseSqrt();
    if (gstd.maxCoeff() < p.max_gyr_std_rad_s && astd.maxCoeff() < p.max_acc_std_m_s2 &&
        gm.cwiseAbs().maxCoeff() < p.max_gyr_mean_rad_s) {
      sum += g;
      used += window;
    }
  }
  GyroBiasResult r;
  r.rest_s = static_cast<double>(used) / p.sample_rate_hz;
  if (used == 0 || r.rest_s < p.min_rest_s) {
    return makeError(ErrorCode::NotFound, "gyroscope bias: only " + fmt2(r.rest_s) + " s of rest found, need " +
                                              fmt2(p.min_rest_s) + " s; keep the sensor still");
  }
  r.bias_rad_s = sum / static_cast<double>(used);
  return r;
}

double sphereCoverage(std::span<const Vec3> v) {
  std::array<bool, 54> hit{};
  for (const Vec3& x : v) {
    const double n = x.norm();
    if (!(n > 0.0)) continue;
    const Vec3 d = x / n;
    Eigen::Index axis = 0;
    d.cwiseAbs().maxCoeff(&axis);
    const int face = 2 * static_cast<int>(axis) + (d[axis] < 0.0 ? 1 : 0);
    const double m = std::abs(d[axis]);
    const double u = d[(axis + 1) % 3] / m, w = d[(axis + 2) % 3] / m;  // both in [-1, 1]
    auto cell = [](double t) { return std::clamp(static_cast<int>((t + 1.0) * 1.5), 0, 2); };
    hit[static_cast<std::size_t>(face * 9 + cell(u) * 3 + cell(w))] = true;
  }
  return static_cast<double>(std::count(hit.begin(), hit.end(), true)) / 54.0;
}

Result<MagFit> fitMagnetometer(std::span<const Vec3> mag, const MagFitParams& p) {
  if (mag.size() < std::max<std::size_t>(p.min_samples, 9)) {
    return makeError(ErrorCode::InvalidArgument, "magnetometer fit: " + std::to_string(mag.size()) +
                                                     " samples, need at least " + std::to_string(p.min_samples));
  }
  // Centre and scale the data first so that the normal equations are well conditioned.
  Vec3 mean = Vec3::Zero();
  for (const Vec3& m : mag) {
    if (!m.allFinite()) return makeError(ErrorCode::InvalidArgument, "magnetometer fit: non-finite sample");
    mean += m;
  }
  mean /= static_cast<double>(mag.size());
  double scale = 0.0;
  for (const Vec3& m : mag) scale += (m - mean).squaredNorm();
  scale = std::sqrt(scale / static_cast<double>(mag.size()));
  if (!(scale > 0.0)) return makeError(ErrorCode::InvalidArgument, "magnetometer fit: all samples are equal");

  // Rows [x^2, y^2, z^2, 2yz, 2xz, 2xy, 2x, 2y, 2z] . theta = 1.
  Eigen::Matrix<double, 9, 9> ata = Eigen::Matrix<double, 9, 9>::Zero();
  Eigen::Matrix<double, 9, 1> atb = Eigen::Matrix<double, 9, 1>::Zero();
  for (const Vec3& m : mag) {
    const Vec3 x = (m - mean) / scale;
    Eigen::Matrix<double, 9, 1> row;
    row << x.x() * x.x(), x.y() * x.y(), x.z() * x.z(), 2 * x.y() * x.z(), 2 * x.x() * x.z(), 2 * x.x() * x.y(),
        2 * x.x(), 2 * x.y(), 2 * x.z();
    ata.noalias() += row * row.transpose();
    atb += row;
  }
  const Eigen::Matrix<double, 9, 1> th = ata.ldlt().solve(atb);
  Mat3 a;
  a << th[0], th[5], th[4], th[5], th[1], th[3], th[4], th[3], th[2];
  const Vec3 b(th[6], th[7], th[8]);
  Eigen::SelfAdjointEigenSolver<Mat3> eig_a(a);
  if (eig_a.info() != Eigen::Success || eig_a.eigenvalues().minCoeff() <= 0.0) {
    return makeError(ErrorCode::InvalidArgument,
                     "magnetometer fit: the data is not on an ellipsoid (rotate the sensor through more orientations)");
  }
  // x^T A x + 2 b^T x = 1  <=>  (x - o)^T A (x - o) = 1 + o^T A o with o = -A^-1 b.
  const Vec3 o = -a.ldlt().solve(b);
  const double k = 1.0 + o.dot(a * o);
  if (!(k > 0.0)) return makeError(ErrorCode::InvalidArgument, "magnetometer fit: degenerate ellipsoid");
  const Mat3 m_unit = a / k;  // (x - o)^T M (x - o) = 1 in scaled units
  Eigen::SelfAdjointEigenSolver<Mat3> eig(m_unit);
  const Vec3 ev = eig.eigenvalues();
  // Back to uT: raw = mean + scale x, so the unit-sphere map is sqrt(M) / scale applied to (raw - offset).
  MagFit fit;
  fit.offset_uT = mean + scale * o;
  const Mat3 sqrt_m = eig.eigenvectors() * ev.cwiseSqrt().asDiagonal() * eig.eigenvectors().transpose();
  // Default radius: the geometric mean radius of the ellipsoid, so that the map preserves volume.
  const double radius = p.field_norm_uT > 0.0 ? p.field_norm_uT : scale * std::pow(ev.prod(), -1.0 / 6.0);
  fit.matrix = sqrt_m * (radius / scale);
  fit.field_norm_uT = radius;

  double r2 = 0.0;
  std::vector<Vec3> calibrated;
  calibrated.reserve(mag.size());
  for (const Vec3& m : mag) {
    const Vec3 c = fit.matrix * (m - fit.offset_uT);
    const double e = c.norm() / radius - 1.0;
    r2 += e * e;
    calibrated.push_back(c);
  }
  fit.residual = std::sqrt(r2 / static_cast<double>(mag.size()));
  fit.coverage = sphereCoverage(calibrated);
  fit.raw_norm_spread = relativeNormSpread(mag, [](const Vec3& x) { return x; });
  fit.fit_norm_spread = relativeNormSpread(std::span<const Vec3>(calibrated), [](const Vec3& x) { return x; });
  if (fit.coverage < p.min_coverage) {
    return makeError(ErrorCode::InvalidArgument,
                     "magnetometer fit refused: the data covers " + fmt2(100.0 * fit.coverage) +
                         "% of the orientations, need " + fmt2(100.0 * p.min_coverage) +
                         "%; turn the sensor through all directions (figure eights) and try again");
  }
  if (fit.residual > p.max_residual) {
    return makeError(ErrorCode::InvalidArgument, "magnetometer fit refused: residual " + fmt2(100.0 * fit.residual) +
                                                     "% of the field norm, allowed " + fmt2(100.0 * p.max_residual) +
                                                     "% (a magnetic disturbance during calibration?)");
  }
  return fit;
}

Result<AccFit> fitAccelerometer(std::span<const Vec3> poses, double g) {
  if (poses.size() < 6) {
    return makeError(ErrorCode::InvalidArgument,
                     "accelerometer fit: " + std::to_string(poses.size()) + " poses, need at least 6");
  }
  // Axis-aligned ellipsoid: a x^2 + b y^2 + c z^2 + 2 d x + 2 e y + 2 f z = 1.
  Eigen::Matrix<double, 6, 6> ata = Eigen::Matrix<double, 6, 6>::Zero();
  Eigen::Matrix<double, 6, 1> atb = Eigen::Matrix<double, 6, 1>::Zero();
  for (const Vec3& v : poses) {
    const Vec3 x = v / g;
    Eigen::Matrix<double, 6, 1> row;
    row << x.x() * x.x(), x.y() * x.y(), x.z() * x.z(), 2 * x.x(), 2 * x.y(), 2 * x.z();
    ata.noalias() += row * row.transpose();
    atb += row;
  }
  Eigen::FullPivLU<Eigen::Matrix<double, 6, 6>> lu(ata);
  if (lu.rank() < 6) {
    return makeError(ErrorCode::InvalidArgument,
                     "accelerometer fit: the poses do not determine bias and scale (point each axis up and down)");
  }
  const Eigen::Matrix<double, 6, 1> th = lu.solve(atb);
  const Vec3 diag(th[0], th[1], th[2]);
  if (diag.minCoeff() <= 0.0) return makeError(ErrorCode::InvalidArgument, "accelerometer fit: degenerate poses");
  const Vec3 o = -Vec3(th[3], th[4], th[5]).cwiseQuotient(diag);
  const double k = 1.0 + (o.cwiseAbs2().cwiseProduct(diag)).sum();
  if (!(k > 0.0)) return makeError(ErrorCode::InvalidArgument, "accelerometer fit: degenerate poses");
  AccFit fit;
  fit.bias_m_s2 = o * g;
  fit.scale = (diag / k).cwiseSqrt();
  double r2 = 0.0;
  for (const Vec3& v : poses) {
    const double e = (v - fit.bias_m_s2).cwiseProduct(fit.scale).norm() - g;
    r2 += e * e;
  }
  fit.residual_m_s2 = std::sqrt(r2 / static_cast<double>(poses.size()));
  return fit;
}

}  // namespace imucap::fusion
