#pragma once
// PaperFilter: the suit's original orientation scheme, kept as the baseline.
//
// Per sample: roll and pitch from the accelerometer, a tilt-compensated heading from the magnetometer, both turned
// into one quaternion q_am; the gyroscope integrated into q_gyr; both normalised and blended by slerp:
//   q = slerp(q_gyr, q_am, alpha),  alpha = 1 - exp(-dt / blend_time_constant_s).
// The formula slips of the original write-up and how they were corrected are listed in docs/fusion.md and in
// paper_filter.cpp.

#include "imucap/core/math.hpp"
#include "imucap/fusion/sample.hpp"

namespace imucap::fusion {

struct PaperFilterParams {
  /// Sample rate, Hz (default 285.714, BROAD; the suit runs at 100..200 Hz).
  double sample_rate_hz = 285.714;
  /// Time constant of the slerp blend towards the accelerometer/magnetometer quaternion, s (default 1.0).
  double blend_time_constant_s = 1.0;
};

struct PaperFilterCoefficients {
  double dt_s = 0.0;
  double alpha = 0.0;  ///< slerp weight of q_am per sample, 1 - exp(-dt / tau)
  static PaperFilterCoefficients from(const PaperFilterParams& p);
};

struct PaperFilterState {
  Quat q_world_sensor;
  bool initialised = false;
};

class PaperFilter {
 public:
  explicit PaperFilter(const PaperFilterParams& params = {});

  /// 9-axis update.
  void update(const ImuSample& s);
  /// 6-axis update (the heading then comes from the gyroscope only).
  void update6D(const Vec3& gyr_rad_s, const Vec3& acc_m_s2);

  const Quat& orientation() const { return state_.q_world_sensor; }
  const PaperFilterState& state() const { return state_; }
  void setState(const PaperFilterState& s) { state_ = s; }
  void reset() { state_ = {}; }

  /// The accelerometer/magnetometer quaternion of the scheme (sensor -> ENU). `use_mag` false gives heading 0.
  static Quat accMagQuat(const Vec3& acc, const Vec3& mag, bool use_mag);

 private:
  void step(const Vec3& gyr, const Quat& q_am, bool heading_from_am);

  PaperFilterParams params_;
  PaperFilterCoefficients coeffs_;
  PaperFilterState state_;
};

}  // namespace imucap::fusion
