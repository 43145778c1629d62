#pragma once
// The suit's frame builder: samples the motion source at one instant and turns every present channel's truth into
// raw registers through its own ICM-20948 model. The network stream (SimulatedSuit) builds its frames with it, and
// in-process users (the evaluation, tests) get the very same frames without sockets:
//
//   FrameGenerator gen(params);                        // params.motion_source: e.g. a BodyMotion
//   for (std::uint32_t k = 0; ...; ++k) {
//     gen.build(k * 5000, params.fitted_mask, 200.0, frame);   // 200 Hz, device time in microseconds
//     frame.sequence = k;  // the session id and sequence number are the caller's
//   }
//
// Calls must come in increasing device time (the sensor models integrate their bias walk over the steps).

#include "imucap/protocol/messages.hpp"
#include "imucap/sim/frame_source.hpp"
#include "imucap/sim/motion.hpp"
#include "imucap/sim/sensor_model.hpp"
#include "imucap/sim/simulated_suit.hpp"

#include <array>
#include <cstdint>
#include <memory>
#include <vector>

namespace imucap::sim {

class FrameGenerator final : public FrameSource {
 public:
  /// Uses params.motion_source (else the simple motion of params.motion), params.sensor with params.ranges,
  /// params.seed (sensor errors and noise per channel) and params.mag_rate_hz.
  explicit FrameGenerator(const SuitParams& params);

  /// Fills `frame` with the sample taken at `device_time_us`: device_time_us, presence_mask = present_mask,
  /// mag_new_mask and every channel's record (zero for absent channels). session_id and sequence are left alone.
  /// `rate_hz` is the output data rate (it sets the noise bandwidth).
  void build(std::uint64_t device_time_us, std::uint64_t present_mask, double rate_hz,
             protocol::DataFrame& frame) override;

  /// The magnetometer schedule starts again: the next frame carries a new magnetometer sample (stream start).
  void restartMagSchedule() { next_mag_us_ = 0; mag_started_ = false; }
  void restart() override { restartMagSchedule(); }
  /// Channels whose reading saturated since the previous call.
  std::uint64_t takeSaturatedMask() override;

  const MotionSource& motion() const { return *motion_; }
  std::shared_ptr<const MotionSource> motionSource() const { return motion_; }
  /// The sensor model of a channel (its drawn errors, its bias right now).
  const Icm20948Model& sensor(std::size_t channel) const { return sensors_[channel]; }
  /// The kinematics of the last built frame, per channel.
  const std::array<SensorKinematics, protocol::kChannelCount>& lastKinematics() const { return kinematics_; }

 private:
  std::shared_ptr<const MotionSource> motion_;
  std::vector<Icm20948Model> sensors_;
  std::array<SensorKinematics, protocol::kChannelCount> kinematics_{};
  std::uint64_t mag_period_us_ = 10'000;
  std::uint64_t next_mag_us_ = 0;
  bool mag_started_ = false;
  std::uint64_t has_mag_mask_ = 0;
  std::uint64_t saturated_mask_ = 0;
};

}  // namespace imucap::sim
