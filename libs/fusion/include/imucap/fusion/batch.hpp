#pragma once
// Running a filter over a whole recording: samples in, one q_world_sensor per sample out.

#include "imucap/core/math.hpp"
#include "imucap/core/result.hpp"
#include "imucap/fusion/sample.hpp"

#include <span>
#include <string_view>
#include <vector>

namespace imucap::fusion {

enum class FilterKind {
  Paper,    ///< PaperFilter, the original scheme
  Main,     ///< OrientationFilter, the live filter
  Offline,  ///< OfflineSolver, non-causal re-solve of a recording
};

/// "paper", "main" or "offline".
Result<FilterKind> parseFilterKind(std::string_view name);
std::string_view toString(FilterKind kind);

/// Estimates every sample's orientation with the default parameters of `kind` at `sample_rate_hz`.
/// `six_axis` ignores the magnetometer.
std::vector<Quat> estimateAll(std::span<const ImuSample> samples, double sample_rate_hz, FilterKind kind,
                              bool six_axis);

}  // namespace imucap::fusion
