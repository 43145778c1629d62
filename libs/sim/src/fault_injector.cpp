#include "fault_injector.hpp"

#include "imucap/protocol/messages.hpp"
#include "seeded_rng.hpp"

#include <algorithm>

namespace imucap::sim {

FaultInjector::FaultInjector(const FaultParams& params, std::uint64_t seed)
    : params_(params), rng_(makeRng(seed, RngStream::Faults)) {}

FrameFault FaultInjector::draw() {
  if (burst_left_ > 0) {
    --burst_left_;
    return FrameFault::Drop;
  }
  const bool any = params_.loss > 0.0 || params_.reorder > 0.0 || params_.duplicate > 0.0 || params_.corrupt > 0.0 ||
                   params_.burst > 0.0;
  if (!any) return FrameFault::None;
  const double u = std::uniform_real_distribution<double>(0.0, 1.0)(rng_);
  double edge = params_.loss;
  if (u < edge) return FrameFault::Drop;
  edge += params_.reorder;
  if (u < edge) return FrameFault::Reorder;
  edge += params_.duplicate;
  if (u < edge) return FrameFault::Duplicate;
  edge += params_.corrupt;
  if (u < edge) return FrameFault::Corrupt;
  edge += params_.burst;
  if (u < edge) {
    // This frame and a geometric number more: P(length k) = p (1 - p)^(k - 1), mean 1 / p = burst_frames.
    const double p = 1.0 / std::max(1.0, params_.burst_frames);
    burst_left_ = p >= 1.0 ? 0 : std::geometric_distribution<std::uint32_t>(p)(rng_);
    return FrameFault::Drop;
  }
  return FrameFault::None;
}

FrameFault FaultInjector::next() {
  const FrameFault current = lookahead_ ? *lookahead_ : draw();
  lookahead_ = draw();
  if (current == FrameFault::Reorder && *lookahead_ != FrameFault::None) return FrameFault::None;
  return current;
}

std::size_t FaultInjector::corruptOffset(std::size_t size) {
  const std::size_t first = protocol::kHeaderSize;
  const std::size_t last = size > protocol::kHeaderSize + protocol::kCrcSize ? size - protocol::kCrcSize - 1 : first;
  return std::uniform_int_distribution<std::size_t>(first, last)(rng_);
}

std::uint8_t FaultInjector::corruptMask() {
  return static_cast<std::uint8_t>(std::uniform_int_distribution<int>(1, 255)(rng_));
}

std::uint64_t FaultInjector::dropoutMask(double t_s) const {
  std::uint64_t mask = 0;
  for (const auto& d : params_.dropouts) {
    if (t_s >= d.start_s && t_s < d.start_s + d.duration_s && d.channel < protocol::kChannelCount) {
      mask |= std::uint64_t{1} << d.channel;
    }
  }
  return mask;
}

}  // namespace imucap::sim
