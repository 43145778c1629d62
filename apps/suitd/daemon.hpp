#pragma once
// imucap-suitd: the suit's daemon. The backend's sensors, read through the ICM-20948 driver, serve the host
// through the device side of the wire that the simulated suit uses too (libs/sim's SimulatedSuit with this
// daemon's FrameSource): it announces itself, accepts one claim, opens the control connection, streams data
// frames, reports battery, board temperature and every sensor's health, keeps the calibration blobs in a file
// written atomically, and after a lost session (Wi-Fi gone, the host restarted: 3 s of silence, or the host's
// connection closed) goes back to announcing and accepts the next claim.

#include "backend.hpp"
#include "config.hpp"
#include "driver_source.hpp"

#include "imucap/sim/simulated_suit.hpp"

#include <memory>

namespace imucap::suitd {

/// The board's readings from the configured sysfs files (each that is missing or unreadable is left empty).
sim::BoardReadings readBoard(const DaemonConfig& config);

class Daemon {
 public:
  /// Builds the backend the configuration names (fpga opens its UIO device; the tests pass their own backend).
  static Result<std::unique_ptr<Daemon>> create(DaemonConfig config, Logger log);
  static Result<std::unique_ptr<Daemon>> create(DaemonConfig config, std::unique_ptr<SensorBackend> backend,
                                                Logger log);
  ~Daemon();

  /// Opens the backend (initialises every sensor) and starts serving.
  Status start();
  void stop();

  const DaemonConfig& config() const { return *config_; }
  SensorBackend& backend() { return *backend_; }
  const DriverFrameSource& frames() const { return *source_; }
  std::uint16_t devicePort() const { return suit_ ? suit_->devicePort() : 0; }
  sim::SuitCounters counters() const { return suit_ ? suit_->counters() : sim::SuitCounters{}; }

 private:
  Daemon(std::unique_ptr<DaemonConfig> config, std::shared_ptr<const sim::MotionSource> motion,
         std::unique_ptr<SensorBackend> backend, Logger log);
  std::unique_ptr<DaemonConfig> config_;
  std::shared_ptr<const sim::MotionSource> motion_;
  std::unique_ptr<SensorBackend> backend_;
  std::shared_ptr<DriverFrameSource> source_;
  std::unique_ptr<sim::SimulatedSuit> suit_;
  Logger log_;
};

}  // namespace imucap::suitd
