#include "imucap/sim/magnetic_field.hpp"

#include <algorithm>
#include <cmath>

namespace imucap::sim {
namespace {

/// mu0 / (4 pi) in uT m^3 / (A m^2): 1e-7 T m / A = 0.1 uT m^3 per A m^2.
constexpr double kMu0Over4Pi_uT_m3_per_A_m2 = 0.1;

}  // namespace

Vec3 earthField_uT(const EarthFieldParams& params) {
  const double dip = degToRad(params.dip_deg);
  const double decl = degToRad(params.declination_deg);
  const double horizontal = params.total_uT * std::cos(dip);
  // ENU: north is +y, east is +x, down is -z.
  return {horizontal * std::sin(decl), horizontal * std::cos(decl), -params.total_uT * std::sin(dip)};
}

Vec3 dipoleField_uT(const MagneticDipole& dipole, const Vec3& position_m) {
  Vec3 r = position_m - dipole.position_m;
  double distance = r.norm();
  const double core = std::max(dipole.core_radius_m, 1e-3);
  if (distance < 1e-9) {
    r = Vec3::UnitZ();
    distance = 1.0;
  }
  const Vec3 u = r / distance;
  distance = std::max(distance, core);
  const Vec3& m = dipole.moment_A_m2;
  return kMu0Over4Pi_uT_m3_per_A_m2 * (3.0 * m.dot(u) * u - m) / (distance * distance * distance);
}

Mat3 horizontalGradient(double percent_per_m, const EarthFieldParams& earth) {
  const double s = percent_per_m / 100.0 * earth.total_uT / std::sqrt(2.0);
  Mat3 g = Mat3::Zero();
  g(0, 0) = s;
  g(0, 1) = s;
  g(1, 0) = s;
  g(1, 1) = -s;
  return g;
}

Vec3 magneticField_uT(const MagneticEnvironment& environment, const Vec3& position_m, double t_s) {
  Vec3 b = earthField_uT(environment.earth);
  if (t_s < environment.disturbed_from_s) return b;
  b += environment.gradient_uT_per_m * (position_m - environment.gradient_origin_m);
  for (const MagneticDipole& d : environment.dipoles) b += dipoleField_uT(d, position_m);
  return b;
}

}  // namespace imucap::sim
