#pragma once
// Frames from the simulated suit without sockets (sim::FrameGenerator): the very frames the network suit sends, for
// driving the solver directly in tests and benchmarks.

#include "imucap/protocol/messages.hpp"
#include "imucap/sim/body_motion.hpp"
#include "imucap/sim/frame_generator.hpp"
#include "imucap/sim/simulated_suit.hpp"

#include <cmath>
#include <memory>
#include <stdexcept>
#include <string>

namespace imucap::runtime::testing {

inline std::shared_ptr<const sim::BodyMotion> bodyMotion(const std::string& spec, std::uint64_t seed = 5) {
  sim::BodyMotionParams params;
  params.seed = seed;
  auto motion = sim::BodyMotion::fromSpec(spec, params);
  if (!motion) throw std::runtime_error(motion.error().describe());
  return std::make_shared<const sim::BodyMotion>(std::move(*motion));
}

class SimFrames {
 public:
  /// `present_mask`: the channels the suit has fitted (a suit configuration), all by default.
  SimFrames(std::shared_ptr<const sim::BodyMotion> motion, std::uint16_t rate_hz, std::uint64_t seed = 5,
            std::uint64_t present_mask = protocol::kAllChannelsMask)
      : motion_(std::move(motion)),
        rate_hz_(rate_hz),
        present_mask_(present_mask),
        generator_(suitParams(motion_, rate_hz, seed)) {}
  SimFrames(const SimFrames&) = delete;
  SimFrames& operator=(const SimFrames&) = delete;

  /// The next frame (device time k / rate, starting at 0).
  const protocol::DataFrame& next() {
    const auto t_us = static_cast<std::uint64_t>(std::llround(static_cast<double>(k_) * 1e6 / rate_hz_));
    generator_.build(t_us, present_mask_, rate_hz_, frame_);
    frame_.session_id = 1;
    frame_.sequence = static_cast<std::uint32_t>(k_);
    ++k_;
    return frame_;
  }
  /// Motion time of the frame last returned.
  double t_s() const { return (static_cast<double>(k_) - 1.0) / rate_hz_; }
  const sim::BodyMotion& motion() const { return *motion_; }
  const sim::FrameGenerator& generator() const { return generator_; }
  std::uint16_t rate_hz() const { return rate_hz_; }

  static sim::SuitParams suitParams(std::shared_ptr<const sim::BodyMotion> motion, std::uint16_t rate_hz,
                                    std::uint64_t seed) {
    sim::SuitParams p;
    p.motion_source = std::move(motion);
    p.sample_rate_hz = rate_hz;
    p.seed = seed;
    return p;
  }

 private:
  std::shared_ptr<const sim::BodyMotion> motion_;
  std::uint16_t rate_hz_;
  std::uint64_t present_mask_;
  sim::FrameGenerator generator_;
  protocol::DataFrame frame_{};
  std::uint64_t k_ = 0;
};

}  // namespace imucap::runtime::testing
