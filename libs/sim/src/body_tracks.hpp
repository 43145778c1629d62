#pragma once
// The body tracks behind BodyMotion: the builtin procedural motions, the B-spline through a retargeted clip, and
// the procedural finger cycle laid over the nodes a track leaves free.

#include "imucap/body/bvh.hpp"
#include "imucap/body/retarget.hpp"
#include "imucap/body/skeleton.hpp"
#include "imucap/core/result.hpp"
#include "imucap/sim/body_motion.hpp"

#include <cstddef>
#include <memory>
#include <string_view>
#include <vector>

namespace imucap::sim {

/// "tpose", "idle" or "spin" (body_motion.hpp); NotFound for another name.
Result<std::shared_ptr<const BodyTrack>> makeBuiltinTrack(std::string_view name, const body::Skeleton& skeleton,
                                                          double heading_rad);

struct ClipTrackParams {
  double knot_spacing_s = 1.0 / 30.0;
  double loop_blend_s = 0.5;
  double heading_rad = 0.5 * kPi;
  body::RetargetOverrides retarget_map;  ///< over body::RetargetMap::guess()
};

/// The clip retargeted onto the skeleton, through a uniform cubic B-spline (cumulative form on rotations,
/// Kim, Kim & Shin 1995), looping with a blend from the last pose to the first. Frame 0 is dropped when it is a
/// rest pose far from frame 1 (the CMU conversions start with one).
Result<std::shared_ptr<const BodyTrack>> makeClipTrack(const body::BvhClip& clip, const body::Skeleton& skeleton,
                                                       const ClipTrackParams& params);

/// Mends a clip's flips, in place: a driven segment that turns more than 100 deg from one frame to the next and
/// turns back as far within 0.5 s, to within 60 deg of where it left (an animation tool's solver that chose the other
/// side of a gimbal or an IK ambiguity for a few frames: no body does that, and no gyroscope could follow), goes
/// from where it left to where it came back by slerp instead. A jump that does not come back is left as it is.
/// Returns how many flips were mended. makeClipTrack() runs it on every clip.
std::size_t repairFlips(std::vector<BodyPose>& frames, const body::NodeMask& driven, double frame_s);

/// The calibration routine (performances.hpp) facing `heading_rad`; after its end the T-pose is held.
std::shared_ptr<const BodyTrack> makeCalibrationTrack(const body::Skeleton& skeleton, double heading_rad,
                                                      const CalibrationRoutineParams& routine);

/// The demo's actions (DemoTimes), standing facing `heading_rad`, looping every DemoTimes::kLoop_s.
std::shared_ptr<const BodyTrack> makeDemoActionTrack(const body::Skeleton& skeleton, double heading_rad);

/// `first` (the calibration routine) until routine.duration_s(), then `second` from its time 0, faded in from the
/// routine's last pose over routine.blend_s. Gestures: the first's, then the second's.
std::shared_ptr<const BodyTrack> makeSequenceTrack(std::shared_ptr<const BodyTrack> first,
                                                   std::shared_ptr<const BodyTrack> second,
                                                   const CalibrationRoutineParams& routine);

/// Every node and both hands' backs: what the procedural tracks drive (the phalanges come from gestures).
body::NodeMask bodyAndHandsMask();

/// Overwrites every phalanx not in `driven` with the finger cycle at t_s, relative to its (already set) parent.
void applyFingerCycle(const FingerCycleParams& params, double t_s, const body::NodeMask& driven,
                      body::SegmentOrientations& q_world_segment);

}  // namespace imucap::sim
