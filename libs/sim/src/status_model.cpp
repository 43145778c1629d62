#include "status_model.hpp"

#include "seeded_rng.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <utility>

namespace imucap::sim {
namespace {

// (state of charge %, open-circuit mV) of a typical single Li-ion cell.
constexpr std::array<std::pair<double, double>, 8> kDischargeCurve{{
    {0.0, 3300.0}, {5.0, 3500.0}, {10.0, 3600.0}, {20.0, 3680.0},
    {50.0, 3790.0}, {80.0, 3970.0}, {90.0, 4060.0}, {100.0, 4180.0},
}};

}  // namespace

std::uint16_t batteryMillivolts(double percent) {
  const double p = std::clamp(percent, 0.0, 100.0);
  for (std::size_t i = 1; i < kDischargeCurve.size(); ++i) {
    const auto [p1, v1] = kDischargeCurve[i];
    if (p <= p1) {
      const auto [p0, v0] = kDischargeCurve[i - 1];
      return static_cast<std::uint16_t>(std::lround(v0 + (v1 - v0) * (p - p0) / (p1 - p0)));
    }
  }
  return static_cast<std::uint16_t>(kDischargeCurve.back().second);
}

StatusModel::StatusModel(const StatusModelParams& params, std::uint64_t seed)
    : params_(params),
      rng_(makeRng(seed, RngStream::Status)),
      percent_(params.start_percent),
      board_degC_(params.board_idle_degC) {}

void StatusModel::advance(SteadyTime now, bool streaming) {
  if (!last_) {
    last_ = now;
    return;
  }
  const double dt_s = std::max(0.0, toSeconds(now - *last_));
  last_ = now;
  const double drain = streaming ? params_.streaming_drain_percent_per_h : params_.idle_drain_percent_per_h;
  percent_ = std::max(0.0, percent_ - drain * dt_s / 3600.0);
  const double target = streaming ? params_.board_streaming_degC : params_.board_idle_degC;
  const double tau = std::max(params_.board_time_constant_s, 1e-3);
  board_degC_ = target + (board_degC_ - target) * std::exp(-dt_s / tau);
}

std::uint8_t StatusModel::batteryPercent() const {
  return static_cast<std::uint8_t>(std::clamp(std::lround(percent_), 0L, 100L));
}

std::int16_t StatusModel::boardTempCdeg() const {
  return static_cast<std::int16_t>(std::clamp(std::lround(board_degC_ * 100.0), -32768L, 32767L));
}

std::int8_t StatusModel::rssiDbm() {
  const int jitter = std::uniform_int_distribution<int>(-params_.rssi_jitter_dbm, params_.rssi_jitter_dbm)(rng_);
  const long value = std::lround(params_.rssi_mean_dbm) + jitter;
  return static_cast<std::int8_t>(std::clamp(value, -127L, 0L));
}

}  // namespace imucap::sim
