#include "sim_eval.hpp"

#include "imucap/body/kinematics.hpp"
#include "imucap/body/sensor_map.hpp"
#include "imucap/runtime/solver.hpp"
#include "imucap/sim/body_motion.hpp"
#include "imucap/sim/frame_generator.hpp"
#include "imucap/sim/performances.hpp"

#include <algorithm>
#include <cmath>
#include <memory>
#include <optional>

namespace imucap::app {
namespace {

using body::NodeId;
using runtime::CalibrationPhase;
using runtime::CalibrationStep;
using body::Side;

constexpr std::array<Side, 2> kSides{Side::Left, Side::Right};

/// What one scored frame holds for the second pass (heading removal needs the whole run first).
struct ScoredFrame {
  double t_s = 0.0;
  std::array<Quat, body::kNodeCount> q_est{};
  std::array<Quat, body::kNodeCount> q_true{};
  std::array<Vec3, 10> tip_est{};   ///< fingertip - wrist, [side * 5 + finger]
  std::array<Vec3, 10> tip_true{};
  std::array<Vec3, 2> hand_est{};   ///< wrist - pelvis joint
  std::array<Vec3, 2> hand_true{};
  Vec3 root_est = Vec3::Zero();
  Vec3 root_true = Vec3::Zero();
  std::array<std::optional<sim::GestureState>, 2> gesture_true{};
  std::array<std::string, 2> label_est{};
};

/// The turn about world z that takes q_est closest to q_true (the twist of q_true * q_est^-1), radians.
double headingDifference(const Quat& q_true, const Quat& q_est) {
  const Quat d = q_true * q_est.inverse();
  return 2.0 * std::atan2(d.z(), d.w());
}

std::string stepName(CalibrationStep s) {
  switch (s) {
    case CalibrationStep::Gyro: return "gyro";
    case CalibrationStep::Mag: return "mag";
    case CalibrationStep::TPose: return "tpose";
    case CalibrationStep::NPose: return "npose";
  }
  return "?";
}

struct PendingStep {
  double t_s;
  CalibrationStep step;
};

/// RMS accumulator.
struct Rms {
  double sq = 0.0;
  std::size_t n = 0;
  void add(double v) {
    sq += v * v;
    ++n;
  }
  double value() const { return n == 0 ? 0.0 : std::sqrt(sq / static_cast<double>(n)); }
};

/// Every segment on the way from the pelvis to `node` (both included) is in `mask`.
bool chainDriven(const body::NodeMask& mask, NodeId node) {
  for (std::optional<NodeId> n = node; n; n = body::parentOf(*n)) {
    if (!mask.test(body::index(*n))) return false;
  }
  return true;
}

void score(const std::vector<ScoredFrame>& frames, bool remove_heading, const body::NodeMask& driven,
           SimEvalReport& r) {
  // One heading offset for the whole run: the circular mean over the driven body segments (or, without any, every
  // driven segment) and frames.
  body::NodeMask heading_nodes;
  for (std::size_t n = 0; n < body::kBodyNodeCount; ++n) heading_nodes.set(n, driven.test(n));
  if (heading_nodes.none()) heading_nodes = driven;
  double c = 0.0;
  double s = 0.0;
  for (const ScoredFrame& f : frames) {
    for (std::size_t n = 0; n < body::kNodeCount; ++n) {
      if (!heading_nodes.test(n)) continue;
      const double h = headingDifference(f.q_true[n], f.q_est[n]);
      c += std::cos(h);
      s += std::sin(h);
    }
  }
  const double offset_rad = frames.empty() || heading_nodes.none() ? 0.0 : std::atan2(s, c);
  r.heading_offset_deg = radToDeg(offset_rad);
  const Quat fix = remove_heading ? Quat::fromAxisAngle(Vec3::UnitZ(), offset_rad) : Quat::identity();

  // What can be scored in this configuration.
  r.driven = driven;
  r.scored_segments = driven.count();
  r.scored_joints = 0;
  for (std::size_t n = 1; n < body::kNodeCount; ++n) {
    const std::size_t p = body::index(*body::parentOf(body::nodeAt(n)));
    r.joint_scored[n] = driven.test(n) && driven.test(p);
    if (r.joint_scored[n]) ++r.scored_joints;
  }
  std::array<bool, 10> tip_scored{};
  std::array<bool, 2> hand_scored{};
  r.scored_fingertips = 0;
  r.scored_hands = 0;
  for (std::size_t h = 0; h < 2; ++h) {
    const Side side = kSides[h];
    for (std::size_t fi = 0; fi < body::kFingerCount; ++fi) {
      const NodeId tip = body::fingerNode(side, static_cast<body::Finger>(fi), 2);
      bool ok = true;
      for (std::optional<NodeId> n = tip; n && *n != body::handOf(side); n = body::parentOf(*n)) {
        ok = ok && driven.test(body::index(*n));
      }
      tip_scored[h * 5 + fi] = ok && driven.test(body::index(body::handOf(side)));
      if (tip_scored[h * 5 + fi]) ++r.scored_fingertips;
    }
    hand_scored[h] = chainDriven(driven, body::handOf(side));
    if (hand_scored[h]) ++r.scored_hands;
  }
  r.root_scored = true;
  for (const NodeId n : {NodeId::LeftFoot, NodeId::RightFoot}) r.root_scored = r.root_scored && chainDriven(driven, n);

  std::array<Rms, body::kNodeCount> segment{};
  std::array<Rms, body::kNodeCount> joint{};
  Rms body_segments, hand_segments, finger_segments, body_joints, finger_joints, tips, hands, root;
  for (const ScoredFrame& f : frames) {
    for (std::size_t n = 0; n < body::kNodeCount; ++n) {
      if (!driven.test(n)) continue;
      const NodeId node = body::nodeAt(n);
      const double e = radToDeg(f.q_true[n].angleTo(fix * f.q_est[n]));
      segment[n].add(e);
      const bool phalanx = body::kindOf(node) == body::SegmentKind::Phalanx;
      (phalanx ? finger_segments : (n < body::kBodyNodeCount ? body_segments : hand_segments)).add(e);
      if (!r.joint_scored[n]) continue;
      const std::size_t p = body::index(*body::parentOf(node));
      const double j = radToDeg((f.q_true[p].inverse() * f.q_true[n]).angleTo(f.q_est[p].inverse() * f.q_est[n]));
      joint[n].add(j);
      (phalanx ? finger_joints : body_joints).add(j);
    }
    for (std::size_t i = 0; i < 10; ++i) {
      if (tip_scored[i]) tips.add(1e3 * (f.tip_true[i] - fix * f.tip_est[i]).norm());
    }
    for (std::size_t h = 0; h < 2; ++h) {
      if (hand_scored[h]) hands.add(1e3 * (f.hand_true[h] - fix * f.hand_est[h]).norm());
    }
    if (r.root_scored) root.add(1e3 * (f.root_true - f.root_est).norm());
  }
  for (std::size_t n = 0; n < body::kNodeCount; ++n) {
    r.segment_rms_deg[n] = segment[n].value();
    r.joint_rms_deg[n] = joint[n].value();
  }
  r.body_segment_rms_deg = body_segments.value();
  r.hand_segment_rms_deg = hand_segments.value();
  r.finger_segment_rms_deg = finger_segments.value();
  r.body_joint_rms_deg = body_joints.value();
  r.finger_joint_rms_deg = finger_joints.value();
  r.fingertip_rms_mm = tips.value();
  r.hand_rms_mm = hands.value();
  r.root_rms_mm = root.value();

  // Gestures: frames where the true gesture has been held for 0.5 s (the classifier's temporal filter needs a
  // moment), per hand.
  std::size_t agree = 0;
  std::size_t counted = 0;
  const double hold_s = 0.5;
  for (std::size_t h = 0; h < 2; ++h) {
    // Only a fitted glove: every phalanx and the back of the hand.
    bool glove = driven.test(body::index(body::handOf(kSides[h])));
    for (std::size_t fi = 0; fi < body::kFingerCount; ++fi) {
      for (std::size_t j = 0; j < body::kPhalanxCount; ++j) {
        glove = glove && driven.test(body::index(body::fingerNode(kSides[h], static_cast<body::Finger>(fi), j)));
      }
    }
    if (!glove) continue;
    double held_since = -1.0;
    std::optional<sim::HandGesture> held;
    for (const ScoredFrame& f : frames) {
      const auto& g = f.gesture_true[h];
      if (!g || !g->held()) {
        held.reset();
        continue;
      }
      if (!held || *held != g->gesture) {
        held = g->gesture;
        held_since = f.t_s;
      }
      if (f.t_s - held_since < hold_s) continue;
      ++counted;
      const std::string_view expected = sim::classifierLabelOf(g->gesture);
      const std::string_view got = f.label_est[h].empty() ? std::string_view("none") : f.label_est[h];
      if (expected == got) ++agree;
    }
  }
  r.gesture_frames = counted;
  r.gesture_agreement = counted == 0 ? 0.0 : static_cast<double>(agree) / static_cast<double>(counted);
}

}  // namespace

Result<SimEvalReport> runSimEval(const SimEvalOptions& o) {
  sim::BodyMotionParams body;
  body.height_m = o.height_m;
  body.seed = o.seed;
  body.calibration_routine = true;  // builtin:demo and builtin:calibration bring their own
  body.retarget_map = o.retarget_map;
  body.magnetic = o.magnetic;
  if (!o.disturb_calibration) body.magnetic.disturbed_from_s = body.calibration.motionStart_s();
  auto motion = sim::BodyMotion::fromSpec(o.motion, body, o.stop);
  if (!motion) return motion.error();
  const auto truth_motion = std::make_shared<const sim::BodyMotion>(std::move(motion).value());
  const sim::CalibrationRoutineParams routine = *truth_motion->calibrationRoutine();

  runtime::SolverParams sp;
  sp.sample_rate_hz = static_cast<double>(o.rate_hz);
  sp.mag_rate_hz = 100;
  sp.ranges = protocol::SensorRanges{16, 2000};
  sp.profile = truth_motion->skeleton().profile();
  sp.joints.hinges = o.hinge_constraints;
  sim::CalibrationSchedule schedule;
  if (!sim::calibrationSchedule(routine, sp.gyro_calibration_s, sp.mag_calibration_s, sp.pose_calibration_s,
                                schedule)) {
    return makeError(ErrorCode::InvalidArgument, "the solver's calibration steps do not fit the calibration routine");
  }
  auto solver = runtime::Solver::create(sp);
  if (!solver) return solver.error();

  sim::SuitParams suit;
  suit.motion_source = truth_motion;
  suit.seed = o.seed;
  suit.sample_rate_hz = static_cast<std::uint16_t>(o.rate_hz);
  suit.mag_rate_hz = sp.mag_rate_hz;
  suit.ranges = sp.ranges;
  suit.sensor = o.sensor;
  sim::FrameGenerator generator(suit);

  const std::vector<PendingStep> steps{{schedule.gyro_start_s, CalibrationStep::Gyro},
                                       {schedule.mag_start_s, CalibrationStep::Mag},
                                       {schedule.pose_start_s, CalibrationStep::TPose}};
  std::size_t next_step = 0;
  const double score_start_s = routine.motionStart_s() + routine.blend_s + o.settle_s;
  const double end_s = score_start_s + o.duration_s;
  const auto period_us = static_cast<std::uint64_t>(std::llround(1e6 / static_cast<double>(o.rate_hz)));

  SimEvalReport report;
  report.motion = o.motion;
  report.config = o.config;
  const std::uint64_t channel_mask = body::SensorMap::defaultMap().channelMask(o.nodes);
  std::vector<ScoredFrame> frames;
  frames.reserve(static_cast<std::size_t>(o.duration_s * o.rate_hz) + 1);
  auto frame = std::make_unique<protocol::DataFrame>();
  auto snap = std::make_unique<runtime::Snapshot>();
  CalibrationPhase last_phase = CalibrationPhase::Idle;
  for (std::uint64_t k = 0;; ++k) {
    const std::uint64_t t_us = k * period_us;
    const double t_s = static_cast<double>(t_us) * 1e-6;
    if (t_s > end_s) break;
    while (next_step < steps.size() && steps[next_step].t_s <= t_s) {
      const CalibrationStep step = steps[next_step].step;
      if (Status s = (*solver)->apply(runtime::Calibrate{step}); !s) {
        report.calibration.push_back({stepName(step), false, s.error().message});
      }
      last_phase = CalibrationPhase::Idle;
      ++next_step;
    }
    generator.build(t_us, channel_mask, static_cast<double>(o.rate_hz), *frame);
    frame->session_id = 1;
    frame->sequence = static_cast<std::uint32_t>(k);
    (*solver)->solve(*frame, *snap);
    const CalibrationPhase phase = snap->calibration.phase;
    if (phase != last_phase && (phase == CalibrationPhase::Done || phase == CalibrationPhase::Failed)) {
      report.calibration.push_back(
          {stepName(snap->calibration.step), phase == CalibrationPhase::Done, snap->calibration.message});
    }
    last_phase = phase;
    if (t_s < score_start_s) continue;

    // Undriven segments: how far the solved pose is from the documented rule applied to the driven ones.
    if (o.nodes != body::allNodesMask()) {
      body::PartialOrientations given{};
      for (std::size_t n = 0; n < body::kNodeCount; ++n) {
        if (o.nodes.test(n)) given[n] = snap->segments[n].q_world_segment;
      }
      const body::SegmentOrientations rule = body::completeOrientations(given, sp.undriven);
      for (std::size_t n = 0; n < body::kNodeCount; ++n) {
        if (o.nodes.test(n)) continue;
        report.undriven_max_deviation_deg =
            std::max(report.undriven_max_deviation_deg,
                     radToDeg(rule[n].angleTo(snap->segments[n].q_world_segment)));
      }
    }
    const sim::BodyTruth truth = truth_motion->truth(t_s);
    ScoredFrame f;
    f.t_s = t_s;
    for (std::size_t n = 0; n < body::kNodeCount; ++n) {
      f.q_est[n] = snap->segments[n].q_world_segment;
      f.q_true[n] = truth.q_world_segment[n];
    }
    f.root_est = snap->root_m;
    f.root_true = truth.joints.joint_m[0];
    for (std::size_t h = 0; h < 2; ++h) {
      const Side side = kSides[h];
      const std::size_t wrist = body::index(body::handOf(side));
      for (std::size_t fi = 0; fi < body::kFingerCount; ++fi) {
        const std::size_t tip = body::index(body::fingerNode(side, static_cast<body::Finger>(fi), 2));
        f.tip_est[h * 5 + fi] = snap->segments[tip].end_m - snap->segments[wrist].joint_m;
        f.tip_true[h * 5 + fi] = truth.joints.end_m[tip].value_or(Vec3::Zero()) - truth.joints.joint_m[wrist];
      }
      f.hand_est[h] = snap->segments[wrist].joint_m - snap->root_m;
      f.hand_true[h] = truth.joints.joint_m[wrist] - truth.joints.joint_m[0];
      f.gesture_true[h] = truth.gestures[h];
      f.label_est[h] = snap->hands[h].gesture_label;
    }
    frames.push_back(std::move(f));
  }
  report.frames = frames.size();
  report.scored_s = static_cast<double>(frames.size()) / static_cast<double>(o.rate_hz);
  score(frames, o.remove_heading, o.nodes, report);
  return report;
}

}  // namespace imucap::app
