#include "simulator.hpp"

#include "imucap/body/configuration.hpp"
#include "imucap/body/sensor_map.hpp"
#include "imucap/sim/body_motion.hpp"

#include <cmath>
#include <cstring>
#include <string>

namespace imucap::capi {
namespace {

// IMUCAP_CONFIGURATION_* index body::kSuitConfigurations.
static_assert(body::kSuitConfigurations[IMUCAP_CONFIGURATION_FULL] == body::SuitConfiguration::Full);
static_assert(body::kSuitConfigurations[IMUCAP_CONFIGURATION_UPPER] == body::SuitConfiguration::Upper);
static_assert(body::kSuitConfigurations[IMUCAP_CONFIGURATION_LOWER] == body::SuitConfiguration::Lower);
static_assert(body::kSuitConfigurations[IMUCAP_CONFIGURATION_HANDS] == body::SuitConfiguration::Hands);
static_assert(body::kSuitConfigurations[IMUCAP_CONFIGURATION_LEFT_HAND] == body::SuitConfiguration::LeftHand);
static_assert(body::kSuitConfigurations[IMUCAP_CONFIGURATION_RIGHT_HAND] == body::SuitConfiguration::RightHand);

/// 0 at s <= 0, 1 at s >= 1, with zero first and second derivatives at both ends.
double smootherStep(double s) {
  if (s <= 0.0) return 0.0;
  if (s >= 1.0) return 1.0;
  return s * s * s * (s * (6.0 * s - 15.0) + 10.0);
}

/// The pose of `from` before t1, of `to` after t2, and a smooth blend between.
class BlendTrack final : public sim::BodyTrack {
 public:
  BlendTrack(std::shared_ptr<const sim::BodyMotion> from, std::shared_ptr<const sim::BodyMotion> to, double t1_s,
             double t2_s)
      : from_(std::move(from)), to_(std::move(to)), t1_s_(t1_s), t2_s_(t2_s) {}

  sim::BodyPose pose(double t_s) const override {
    const double w = smootherStep((t_s - t1_s_) / (t2_s_ - t1_s_));
    if (w <= 0.0) return poseOf(*from_, t_s);
    if (w >= 1.0) return poseOf(*to_, t_s);
    const sim::BodyPose a = poseOf(*from_, t_s);
    const sim::BodyPose b = poseOf(*to_, t_s);
    // Joint by joint (each segment relative to its parent, parents first): the two poses' joint rotations are far
    // from half a turn apart, so the shorter arc never switches sides while both poses move (a slerp of the world
    // orientations could, and jump).
    sim::BodyPose out;
    const auto& qa = a.q_world_segment;
    const auto& qb = b.q_world_segment;
    out.q_world_segment[0] = Quat::slerp(qa[0], qb[0], w);
    for (std::size_t i = 1; i < body::kNodeCount; ++i) {
      const std::size_t p = body::index(*body::parentOf(body::nodeAt(i)));
      out.q_world_segment[i] =
          out.q_world_segment[p] * Quat::slerp(qa[p].inverse() * qa[i], qb[p].inverse() * qb[i], w);
    }
    out.root_m = (1.0 - w) * a.root_m + w * b.root_m;
    return out;
  }
  body::NodeMask driven() const override { return body::allNodesMask(); }

 private:
  static sim::BodyPose poseOf(const sim::BodyMotion& motion, double t_s) {
    const sim::BodyTruth truth = motion.truth(t_s);
    sim::BodyPose pose;
    pose.q_world_segment = truth.q_world_segment;
    pose.root_m = truth.joints.joint_m[body::index(body::NodeId::Pelvis)];
    return pose;
  }

  std::shared_ptr<const sim::BodyMotion> from_;
  std::shared_ptr<const sim::BodyMotion> to_;
  double t1_s_;
  double t2_s_;
};

/// Before the blend: the T-pose motion itself; during: the blend (it evaluates both motions, so it costs more);
/// after: the motion itself. Outside the blend window (widened by the difference step) the three agree exactly.
class HoldThenMotion final : public sim::MotionSource {
 public:
  HoldThenMotion(std::shared_ptr<const sim::BodyMotion> hold, std::shared_ptr<const sim::BodyMotion> blend,
                 std::shared_ptr<const sim::BodyMotion> motion, double t1_s, double t2_s, double margin_s)
      : hold_(std::move(hold)),
        blend_(std::move(blend)),
        motion_(std::move(motion)),
        t1_s_(t1_s - margin_s),
        t2_s_(t2_s + margin_s) {}

  sim::SensorKinematics kinematics(std::size_t channel, double t_s) const override {
    return at(t_s).kinematics(channel, t_s);
  }
  void sampleAll(double t_s, std::span<sim::SensorKinematics> out) const override { at(t_s).sampleAll(t_s, out); }

 private:
  const sim::MotionSource& at(double t_s) const {
    if (t_s < t1_s_) return *hold_;
    if (t_s > t2_s_) return *motion_;
    return *blend_;
  }

  std::shared_ptr<const sim::BodyMotion> hold_;
  std::shared_ptr<const sim::BodyMotion> blend_;
  std::shared_ptr<const sim::BodyMotion> motion_;
  double t1_s_;
  double t2_s_;
};

Error invalid(std::string message) { return makeError(ErrorCode::InvalidArgument, std::move(message)); }

}  // namespace

Result<std::shared_ptr<const sim::MotionSource>> holdThenMotion(const sim::BodyMotionParams& params,
                                                               std::shared_ptr<const sim::BodyMotion> motion,
                                                               double hold_s) {
  auto tpose = sim::BodyMotion::builtin("tpose", params);
  if (!tpose) return tpose.error();
  auto hold = std::make_shared<const sim::BodyMotion>(std::move(tpose).value());
  auto track = std::make_shared<const BlendTrack>(hold, motion, hold_s, hold_s + kHoldBlend_s);
  auto blend = sim::BodyMotion::fromTrack(track, params);
  if (!blend) return blend.error();
  return std::shared_ptr<const sim::MotionSource>(std::make_shared<const HoldThenMotion>(
      hold, std::make_shared<const sim::BodyMotion>(std::move(blend).value()), std::move(motion), hold_s,
      hold_s + kHoldBlend_s, 2.0 * params.difference_step_s));
}

Result<sim::SuitParams> simulatorParams(const imucap_simulator_config& config, std::uint16_t discovery_port) {
  const auto motion_end = static_cast<const char*>(std::memchr(config.motion, '\0', sizeof(config.motion)));
  if (motion_end == nullptr) return invalid("the simulator's motion text is not NUL-terminated");
  const std::string motion(config.motion, motion_end);
  if (!(config.height_m >= 0.5f && config.height_m <= 2.5f)) {
    return invalid("the simulated performer's height must be 0.5..2.5 m, not " + std::to_string(config.height_m));
  }
  if (!(config.hold_tpose_s >= 0.0f && config.hold_tpose_s <= 3600.0f)) {
    return invalid("hold_tpose_s must be 0..3600 s, not " + std::to_string(config.hold_tpose_s));
  }

  if (config.configuration >= body::kSuitConfigurations.size()) {
    return invalid("configuration must be IMUCAP_CONFIGURATION_FULL..IMUCAP_CONFIGURATION_RIGHT_HAND (0..5), not " +
                   std::to_string(config.configuration));
  }

  sim::SuitParams p;
  p.name = "imucap-builtin-sim";
  p.fitted_mask = body::SensorMap::defaultMap().channelMask(
      body::nodesOf(body::kSuitConfigurations[config.configuration]));
  p.broadcast = false;
  p.discovery_port = discovery_port;
  p.announce_targets = {"127.0.0.1:" + std::to_string(discovery_port)};
  p.announce_interval_s = 0.25;
  p.sample_rate_hz = config.sample_rate_hz;
  p.seed = config.seed;

  const bool simple = motion == "still" || motion == "slow-rotation";
  if (simple) {
    if (config.hold_tpose_s > 0.0f) {
      return invalid("hold_tpose_s needs a body motion (builtin:NAME or a BVH file), not '" + motion + "'");
    }
    p.motion = motion == "still" ? sim::MotionKind::Still : sim::MotionKind::SlowRotation;
  } else {
    if (motion.empty()) {
      return invalid("no simulator motion: expected builtin:idle, builtin:tpose, builtin:spin, a BVH file, still "
                     "or slow-rotation");
    }
    sim::BodyMotionParams body;
    body.height_m = config.height_m;
    body.seed = config.seed;
    auto loaded = sim::BodyMotion::fromSpec(motion, body);
    if (!loaded) return loaded.error();
    auto shared = std::make_shared<const sim::BodyMotion>(std::move(loaded).value());
    if (config.hold_tpose_s > 0.0f) {
      auto held = holdThenMotion(body, std::move(shared), static_cast<double>(config.hold_tpose_s));
      if (!held) return held.error();
      p.motion_source = std::move(held).value();
    } else {
      p.motion_source = std::move(shared);
    }
  }
  if (Status s = sim::validateParams(p); !s) return s.error();
  return p;
}

}  // namespace imucap::capi
