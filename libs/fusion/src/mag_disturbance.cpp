#include "imucap/fusion/mag_disturbance.hpp"

#include <algorithm>
#include <cmath>

namespace imucap::fusion {

MagReference measureField(const Vec3& mag_uT, const Vec3& acc_m_s2) {
  MagReference r;
  r.norm_uT = mag_uT.norm();
  const double an = acc_m_s2.norm();
  if (r.norm_uT > 0.0 && an > 0.0) {
    // The accelerometer reads +g upwards, so the downward component of the field is -m . a / |a|.
    const double down = -mag_uT.dot(acc_m_s2) / (an * r.norm_uT);
    r.dip_rad = std::asin(std::clamp(down, -1.0, 1.0));
  }
  return r;
}

MagDisturbanceDetector::MagDisturbanceDetector(const MagDisturbanceParams& params, const MagReference& reference)
    : params_(params), reference_(reference), dt_s_(1.0 / params.sample_rate_hz) {}

bool MagDisturbanceDetector::update(const Vec3& mag_uT, const Vec3& acc_m_s2) {
  const MagReference now = measureField(mag_uT, acc_m_s2);
  const double dn = std::abs(now.norm_uT - reference_.norm_uT) / reference_.norm_uT;
  const double dd = std::abs(now.dip_rad - reference_.dip_rad);
  if (!state_.disturbed) {
    if (dn > params_.enter_norm_fraction || dd > params_.enter_dip_rad) {
      state_.disturbed = true;
      state_.inside_s = 0.0;
    }
  } else if (dn < params_.exit_norm_fraction && dd < params_.exit_dip_rad) {
    state_.inside_s += dt_s_;
    if (state_.inside_s >= params_.hold_s) state_.disturbed = false;
  } else {
    state_.inside_s = 0.0;
  }
  return state_.disturbed;
}

}  // namespace imucap::fusion
