#pragma once
// Per-sample magnetic disturbance detection from the field's norm and dip angle against a reference, with
// hysteresis: a sample that leaves the entry band starts a disturbance at once; the disturbance ends only after the
// field has stayed inside the (narrower) exit band for a hold time.

#include "imucap/core/math.hpp"

namespace imucap::fusion {

struct MagDisturbanceParams {
  double sample_rate_hz = 100.0;                 ///< Hz
  double enter_norm_fraction = 0.10;             ///< disturbed when | |m| - ref | > this * ref ...
  double enter_dip_rad = degToRad(10.0);         ///< ... or | dip - ref dip | > this, rad
  double exit_norm_fraction = 0.06;              ///< undisturbed again only inside these bands ...
  double exit_dip_rad = degToRad(6.0);
  double hold_s = 0.5;                           ///< ... for this long, s
};

struct MagReference {
  double norm_uT = 0.0;  ///< field norm
  double dip_rad = 0.0;  ///< dip angle, positive when the field points below the horizon
};

struct MagDisturbanceState {
  bool disturbed = false;
  double inside_s = 0.0;  ///< time spent inside the exit band while disturbed
};

/// The field's norm and dip, from the field and the accelerometer (gravity up) in the same sensor frame.
MagReference measureField(const Vec3& mag_uT, const Vec3& acc_m_s2);

class MagDisturbanceDetector {
 public:
  MagDisturbanceDetector(const MagDisturbanceParams& params, const MagReference& reference);

  /// Classifies one sample; `acc_m_s2` gives the vertical (use a low-passed or estimated gravity in motion).
  /// Returns true while disturbed.
  bool update(const Vec3& mag_uT, const Vec3& acc_m_s2);

  bool disturbed() const { return state_.disturbed; }
  const MagReference& reference() const { return reference_; }
  const MagDisturbanceState& state() const { return state_; }
  void setState(const MagDisturbanceState& s) { state_ = s; }

 private:
  MagDisturbanceParams params_;
  MagReference reference_;
  double dt_s_;
  MagDisturbanceState state_;
};

}  // namespace imucap::fusion
