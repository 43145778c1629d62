#include "imucap/sim/body_motion.hpp"

#include "body_tracks.hpp"
#include "seeded_rng.hpp"
#include "track_math.hpp"

#include "imucap/body/bvh.hpp"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

namespace imucap::sim {
namespace {

constexpr std::string_view kBuiltinPrefix = "builtin:";

Vec3 randomUnit(std::mt19937_64& rng) {
  std::normal_distribution<double> normal(0.0, 1.0);
  for (;;) {
    const Vec3 v(normal(rng), normal(rng), normal(rng));
    const double n = v.norm();
    if (n > 1e-6) return v / n;
  }
}

/// The segment's bone from its joint, segment frame: towards the joint of its main child, else its free end.
Vec3 boneOf(const body::Skeleton& skeleton, body::NodeId node) {
  using body::NodeId;
  if (node == NodeId::LeftHand || node == NodeId::RightHand) {
    return skeleton.jointOffset(body::fingerNode(body::sideOf(node), body::Finger::Middle, 0));
  }
  for (std::size_t i = body::index(node) + 1; i < body::kNodeCount; ++i) {
    if (body::parentOf(body::nodeAt(i)) == node) return skeleton.jointOffset(body::nodeAt(i));
  }
  return skeleton.endOffset(node).value_or(Vec3::Zero());
}

SensorMounting drawMounting(const body::Skeleton& skeleton, const MountingParams& p, std::uint64_t seed,
                            body::NodeId node) {
  std::mt19937_64 rng = makeRng(seed, RngStream::Mounting, body::index(node));
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  SensorMounting m;
  m.node = node;
  const Vec3 axis = randomUnit(rng);
  const double angle_deg = p.min_angle_deg + (p.max_angle_deg - p.min_angle_deg) * unit(rng);
  m.q_segment_sensor = Quat::fromAxisAngle(axis, degToRad(angle_deg));

  const Vec3 bone = boneOf(skeleton, node);
  const double along = p.along_min + (p.along_max - p.along_min) * unit(rng);
  Vec3 side = randomUnit(rng);
  if (bone.norm() > 1e-9) {
    const Vec3 b = bone.normalized();
    side -= side.dot(b) * b;
    side = side.norm() > 1e-6 ? Vec3(side.normalized()) : Vec3(b.unitOrthogonal());
  }
  const double surface_m = body::isGloveNode(node) ? p.glove_surface_m : p.body_surface_m;
  m.offset_segment_m = along * bone + surface_m * side;
  return m;
}

Result<body::BodyProfile> profileOf(const BodyMotionParams& params) {
  if (params.profile) {
    if (Status s = params.profile->validate(); !s) return s.error();
    return *params.profile;
  }
  return body::BodyProfile::fromHeight(params.height_m);
}

}  // namespace

BodyMotion::BodyMotion(std::shared_ptr<const BodyTrack> track, std::shared_ptr<const body::Skeleton> skeleton,
                       const BodyMotionParams& params, std::optional<CalibrationRoutineParams> routine)
    : track_(std::move(track)),
      skeleton_(std::move(skeleton)),
      params_(params),
      shapes_(*skeleton_),
      routine_(routine) {
  if (params_.gestures) {
    default_gestures_ = params_.gestures;
  } else if (params_.finger_motion == FingerMotion::Gestures) {
    default_gestures_ = GestureTimeline::showcase();
  }
  for (std::size_t c = 0; c < body::kChannelCount; ++c) {
    if (const auto node = params_.sensor_map.nodeOfChannel(body::Channel(c))) {
      mountings_[c] = drawMounting(*skeleton_, params_.mounting, params_.seed, *node);
    }
  }
}

Result<BodyMotion> BodyMotion::fromTrack(std::shared_ptr<const BodyTrack> track, const BodyMotionParams& params) {
  return make(std::move(track), params, false);
}

Result<BodyMotion> BodyMotion::make(std::shared_ptr<const BodyTrack> track, const BodyMotionParams& params,
                                    bool has_routine) {
  if (!track) return makeError(ErrorCode::InvalidArgument, "no body track");
  if (params.gestures) {
    if (Status s = params.gestures->validate(); !s) return s.error();
  }
  const CalibrationRoutineParams& r = params.calibration;
  if (!(r.still_s >= 1.0) || !(r.moves_s >= 8.0) || !(r.final_pose_s >= 1.0) || !(r.blend_s > 0.0) ||
      !std::isfinite(r.duration_s() + r.blend_s)) {
    return makeError(ErrorCode::InvalidArgument,
                     "the calibration routine needs still and final poses of >= 1 s, moves of >= 8 s and a blend "
                     "of > 0 s");
  }
  if (!(params.difference_step_s > 0.0) || params.difference_step_s > 0.1) {
    return makeError(ErrorCode::InvalidArgument, "the difference step must be in (0, 0.1] s");
  }
  if (!(params.mounting.min_angle_deg >= 0.0) || !(params.mounting.max_angle_deg >= params.mounting.min_angle_deg)) {
    return makeError(ErrorCode::InvalidArgument, "the mounting angles must satisfy 0 <= min <= max");
  }
  auto profile = profileOf(params);
  if (!profile) return profile.error();
  auto skeleton = std::make_shared<const body::Skeleton>(*profile);
  std::optional<CalibrationRoutineParams> routine;
  if (has_routine || params.calibration_routine) routine = params.calibration;
  if (params.calibration_routine && !has_routine) {
    track = makeSequenceTrack(makeCalibrationTrack(*skeleton, params.forward_heading_rad, params.calibration),
                              std::move(track), params.calibration);
  }
  return BodyMotion(std::move(track), std::move(skeleton), params, routine);
}

Result<BodyMotion> BodyMotion::builtin(std::string_view name, const BodyMotionParams& params) {
  auto profile = profileOf(params);
  if (!profile) return profile.error();
  if (name == "calibration" || name == "demo") {
    const body::Skeleton skeleton(*profile);
    auto routine = makeCalibrationTrack(skeleton, params.forward_heading_rad, params.calibration);
    if (name == "calibration") return make(std::move(routine), params, true);
    return make(makeSequenceTrack(std::move(routine), makeDemoActionTrack(skeleton, params.forward_heading_rad),
                                  params.calibration),
                params, true);
  }
  auto track = makeBuiltinTrack(name, body::Skeleton(*profile), params.forward_heading_rad);
  if (!track) return track.error();
  return fromTrack(*track, params);
}

Result<BodyMotion> BodyMotion::fromBvhText(std::string_view text, const BodyMotionParams& params,
                                           const std::atomic<bool>* stop) {
  auto profile = profileOf(params);
  if (!profile) return profile.error();
  auto clip = body::parseBvh(text, stop);
  if (!clip) return clip.error();
  ClipTrackParams cp;
  cp.knot_spacing_s = params.clip_knot_spacing_s;
  cp.loop_blend_s = params.clip_loop_blend_s;
  cp.heading_rad = params.forward_heading_rad;
  cp.retarget_map = params.retarget_map;
  auto track = makeClipTrack(*clip, body::Skeleton(*profile), cp);
  if (!track) return track.error();
  return fromTrack(*track, params);
}

Result<BodyMotion> BodyMotion::fromSpec(std::string_view spec, const BodyMotionParams& params,
                                        const std::atomic<bool>* stop) {
  if (spec.substr(0, kBuiltinPrefix.size()) == kBuiltinPrefix) {
    return builtin(spec.substr(kBuiltinPrefix.size()), params);
  }
  const std::string path(spec);
  std::error_code ec;
  const std::uintmax_t size = std::filesystem::file_size(path, ec);
  if (!ec && size > kMaxMotionFileBytes) {
    return makeError(ErrorCode::InvalidArgument, "motion file '" + path + "': " + std::to_string(size >> 20) +
                                                     " MiB; at most " + std::to_string(kMaxMotionFileBytes >> 20) +
                                                     " MiB are read");
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    return makeError(ErrorCode::NotFound, "cannot open the motion file '" + path +
                                              "' (expected a BVH file or builtin:NAME)");
  }
  std::stringstream text;
  text << in.rdbuf();
  if (in.bad()) return makeError(ErrorCode::Io, "cannot read the motion file '" + path + "'");
  auto motion = fromBvhText(text.str(), params, stop);
  if (!motion) {
    return makeError(motion.error().code, "motion file '" + path + "': " + motion.error().message);
  }
  return motion;
}

std::optional<GestureState> BodyMotion::gestureOf(body::Side side, double t_s) const {
  std::optional<GestureState> state = track_->gesture(side, t_s);
  if (state || !default_gestures_) return state;
  // A clip that carries this hand's fingers moves them itself: no named gesture is shown.
  const body::NodeMask driven = track_->driven();
  bool fingers_driven = true;
  for (std::size_t f = 0; f < body::kFingerCount; ++f) {
    for (std::size_t j = 0; j < body::kPhalanxCount; ++j) {
      fingers_driven = fingers_driven && driven.test(body::index(body::fingerNode(side, static_cast<body::Finger>(f), j)));
    }
  }
  if (fingers_driven) return std::nullopt;
  state = default_gestures_->state(side, t_s);
  if (routine_) {
    // After the routine the motion's gestures fade in from the routine's flat hands.
    const double since_s = t_s - routine_->motionStart_s();
    if (since_s < routine_->blend_s) state->flat_share = 1.0 - smootherstep(since_s / routine_->blend_s);
  }
  return state;
}

BodyMotion::Instant BodyMotion::evaluate(double t_s) const {
  BodyPose pose = track_->pose(t_s);
  Instant out;
  out.t_s = t_s;
  const body::NodeMask driven = track_->driven();
  bool cycle = false;
  for (const body::Side side : {body::Side::Left, body::Side::Right}) {
    const std::optional<GestureState> state = gestureOf(side, t_s);
    out.gestures[side == body::Side::Left ? 0 : 1] = state;
    if (!state) {
      cycle = true;
      continue;
    }
    const HandShape shape = shapeOf(shapes_, side, *state);
    const PhalanxTurns turns = phalanxTurns(*skeleton_, side, shape);
    for (std::size_t f = 0; f < body::kFingerCount; ++f) {
      for (std::size_t j = 0; j < body::kPhalanxCount; ++j) {
        const body::NodeId node = body::fingerNode(side, static_cast<body::Finger>(f), j);
        if (driven.test(body::index(node))) continue;
        const std::size_t parent = body::index(*body::parentOf(node));
        pose.q_world_segment[body::index(node)] = pose.q_world_segment[parent] * turns[f][j];
      }
    }
  }
  if (cycle) applyFingerCycle(params_.fingers, t_s, driven, pose.q_world_segment);
  out.q_world_segment = pose.q_world_segment;
  out.joints = body::forwardKinematics(*skeleton_, pose.q_world_segment, pose.root_m);
  return out;
}

Vec3 BodyMotion::sensorPosition(const Instant& at, const SensorMounting& m) const {
  const std::size_t n = body::index(m.node);
  return at.joints.joint_m[n] + at.q_world_segment[n] * m.offset_segment_m;
}

SensorKinematics BodyMotion::sensorKinematics(const Instant& before, const Instant& now, const Instant& after,
                                              const SensorMounting& m) const {
  const double h = params_.difference_step_s;
  const std::size_t n = body::index(m.node);
  SensorKinematics k;
  k.q_world_sensor = now.q_world_segment[n] * m.q_segment_sensor;
  // The turn from t-h to t+h in the segment frame, over 2h: the segment-frame rate; the sensor frame is fixed on
  // the segment, so its rate is the same vector in sensor axes.
  const Vec3 omega_segment = (before.q_world_segment[n].inverse() * after.q_world_segment[n]).log() / (2.0 * h);
  k.angular_velocity_sensor_rad_s = m.q_segment_sensor.inverse() * omega_segment;
  const Vec3 position = sensorPosition(now, m);
  k.linear_acceleration_world_m_s2 = (sensorPosition(after, m) - 2.0 * position + sensorPosition(before, m)) / (h * h);
  k.position_m = position;
  k.field_world_uT = magneticField_uT(params_.magnetic, position, now.t_s);
  return k;
}

SensorTruth BodyMotion::sensorTruth(const Instant& before, const Instant& now, const Instant& after,
                                    const SensorMounting& m) const {
  const SensorKinematics k = sensorKinematics(before, now, after, m);
  SensorTruth out;
  out.node = m.node;
  out.q_world_sensor = k.q_world_sensor;
  out.angular_velocity_sensor_rad_s = k.angular_velocity_sensor_rad_s;
  out.specific_force_sensor_m_s2 = specificForce_sensor_m_s2(k);
  out.field_sensor_uT = k.q_world_sensor.inverse() * k.field_world_uT;
  out.position_m = k.position_m;
  return out;
}

SensorKinematics BodyMotion::kinematics(std::size_t channel, double t_s) const {
  assert(channel < body::kChannelCount);
  const auto& m = mountings_[channel];
  if (!m) return SensorKinematics{};
  const double h = params_.difference_step_s;
  return sensorKinematics(evaluate(t_s - h), evaluate(t_s), evaluate(t_s + h), *m);
}

void BodyMotion::sampleAll(double t_s, std::span<SensorKinematics> out) const {
  const double h = params_.difference_step_s;
  const Instant before = evaluate(t_s - h);
  const Instant now = evaluate(t_s);
  const Instant after = evaluate(t_s + h);
  for (std::size_t c = 0; c < out.size(); ++c) {
    const auto* m = c < mountings_.size() && mountings_[c] ? &*mountings_[c] : nullptr;
    out[c] = m != nullptr ? sensorKinematics(before, now, after, *m) : SensorKinematics{};
  }
}

BodyTruth BodyMotion::truth(double t_s) const {
  const double h = params_.difference_step_s;
  const Instant before = evaluate(t_s - h);
  const Instant now = evaluate(t_s);
  const Instant after = evaluate(t_s + h);
  BodyTruth out;
  out.t_s = t_s;
  out.q_world_segment = now.q_world_segment;
  out.joints = now.joints;
  out.gestures = now.gestures;
  for (std::size_t c = 0; c < body::kChannelCount; ++c) {
    if (mountings_[c]) out.sensors[c] = sensorTruth(before, now, after, *mountings_[c]);
  }
  return out;
}

}  // namespace imucap::sim
