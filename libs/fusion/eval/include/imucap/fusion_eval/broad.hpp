#pragma once
// Reading BROAD trials (HDF5) and scoring the fusion filters on them. Lives outside imucap::fusion, which does no I/O.

#include "imucap/core/result.hpp"
#include "imucap/fusion/batch.hpp"
#include "imucap/fusion/metric.hpp"
#include "imucap/fusion/sample.hpp"

#include <cstdint>
#include <string>
#include <vector>

namespace imucap::fusion_eval {

/// One BROAD trial as stored in its HDF5 file (see shared/data/broad/README.md).
struct BroadTrial {
  std::string name;  ///< file name without extension
  double sample_rate_hz = 0.0;
  std::vector<fusion::ImuSample> samples;     ///< gyr rad/s, acc m/s^2, mag uT
  std::vector<fusion::RawQuat> reference;     ///< opt_quat, sensor -> ENU; NaN where tracking was lost
  std::vector<std::uint8_t> movement;         ///< 1 for the samples that are scored
};

/// Reads one trial. Errors: NotFound (no file), Corrupt (not HDF5), InvalidArgument (a dataset missing or of the
/// wrong shape).
Result<BroadTrial> readBroadTrial(const std::string& path);

/// The .hdf5 files of a directory, sorted by name. NotFound when the directory is missing or holds none.
Result<std::vector<std::string>> listBroadTrials(const std::string& dir);

struct TrialResult {
  std::string name;
  fusion::TrialScore score;
};

struct EvalReport {
  std::vector<TrialResult> trials;
  fusion::TrialScore mean;  ///< mean over trials of each RMS (scored_samples: the sum)
};

/// Runs `kind` on every trial in `dir` and scores it with the README metric (6-axis: heading offset removed).
Result<EvalReport> evaluateDirectory(const std::string& dir, fusion::FilterKind kind, bool six_axis);

/// Runs `kind` on one trial and scores it.
TrialResult evaluateTrial(const BroadTrial& trial, fusion::FilterKind kind, bool six_axis);

}  // namespace imucap::fusion_eval
