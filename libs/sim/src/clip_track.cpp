// A retargeted BVH clip as a smooth, looping body track.

#include "body_tracks.hpp"

#include "imucap/body/retarget.hpp"

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

namespace imucap::sim {
namespace {

using Pose = BodyPose;

/// Frame 0 is taken for a rest pose (and dropped) when some driven segment turns more than this to frame 1.
constexpr double kRestFrameJump_rad = degToRad(20.0);

/// A segment that turns more than this from one frame to the next has flipped: no body turns a segment 100 deg in a
/// frame (at 30 frames/s that is 3000 deg/s; the clips that do it flip by 170-180 deg at 120 frames/s, where an
/// animation tool's solver chose the other side of a gimbal or an IK ambiguity).
constexpr double kFlipStep_rad = degToRad(100.0);
/// A flip that turns back within this long, to within kFlipReturn_rad of where it left, is a glitch of the clip.
constexpr double kMaxFlip_s = 0.5;
constexpr double kFlipReturn_rad = degToRad(60.0);

double smoothstep(double x) { return x * x * (3.0 - 2.0 * x); }

long floorDiv(long a, long b) {
  const long q = a / b;
  return (a % b != 0 && (a < 0) != (b < 0)) ? q - 1 : q;
}

class ClipTrack final : public BodyTrack {
 public:
  ClipTrack(std::vector<Pose> knots, double spacing_s, Vec3 loop_shift_m, body::NodeMask driven)
      : knots_(std::move(knots)), spacing_s_(spacing_s), loop_shift_m_(loop_shift_m), driven_(driven) {}

  BodyPose pose(double t_s) const override {
    const double s = t_s / spacing_s_;
    const double fl = std::floor(s);
    const double u = s - fl;
    const long i = static_cast<long>(fl);
    // Uniform cubic B-spline on control points i-1 .. i+2, u in [0, 1).
    const double u2 = u * u;
    const double u3 = u2 * u;
    const std::array<double, 4> basis{(1.0 - 3.0 * u + 3.0 * u2 - u3) / 6.0, (4.0 - 6.0 * u2 + 3.0 * u3) / 6.0,
                                      (1.0 + 3.0 * u + 3.0 * u2 - 3.0 * u3) / 6.0, u3 / 6.0};
    // Cumulative basis for rotations: q = q0 * prod_j exp(b_j * log(q_{j-1}^-1 q_j)).
    const std::array<double, 3> cumulative{basis[1] + basis[2] + basis[3], basis[2] + basis[3], basis[3]};

    std::array<const Pose*, 4> cp{};
    std::array<Vec3, 4> root{};
    for (long j = 0; j < 4; ++j) {
      const long k = i - 1 + j;
      const long n = static_cast<long>(knots_.size());
      const long loop = floorDiv(k, n);
      const auto idx = static_cast<std::size_t>(k - loop * n);
      cp[static_cast<std::size_t>(j)] = &knots_[idx];
      root[static_cast<std::size_t>(j)] = knots_[idx].root_m + static_cast<double>(loop) * loop_shift_m_;
    }

    BodyPose out;
    out.root_m = basis[0] * root[0] + basis[1] * root[1] + basis[2] * root[2] + basis[3] * root[3];
    for (std::size_t n = 0; n < body::kNodeCount; ++n) {
      Quat q = cp[0]->q_world_segment[n];
      for (std::size_t j = 0; j < 3; ++j) {
        const Vec3 step = (cp[j]->q_world_segment[n].inverse() * cp[j + 1]->q_world_segment[n]).log();
        q = q * Quat::exp(cumulative[j] * step);
      }
      out.q_world_segment[n] = q;
    }
    return out;
  }

  body::NodeMask driven() const override { return driven_; }

 private:
  std::vector<Pose> knots_;  ///< one loop: the clip, then the blend back to its start
  double spacing_s_;
  Vec3 loop_shift_m_;        ///< horizontal root displacement per loop, so the walk goes on instead of jumping back
  body::NodeMask driven_;
};

Pose lerpPose(const Pose& a, const Pose& b, double w) {
  Pose out;
  for (std::size_t n = 0; n < body::kNodeCount; ++n) {
    out.q_world_segment[n] = Quat::slerp(a.q_world_segment[n], b.q_world_segment[n], w);
  }
  out.root_m = (1.0 - w) * a.root_m + w * b.root_m;
  return out;
}

}  // namespace

std::size_t repairFlips(std::vector<BodyPose>& frames, const body::NodeMask& driven, double frame_s) {
  const auto longest = static_cast<std::size_t>(std::max(1.0, std::floor(kMaxFlip_s / frame_s)));
  std::size_t repaired = 0;
  for (std::size_t n = 0; n < body::kNodeCount; ++n) {
    if (!driven.test(n)) continue;
    const auto q = [&](std::size_t f) -> Quat& { return frames[f].q_world_segment[n]; };
    for (std::size_t k = 1; k < frames.size(); ++k) {
      if (q(k - 1).angleTo(q(k)) <= kFlipStep_rad) continue;
      // The flip back: the first step as large within `longest` frames, landing near where the segment left.
      std::size_t back = 0;
      for (std::size_t m = k + 1; m < frames.size() && m <= k + longest; ++m) {
        if (q(m - 1).angleTo(q(m)) > kFlipStep_rad) {
          if (q(k - 1).angleTo(q(m)) < kFlipReturn_rad) back = m;
          break;
        }
      }
      if (back == 0) continue;  // not a glitch that returns: left as the clip has it
      const Quat before = q(k - 1);
      const Quat after = q(back);
      for (std::size_t f = k; f < back; ++f) {
        q(f) = Quat::slerp(before, after, static_cast<double>(f - k + 1) / static_cast<double>(back - k + 1));
      }
      ++repaired;
      k = back;
    }
  }
  return repaired;
}

Result<std::shared_ptr<const BodyTrack>> makeClipTrack(const body::BvhClip& clip, const body::Skeleton& skeleton,
                                                       const ClipTrackParams& params) {
  if (clip.frame_count < 2) {
    return makeError(ErrorCode::InvalidArgument,
                     "the clip has " + std::to_string(clip.frame_count) + " frame(s); a motion needs at least 2");
  }
  if (!(params.knot_spacing_s > 0.0) || !(params.loop_blend_s >= 0.0)) {
    return makeError(ErrorCode::InvalidArgument, "knot spacing must be > 0 s and the loop blend >= 0 s");
  }
  const body::RetargetMap map = params.retarget_map.applyTo(body::RetargetMap::guess(clip));
  body::RetargetParams rp;
  rp.forward_heading_rad = params.heading_rad;
  auto retargeter = body::Retargeter::create(clip, skeleton, map, rp);
  if (!retargeter) {
    return makeError(retargeter.error().code,
                     "cannot retarget the clip onto our skeleton: " + retargeter.error().message);
  }
  std::vector<Pose> frames;
  frames.reserve(clip.frame_count);
  for (std::size_t f = 0; f < clip.frame_count; ++f) {
    const body::RetargetFrame r = retargeter->frame(clip, f);
    frames.push_back(Pose{r.q_world_segment, r.root_m});
  }
  const body::NodeMask driven = retargeter->driven();
  if (frames.size() > 2) {
    double jump = 0.0;
    for (std::size_t n = 0; n < body::kNodeCount; ++n) {
      if (driven.test(n)) jump = std::max(jump, frames[0].q_world_segment[n].angleTo(frames[1].q_world_segment[n]));
    }
    if (jump > kRestFrameJump_rad) frames.erase(frames.begin());
  }
  repairFlips(frames, driven, clip.frame_time_s);
  // The root starts on the spot: above the world origin, at the clip's height.
  const Vec3 start_xy(frames.front().root_m.x(), frames.front().root_m.y(), 0.0);
  for (Pose& p : frames) p.root_m -= start_xy;

  // Control points every knot_spacing_s along the clip (interpolated between frames), then the blend.
  const double frame_s = clip.frame_time_s;
  const double duration_s = frame_s * static_cast<double>(frames.size() - 1);
  const auto clip_knots = static_cast<std::size_t>(std::floor(duration_s / params.knot_spacing_s)) + 1;
  std::vector<Pose> knots;
  knots.reserve(clip_knots + 64);
  for (std::size_t k = 0; k < clip_knots; ++k) {
    const double pos = static_cast<double>(k) * params.knot_spacing_s / frame_s;
    const auto f = std::min(static_cast<std::size_t>(std::floor(pos)), frames.size() - 2);
    knots.push_back(lerpPose(frames[f], frames[f + 1], std::clamp(pos - static_cast<double>(f), 0.0, 1.0)));
  }
  const Pose last = knots.back();
  const Pose first = knots.front();
  const Vec3 shift(last.root_m.x() - first.root_m.x(), last.root_m.y() - first.root_m.y(), 0.0);
  // The blend stays where the clip ended (horizontally) and turns every segment back to the start pose.
  Pose target = first;
  target.root_m += shift;
  const auto blend_knots = std::max<std::size_t>(1, static_cast<std::size_t>(std::lround(params.loop_blend_s /
                                                                                          params.knot_spacing_s)));
  for (std::size_t m = 1; m <= blend_knots; ++m) {
    const double w = smoothstep(static_cast<double>(m) / static_cast<double>(blend_knots + 1));
    knots.push_back(lerpPose(last, target, w));
  }
  return std::shared_ptr<const BodyTrack>(
      std::make_shared<ClipTrack>(std::move(knots), params.knot_spacing_s, shift, driven));
}

}  // namespace imucap::sim
