#pragma once
// The emulated backend: one ICM-20948 emulator per sensor of the channel map, over an in-process bus, driven by the
// simulator's true motion (still, slow-rotation, or a body motion: builtin:NAME, FILE.bvh) as `imucap sim` is, with
// the configuration's faults switched on and off at their times. What the host then receives has been through the
// real driver: register setup, bursts, scaling checks and health.

#include "backend.hpp"
#include "config.hpp"

#include "imucap/icm20948_emu/emulator.hpp"
#include "imucap/sim/motion.hpp"

#include <memory>
#include <vector>

namespace imucap::suitd {

class EmulatedBackend final : public SensorBackend {
 public:
  /// `motion` drives every chip (channel c of the motion for the chip on wire channel c).
  EmulatedBackend(const DaemonConfig& config, std::shared_ptr<const sim::MotionSource> motion);
  ~EmulatedBackend() override;

  Status open(const Logger& log) override;
  void beginFrame(std::uint64_t device_time_us) override;
  std::span<SensorSlot> sensors() override { return slots_; }

  /// The emulated chip on a wire channel (tests inject faults here); nullptr when no sensor is on it.
  icm20948_emu::Icm20948Emulator* chip(std::uint8_t channel);

 private:
  struct Lane;
  const DaemonConfig& config_;
  std::shared_ptr<const sim::MotionSource> motion_;
  std::vector<std::unique_ptr<Lane>> lanes_;
  std::vector<SensorSlot> slots_;
  std::vector<bool> fault_active_;
  Logger log_;
};

/// The motion of the configuration's `motion` setting, or a message naming what is wrong.
Result<std::shared_ptr<const sim::MotionSource>> makeMotion(const DaemonConfig& config);

}  // namespace imucap::suitd
