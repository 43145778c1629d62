#pragma once
// The daemon's frames: every sensor of the backend read through its driver at each sampling instant, its raw
// registers put on the wire as they came (the AK09916's axes, as the host expects), its health mapped to the
// wire's NodeHealth for the Status of that channel alone (Ok -> Ok, OutOfRange -> Saturated, Missing ->
// NotResponding, the others -> Fault); each change of a sensor's health is logged with the driver's reason.
// build() allocates nothing while the health stays the same (the log line of a change formats a string).

#include "backend.hpp"

#include "imucap/sim/frame_source.hpp"

#include <array>
#include <mutex>

namespace imucap::suitd {

protocol::NodeHealth wireHealth(icm20948::HealthState state);

class DriverFrameSource final : public sim::FrameSource {
 public:
  DriverFrameSource(SensorBackend& backend, Logger log);

  void restart() override;
  void build(std::uint64_t device_time_us, std::uint64_t present_mask, double rate_hz,
             protocol::DataFrame& frame) override;
  std::uint64_t takeSaturatedMask() override;
  protocol::NodeHealth health(std::size_t channel) const override {
    const std::lock_guard<std::mutex> lock(health_mutex_);
    return health_[channel];
  }

  /// The driver's health of a channel's sensor (Missing for a channel without one). Safe from any thread (build()
  /// runs on the suit's).
  icm20948::Health sensorHealth(std::size_t channel) const {
    const std::lock_guard<std::mutex> lock(health_mutex_);
    return sensor_health_[channel];
  }
  std::uint64_t framesBuilt() const { return frames_; }

 private:
  SensorBackend& backend_;
  Logger log_;
  icm20948::Sample sample_;
  /// Guards health_ and sensor_health_: build() changes them (only when a sensor's health changes), other threads
  /// read them.
  mutable std::mutex health_mutex_;
  std::array<protocol::NodeHealth, protocol::kChannelCount> health_{};
  std::array<icm20948::Health, protocol::kChannelCount> sensor_health_{};
  std::array<std::array<std::int16_t, 3>, protocol::kChannelCount> last_mag_{};
  std::uint64_t saturated_ = 0;
  std::uint64_t frames_ = 0;
};

}  // namespace imucap::suitd
