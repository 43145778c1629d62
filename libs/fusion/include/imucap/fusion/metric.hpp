#pragma once
// The BROAD benchmark's orientation error metric (Laidig et al., Data 6(7), 2021), as pure math.
//
// For a scored sample, q_err = q_est * conj(q_ref), both mapping sensor -> ENU world. With q_err = (w, x, y, z):
//   total       = 2 acos(|w|)
//   heading     = 2 atan(|z / w|)
//   inclination = 2 acos(sqrt(w^2 + z^2))
// Each is an RMS over the scored samples of one trial. For 6-axis estimates one constant heading offset per trial
// (the circular mean of the signed heading error) is removed first.

#include "imucap/core/math.hpp"

#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

namespace imucap::fusion {

/// The three error angles of one sample, radians.
struct OrientationError {
  double total_rad = 0.0;
  double heading_rad = 0.0;
  double inclination_rad = 0.0;
};

/// The error of an estimate against a reference (both q_world_sensor).
OrientationError orientationError(const Quat& q_est, const Quat& q_ref);

/// The signed heading (rotation about world z) of q_est * conj(q_ref), radians in (-pi, pi].
double signedHeadingError(const Quat& q_est, const Quat& q_ref);

/// RMS errors over a trial, degrees.
struct TrialScore {
  double total_deg = 0.0;
  double heading_deg = 0.0;
  double inclination_deg = 0.0;
  std::size_t scored_samples = 0;
  /// The heading offset removed before scoring (6-axis), degrees; 0 when none was removed.
  double removed_heading_offset_deg = 0.0;
};

/// Scores `estimate` against `reference` over the samples where `scored[i]` is non-zero and the reference is finite.
/// `remove_heading_offset` removes the circular mean of the signed heading error first (6-axis estimates).
/// All spans must have the same length; a sample whose reference has a NaN component is skipped.
TrialScore scoreTrial(std::span<const Quat> estimate, std::span<const Quat> reference,
                      std::span<const std::uint8_t> scored, bool remove_heading_offset);

/// Reference quaternions may be NaN where the optical system lost track; Quat would turn those into the identity, so
/// references are passed with a validity mask instead. This overload takes raw (w, x, y, z) rows.
struct RawQuat {
  double w, x, y, z;
};
TrialScore scoreTrial(std::span<const Quat> estimate, std::span<const RawQuat> reference,
                      std::span<const std::uint8_t> scored, bool remove_heading_offset);

}  // namespace imucap::fusion
