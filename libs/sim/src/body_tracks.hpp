#pragma once
// The body tracks behind BodyMotion: the builtin procedural motions, the B-spline through a retargeted clip, and
// the procedural finger cycle laid over the nodes a track leaves free.

#include "imucap/body/bvh.hpp"
#include "imucap/body/skeleton.hpp"
#include "imucap/core/result.hpp"
#include "imucap/sim/body_motion.hpp"

#include <memory>
#include <string_view>

namespace imucap::sim {

/// "tpose", "idle" or "spin" (body_motion.hpp); NotFound for another name.
Result<std::shared_ptr<const BodyTrack>> makeBuiltinTrack(std::string_view name, const body::Skeleton& skeleton,
                                                          double heading_rad);

struct ClipTrackParams {
  double knot_spacing_s = 1.0 / 30.0;
  double loop_blend_s = 0.5;
  double heading_rad = 0.5 * kPi;
};

/// The clip retargeted onto the skeleton, through a uniform cubic B-spline (cumulative form on rotations,
/// Kim, Kim & Shin 1995), looping with a blend from the last pose to the first. Frame 0 is dropped when it is a
/// rest pose far from frame 1 (the CMU conversions start with one).
Result<std::shared_ptr<const BodyTrack>> makeClipTrack(const body::BvhClip& clip, const body::Skeleton& skeleton,
                                                       const ClipTrackParams& params);

/// Overwrites every phalanx not in `driven` with the finger cycle at t_s, relative to its (already set) parent.
void applyFingerCycle(const FingerCycleParams& params, double t_s, const body::NodeMask& driven,
                      body::SegmentOrientations& q_world_segment);

}  // namespace imucap::sim
