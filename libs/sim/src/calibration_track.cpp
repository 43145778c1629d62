// The calibration routine as a body track, and the sequence "routine, then a motion".

#include "body_tracks.hpp"
#include "track_math.hpp"

#include <cmath>

namespace imucap::sim {
namespace {

using body::NodeId;

/// The T-pose, still, then the magnetometer moves, then the T-pose again (docs/sim.md, "The calibration routine").
/// Every relative turn acts about the parent's T-pose axes; the legs are set in the standing frame (the turned
/// body's heading), not from the bowing pelvis, so the performer keeps standing while the trunk bows.
class CalibrationTrack final : public BodyTrack {
 public:
  CalibrationTrack(const body::Skeleton& skeleton, double heading_rad, const CalibrationRoutineParams& routine)
      : hip_height_m_(skeleton.profile().hipHeight_m()),
        heading_rad_(heading_rad),
        routine_(routine),
        gestures_(makeGestures(routine)) {}

  BodyPose pose(double t_s) const override {
    BodyPose out;
    out.root_m = Vec3(0.0, 0.0, hip_height_m_);
    const double tau = t_s - routine_.still_s;
    if (tau <= 0.0 || tau >= routine_.moves_s) {
      out.q_world_segment.fill(body::bodyToWorld(heading_rad_));
      return out;
    }
    moves(tau, out.q_world_segment);
    return out;
  }

  body::NodeMask driven() const override { return bodyAndHandsMask(); }

  std::optional<GestureState> gesture(body::Side side, double t_s) const override {
    return gestures_.state(side, t_s);
  }

 private:
  /// Fingers: flat in the poses, every shape in turn during the moves (the right hand 0.5 s behind), flat again
  /// 0.3 s before the moves end.
  static GestureTimeline makeGestures(const CalibrationRoutineParams& r) {
    constexpr std::array<HandGesture, 8> kOrder{HandGesture::Open,    HandGesture::Grab,  HandGesture::Spread,
                                                HandGesture::Pinch,   HandGesture::Point, HandGesture::Relaxed,
                                                HandGesture::Grab,    HandGesture::Open};
    constexpr double kTransition_s = 0.6;
    GestureTimeline t;
    const double last_s = r.still_s + r.moves_s - 0.3;  // flat again
    const double first_s = r.still_s + 1.5;
    const double step_s = (last_s - 1.2 - first_s) / static_cast<double>(kOrder.size());
    for (auto* keys : {&t.left, &t.right}) {
      const double delay_s = keys == &t.right ? std::min(0.5, 0.3 * step_s) : 0.0;
      keys->push_back({0.5, HandGesture::Flat, 0.5});
      for (std::size_t k = 0; k < kOrder.size(); ++k) {
        keys->push_back({first_s + step_s * static_cast<double>(k) + delay_s, kOrder[k],
                         std::min(kTransition_s, 0.6 * step_s)});
      }
      keys->push_back({last_s, HandGesture::Flat, 0.9});
    }
    return t;
  }

  void moves(double tau, body::SegmentOrientations& q) const {
    const double d = routine_.moves_s;
    const double e = window(tau, 0.0, d, 1.5);
    // Two full turns about the vertical, and the whole body tilting forwards/backwards (up to 100 deg) and sideways
    // (up to 80 deg) about the hip centre: turning about the vertical alone would only sweep each sensor's field
    // direction around a 26 deg cone (the field dips 64 deg), far from the sphere coverage a fit needs.
    const Quat standing = body::bodyToWorld(heading_rad_ + 4.0 * kPi * smootherstep(tau / d)) *
                          ry(e * 100.0 * wave(tau, 1.0 / 7.3)) * rx(e * 80.0 * wave(tau, 1.0 / 5.1, 1.0));
    auto set = [&q](NodeId node, const Quat& value) { q[body::index(node)] = value; };
    auto get = [&q](NodeId node) { return q[body::index(node)]; };

    // Trunk: a deep bow (up to 45 + 40 deg), leaning side to side, twisting; the head turns and nods.
    const double bow = 0.5 * (1.0 - std::cos(2.0 * kPi * tau / 5.5));
    set(NodeId::Pelvis, standing * ry(e * 45.0 * bow) * rx(e * 20.0 * wave(tau, 1.0 / 7.3)));
    set(NodeId::Chest, get(NodeId::Pelvis) * ry(e * 40.0 * bow) * rz(e * 30.0 * wave(tau, 1.0 / 4.1)) *
                           rx(e * 20.0 * wave(tau, 1.0 / 6.3, 1.0)));
    set(NodeId::Head, get(NodeId::Chest) * rz(e * 50.0 * wave(tau, 1.0 / 3.7)) * ry(e * 35.0 * wave(tau, 1.0 / 2.9, 0.5)));

    // Arms: circles from the shoulder (up/down about x, forward/back about z), the upper arm and forearm
    // twisting, the elbow bending 0..70 deg, the wrist flexing and deviating.
    for (const body::Side side : {body::Side::Left, body::Side::Right}) {
      const bool left = side == body::Side::Left;
      const double m = left ? 1.0 : -1.0;  // mirror: turns about x and z change sign on the right
      const double ph = left ? 0.0 : 0.7;
      const NodeId shoulder = left ? NodeId::LeftShoulder : NodeId::RightShoulder;
      const NodeId upper = left ? NodeId::LeftUpperArm : NodeId::RightUpperArm;
      const NodeId fore = left ? NodeId::LeftForearm : NodeId::RightForearm;
      const NodeId hand = left ? NodeId::LeftHand : NodeId::RightHand;
      set(shoulder, get(NodeId::Chest) * rx(m * e * 8.0 * wave(tau, 0.3, ph)));
      set(upper, get(shoulder) * rx(m * e * 70.0 * wave(tau, 0.25, ph)) *
                     rz(m * e * 70.0 * wave(tau, 0.25, ph + 0.5 * kPi)) * ry(e * 80.0 * wave(tau, 1.0 / 3.3, 2 * ph)));
      const double elbow = e * (35.0 + 35.0 * wave(tau, 1.0 / 2.7, ph));
      set(fore, get(upper) * rz(-m * elbow) * ry(e * 70.0 * wave(tau, 1.0 / 3.1, 3 * ph)));
      set(hand, get(fore) * rx(-m * e * 55.0 * wave(tau, 1.0 / 1.9, ph)) * rz(m * e * 25.0 * wave(tau, 1.0 / 2.3, ph)));
    }

    // Legs, in the standing frame: one leg at a time swings forward (up to 70 deg, knee bending) and out to the
    // side, the other stands; both ankles roll.
    const double swing = wave(tau, 0.2);
    for (const body::Side side : {body::Side::Left, body::Side::Right}) {
      const bool left = side == body::Side::Left;
      const double m = left ? 1.0 : -1.0;
      const double lifted = positiveCube(left ? swing : -swing);
      const NodeId thigh = left ? NodeId::LeftThigh : NodeId::RightThigh;
      const NodeId shank = left ? NodeId::LeftShank : NodeId::RightShank;
      const NodeId foot = left ? NodeId::LeftFoot : NodeId::RightFoot;
      const double ph = left ? 0.0 : 1.3;
      set(thigh, standing * ry(-e * 70.0 * lifted) * rx(m * e * 30.0 * lifted * wave(tau, 0.1, 0.5)));
      set(shank, get(thigh) * ry(e * 60.0 * lifted));
      set(foot, get(shank) * ry(e * 30.0 * wave(tau, 1.0 / 1.7, ph)) * rx(e * 20.0 * wave(tau, 1.0 / 2.1, ph)));
    }
    // Phalanges: flat on their hands (the gestures are laid over them).
    for (std::size_t i = 0; i < body::kNodeCount; ++i) {
      const NodeId node = body::nodeAt(i);
      if (body::kindOf(node) == body::SegmentKind::Phalanx) q[i] = q[body::index(*body::parentOf(node))];
    }
  }

  double hip_height_m_;
  double heading_rad_;
  CalibrationRoutineParams routine_;
  GestureTimeline gestures_;
};

class SequenceTrack final : public BodyTrack {
 public:
  SequenceTrack(std::shared_ptr<const BodyTrack> first, std::shared_ptr<const BodyTrack> second,
                const CalibrationRoutineParams& routine)
      : first_(std::move(first)),
        second_(std::move(second)),
        switch_s_(routine.duration_s()),
        blend_s_(routine.blend_s),
        last_(first_->pose(switch_s_)) {}

  BodyPose pose(double t_s) const override {
    if (t_s < switch_s_) return first_->pose(t_s);
    const double t_second = t_s - switch_s_;
    BodyPose b = second_->pose(t_second);
    if (t_second >= blend_s_) return b;
    const double w = smootherstep(t_second / blend_s_);
    BodyPose out;
    for (std::size_t n = 0; n < body::kNodeCount; ++n) {
      out.q_world_segment[n] = Quat::slerp(last_.q_world_segment[n], b.q_world_segment[n], w);
    }
    out.root_m = (1.0 - w) * last_.root_m + w * b.root_m;
    return out;
  }

  body::NodeMask driven() const override { return first_->driven() | second_->driven(); }

  std::optional<GestureState> gesture(body::Side side, double t_s) const override {
    if (t_s < switch_s_) return first_->gesture(side, t_s);
    const double t_second = t_s - switch_s_;
    std::optional<GestureState> state = second_->gesture(side, t_second);
    if (state && t_second < blend_s_) {
      // The hands leave the routine's flat pose for the motion's gestures as the body fades in.
      state->flat_share = 1.0 - smootherstep(t_second / blend_s_);
    }
    return state;
  }

 private:
  std::shared_ptr<const BodyTrack> first_;
  std::shared_ptr<const BodyTrack> second_;
  double switch_s_;
  double blend_s_;
  BodyPose last_;  ///< the first track's pose at the switch
};

}  // namespace

std::shared_ptr<const BodyTrack> makeCalibrationTrack(const body::Skeleton& skeleton, double heading_rad,
                                                      const CalibrationRoutineParams& routine) {
  return std::make_shared<CalibrationTrack>(skeleton, heading_rad, routine);
}

std::shared_ptr<const BodyTrack> makeSequenceTrack(std::shared_ptr<const BodyTrack> first,
                                                   std::shared_ptr<const BodyTrack> second,
                                                   const CalibrationRoutineParams& routine) {
  return std::make_shared<SequenceTrack>(std::move(first), std::move(second), routine);
}

}  // namespace imucap::sim
