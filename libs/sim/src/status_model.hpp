#pragma once
// The embedded unit's housekeeping for Status: battery (percent and voltage), board temperature and Wi-Fi RSSI.
// The battery drains linearly in time, faster while streaming; the board warms towards a higher temperature while
// streaming (first order); the RSSI jitters around a mean. Seeded, so runs repeat.

#include "imucap/core/time.hpp"

#include <cstdint>
#include <optional>
#include <random>

namespace imucap::sim {

struct StatusModelParams {
  double start_percent = 95.0;
  double idle_drain_percent_per_h = 6.0;
  double streaming_drain_percent_per_h = 18.0;
  double board_idle_degC = 33.0;
  double board_streaming_degC = 39.0;
  double board_time_constant_s = 300.0;
  double rssi_mean_dbm = -48.0;
  int rssi_jitter_dbm = 3;  ///< uniform in [-jitter, jitter] per report
};

/// Li-ion open-circuit voltage for a state of charge in percent (piecewise linear), mV.
std::uint16_t batteryMillivolts(double percent);

class StatusModel {
 public:
  StatusModel(const StatusModelParams& params, std::uint64_t seed);

  /// Integrates drain and warming from the previous call to `now`; `streaming` is the state over that interval.
  void advance(SteadyTime now, bool streaming);

  std::uint8_t batteryPercent() const;
  std::uint16_t batteryMv() const { return batteryMillivolts(percent_); }
  std::int16_t boardTempCdeg() const;
  /// A new RSSI reading (draws from the RNG).
  std::int8_t rssiDbm();

 private:
  StatusModelParams params_;
  std::mt19937_64 rng_;
  std::optional<SteadyTime> last_;
  double percent_;
  double board_degC_;
};

}  // namespace imucap::sim
