#pragma once
// The magnetic field the suit's sensors sit in: the Earth's field, plus optional disturbances: simulated ferrous
// objects (point dipoles) and a field that changes across the room (a constant gradient, as near steel in a floor or
// a building's frame). World frame ENU (x east, y north, z up), metres, microtesla.

#include "imucap/core/math.hpp"

#include <vector>

namespace imucap::sim {

/// Earth's magnetic field. Defaults: a mid-latitude European site, 49 uT total, dip 64 deg (pointing down), no
/// declination (magnetic north = world y).
struct EarthFieldParams {
  double total_uT = 49.0;
  double dip_deg = 64.0;          ///< inclination below the horizontal
  double declination_deg = 0.0;   ///< magnetic north east of world north
};
/// The field in the ENU world frame, uT.
Vec3 earthField_uT(const EarthFieldParams& params);

/// A ferrous object (a radiator, a steel table leg, a loudspeaker) as a magnetic point dipole:
///   B(r) = mu0 / (4 pi) * (3 (m . u) u - m) / |r|^3,  r = p - position, u = r / |r|,  mu0 / (4 pi) = 0.1 uT m^3 / (A m^2).
/// A moment of 1 A m^2 adds about 7 uT at 30 cm on its axis, 0.2 uT at 1 m. Closer than `core_radius_m` the field
/// is that at core_radius_m along the same direction (no singularity inside the object).
struct MagneticDipole {
  Vec3 position_m = Vec3::Zero();
  Vec3 moment_A_m2 = Vec3(0.0, 0.0, 1.0);
  double core_radius_m = 0.05;
};

struct MagneticEnvironment {
  EarthFieldParams earth;
  std::vector<MagneticDipole> dipoles;  ///< empty: the Earth's field alone, the same everywhere
  /// A constant gradient: the field at p adds gradient_uT_per_m * (p - gradient_origin_m). A field without
  /// sources where it is measured has a symmetric, traceless gradient (horizontalGradient() makes one).
  Mat3 gradient_uT_per_m = Mat3::Zero();
  Vec3 gradient_origin_m = Vec3::Zero();
  /// The dipoles and the gradient act from this motion time on (0: always): a performer who calibrated in a clean
  /// spot and met the disturbances afterwards, on a motion that stays in one place.
  double disturbed_from_s = 0.0;
};

/// A gradient under which the horizontal field changes by `percent_per_m` % of the Earth's total field per metre of
/// horizontal distance, in whichever direction one moves: (s / sqrt 2) [[1, 1, 0], [1, -1, 0], [0, 0, 0]] with
/// s = percent_per_m / 100 * total_uT (symmetric and traceless). The change turns the field's horizontal direction
/// for every direction of travel, so two segments a few tens of centimetres apart read different headings (20 % per
/// metre in a 49 uT field with a 21 uT horizontal part: up to 5 deg between two points 20 cm apart, 17 deg at 70 cm).
Mat3 horizontalGradient(double percent_per_m, const EarthFieldParams& earth);

/// The field of one dipole at `position_m`, uT.
Vec3 dipoleField_uT(const MagneticDipole& dipole, const Vec3& position_m);
/// The total field at `position_m` at motion time `t_s` (Earth, plus every dipole and the gradient from
/// disturbed_from_s on), uT.
Vec3 magneticField_uT(const MagneticEnvironment& environment, const Vec3& position_m, double t_s = 0.0);

}  // namespace imucap::sim
