#pragma once
// The simulated performer's clock in `imucap demo`: the motion's time from the suit's device time. The performer
// stands at the motion's first instant until start(), and can be held in a still pose (holdAt) until release():
// so the performer waits in the T-pose for the host's calibration step there however late the step began (a
// loaded machine, a step started again by a recording), as a person waits for the software to say "done".
//
// The suit's thread reads the clock (sampleAll, once per frame, in increasing device time); the demo's status
// thread holds and releases it. A release goes on from the held instant at the newest device time the suit has
// sampled, so the motion stays continuous.
//
// The motion advances by one sample period per sample: when the suit falls behind its schedule and skips sampling
// instants (a starved machine; the device time then jumps between two frames with consecutive sequence numbers),
// the performer waits through them. The host sees the jump in the device time and holds each sensor's rate over
// the missed instants, which is exact for a steady turn only: during the magnetometer moves a stretch of skipped
// instants would still leave the filters a little off, and the calibration and alignment built on them worse.

#include "imucap/sim/motion.hpp"

#include <algorithm>
#include <limits>
#include <memory>
#include <mutex>
#include <span>

namespace imucap::app {

class PerformerClock final : public sim::MotionSource {
 public:
  /// Motion time while the performance has not started: inside the first still pose, clear of t = 0's
  /// differences.
  static constexpr double kFirstInstant_s = 0.01;

  /// `sample_period_s`: the suit's sampling period (1 / rate).
  PerformerClock(std::shared_ptr<const sim::MotionSource> motion, double sample_period_s)
      : motion_(std::move(motion)), period_s_(sample_period_s) {}

  /// Motion time 0 is device time `device_s`.
  void start(double device_s) {
    const std::lock_guard lock(mutex_);
    start_s_ = device_s;
  }
  bool started() const {
    const std::lock_guard lock(mutex_);
    return start_s_ < kNever;
  }
  /// The motion time of device time `device_s` (as the clock runs now).
  double motionTime(double device_s) const {
    const std::lock_guard lock(mutex_);
    return motionTimeLocked(device_s);
  }
  /// The motion time of the suit's newest sample (where the performer is now; the host's frames lag behind it).
  double motionTimeNow() const {
    const std::lock_guard lock(mutex_);
    return last_device_s_ > -kNever ? motionTimeLocked(last_device_s_) : kFirstInstant_s;
  }
  /// Holds the performer at motion time `motion_s` once it gets there (it must be a still instant of the
  /// motion), until release(). False, and no hold, when the suit has sampled beyond it already.
  bool holdAt(double motion_s) {
    const std::lock_guard lock(mutex_);
    if (last_device_s_ > -kNever && motionTimeLocked(last_device_s_) > motion_s) return false;
    hold_s_ = motion_s;
    return true;
  }
  /// Device time the performer waited through skipped sampling instants, seconds.
  double skipped_s() const {
    const std::lock_guard lock(mutex_);
    return skipped_s_;
  }
  /// True while a hold is set (reached or not).
  bool holding() const {
    const std::lock_guard lock(mutex_);
    return hold_s_ < kNever;
  }
  /// The motion goes on from where it is held (or would have been, if the hold was not reached yet).
  void release() {
    const std::lock_guard lock(mutex_);
    if (hold_s_ >= kNever) return;
    if (last_device_s_ > -kNever && start_s_ < kNever) start_s_ = last_device_s_ - motionTimeLocked(last_device_s_);
    hold_s_ = kNever;
  }

  sim::SensorKinematics kinematics(std::size_t channel, double t_s) const override {
    return motion_->kinematics(channel, sampledAt(t_s));
  }
  void sampleAll(double t_s, std::span<sim::SensorKinematics> out) const override {
    motion_->sampleAll(sampledAt(t_s), out);
  }

 private:
  static constexpr double kNever = std::numeric_limits<double>::infinity();

  double motionTimeLocked(double device_s) const {
    if (start_s_ >= kNever) return kFirstInstant_s;
    return std::max(std::min(device_s - start_s_, hold_s_), kFirstInstant_s);
  }
  /// The suit samples at device time t_s: its motion time, and t_s noted as the newest sampled. A step of more
  /// than 1.5 periods since the last sample skipped instants: the motion moves on by one period only.
  double sampledAt(double t_s) const {
    const std::lock_guard lock(mutex_);
    if (last_device_s_ > -kNever && start_s_ < kNever) {
      const double step_s = t_s - last_device_s_;
      if (step_s > 1.5 * period_s_) {
        start_s_ += step_s - period_s_;
        skipped_s_ += step_s - period_s_;
      }
    }
    last_device_s_ = std::max(last_device_s_, t_s);
    return motionTimeLocked(t_s);
  }

  std::shared_ptr<const sim::MotionSource> motion_;
  double period_s_;
  mutable std::mutex mutex_;
  mutable double start_s_ = kNever;   ///< device time of motion time 0 (later by every skipped stretch)
  double hold_s_ = kNever;    ///< the motion time the performer stops at
  mutable double last_device_s_ = -kNever;  ///< the newest device time the suit sampled
  mutable double skipped_s_ = 0.0;
};

}  // namespace imucap::app
