#pragma once
// Body-driven motion: every sensor of the suit rides on a segment of a moving skeleton, so the raw data come from
// one ground-truth body motion (a retargeted BVH clip or a builtin procedural motion) instead of independent
// per-sensor rotations. docs/sim.md gives the frames and formulas.
//
// Frames: world ENU (x east, y north, z up, metres); segment frames as in libs/body (they coincide with the body
// frame x forward, y left, z up in the T-pose); each sensor's frame is fixed on its segment by q_segment_sensor.

#include "imucap/body/kinematics.hpp"
#include "imucap/body/profile.hpp"
#include "imucap/body/retarget.hpp"
#include "imucap/body/sensor_map.hpp"
#include "imucap/body/skeleton.hpp"
#include "imucap/body/topology.hpp"
#include "imucap/core/math.hpp"
#include "imucap/core/result.hpp"
#include "imucap/sim/hand_gestures.hpp"
#include "imucap/sim/magnetic_field.hpp"
#include "imucap/sim/motion.hpp"
#include "imucap/sim/performances.hpp"
#include "imucap/sim/sensor_model.hpp"

#include <array>
#include <atomic>
#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace imucap::sim {

/// One instant of a body motion.
struct BodyPose {
  body::SegmentOrientations q_world_segment{};  ///< every node's q_world_segment
  Vec3 root_m = Vec3::Zero();                   ///< the pelvis joint (hip-joint centre), world, metres
};

/// Ground-truth motion of the whole body over time. pose(t) must be defined for every t (looping as it likes)
/// and twice differentiable in t: the sensors' rates and accelerations are taken from it by differences.
class BodyTrack {
 public:
  virtual ~BodyTrack() = default;
  virtual BodyPose pose(double t_s) const = 0;
  /// The nodes the track moves itself; the other phalanges get the finger motion (gestures or the finger cycle).
  virtual body::NodeMask driven() const = 0;
  /// The track's own finger gestures (the calibration routine, the demo); empty: the finger motion of
  /// BodyMotionParams applies.
  virtual std::optional<GestureState> gesture(body::Side /*side*/, double /*t_s*/) const { return std::nullopt; }
};

/// The procedural finger motion: every finger of both hands flexes open -> fist -> open, smoothly
/// (angle = max * (1 - cos(2 pi t / period)) / 2). Flexion is a turn about the phalanx's x axis relative to its
/// parent (negative for the left hand, positive for the right, docs/body.md); the thumb curls about its y axis.
struct FingerCycleParams {
  double period_s = 4.0;               ///< one open -> fist -> open cycle, seconds
  double right_hand_delay_s = 1.0;     ///< the right hand runs this much behind the left
  std::array<double, 3> finger_max_deg{70.0, 90.0, 60.0};  ///< index..little: proximal, middle, distal joint
  std::array<double, 3> thumb_max_deg{20.0, 40.0, 50.0};   ///< thumb: metacarpal, proximal, distal joint
};

/// How each sensor sits on its segment, drawn per node from the seed.
struct MountingParams {
  double min_angle_deg = 3.0;    ///< q_segment_sensor is a turn about a uniform random axis by an angle drawn
  double max_angle_deg = 25.0;   ///< uniformly in [min, max] degrees away from nominal (axes parallel)
  double along_min = 0.3;        ///< the sensor sits this fraction of the way along the bone...
  double along_max = 0.6;
  double body_surface_m = 0.04;  ///< ...and this far off the bone axis (body segments), metres
  double glove_surface_m = 0.008;  ///< ...or this far (hand and phalanges), metres
};

/// What moves the phalanges a track does not drive itself: named gestures (a GestureTimeline) or the open -> fist
/// cycle of FingerCycleParams.
enum class FingerMotion : std::uint8_t { Gestures, Cycle };

struct BodyMotionParams {
  double height_m = 1.75;                    ///< the performer, when `profile` is not given
  std::optional<body::BodyProfile> profile;  ///< measured segment lengths (overrides height_m)
  body::SensorMap sensor_map = body::SensorMap::defaultMap();  ///< hardware channel -> node
  MountingParams mounting;
  /// Gestures (default): the track's own gestures, else `gestures`, else GestureTimeline::showcase(). Cycle: the
  /// finger cycle wherever the track has no gestures of its own.
  FingerMotion finger_motion = FingerMotion::Gestures;
  std::optional<GestureTimeline> gestures;   ///< when set, used everywhere (also over the track's own gestures)
  FingerCycleParams fingers;
  /// The field around the performer: the Earth's, plus optional ferrous objects (sensors and truth).
  MagneticEnvironment magnetic;
  /// Put the calibration routine (performances.hpp) in front of the motion: the motion starts at
  /// calibration.motionStart_s() and fades in from the routine's final T-pose over calibration.blend_s.
  bool calibration_routine = false;
  CalibrationRoutineParams calibration;
  std::uint64_t seed = 1;                    ///< mountings
  /// Half width of the central differences for angular velocity and acceleration, seconds.
  double difference_step_s = 0.004;
  /// Clips: knot spacing of the cubic B-spline through the clip (it smooths the clip's frame-to-frame jitter,
  /// which a second difference would blow up), seconds.
  double clip_knot_spacing_s = 1.0 / 30.0;
  /// Clips: the end pose blends into the start pose over this long before the clip starts again, seconds.
  double clip_loop_blend_s = 0.5;
  /// Clips: the user's retarget map (`--retarget-map FILE`) over the guessed one; a builtin motion ignores it.
  body::RetargetOverrides retarget_map;
  /// The heading the motion faces at the start (counter-clockwise from east, radians; pi/2 = north).
  double forward_heading_rad = 0.5 * kPi;
};

/// Where sensor c sits.
struct SensorMounting {
  body::NodeId node = body::NodeId::Pelvis;
  Quat q_segment_sensor;                     ///< sensor frame -> segment frame
  Vec3 offset_segment_m = Vec3::Zero();      ///< from the node's joint, segment frame, metres
};

/// The true state of one sensor.
struct SensorTruth {
  std::optional<body::NodeId> node;             ///< empty: the channel carries no node (the values are zero)
  Quat q_world_sensor;
  Vec3 angular_velocity_sensor_rad_s = Vec3::Zero();
  Vec3 specific_force_sensor_m_s2 = Vec3::Zero();  ///< a - g in the sensor frame (reads +g up at rest)
  Vec3 field_sensor_uT = Vec3::Zero();          ///< the magnetic field in the sensor frame (Earth + objects)
  Vec3 position_m = Vec3::Zero();               ///< world
};

/// Ground truth of the whole suit at one instant.
struct BodyTruth {
  double t_s = 0.0;
  body::SegmentOrientations q_world_segment{};
  body::JointPositions joints;
  std::array<SensorTruth, body::kChannelCount> sensors{};  ///< by hardware channel
  /// The finger gesture of each hand ([0] left, [1] right); empty under the finger cycle (or fingers from a clip).
  std::array<std::optional<GestureState>, 2> gestures{};
};

/// The builtin motions: "tpose" (still T-pose, fingers straight), "idle" (standing with arms down, gentle sway,
/// arm swing, head turns; finger gestures), "spin" (the T-pose turning on the spot about the vertical through the
/// pelvis joint at 90 deg/s, fingers straight; every sensor moves on a horizontal circle), "calibration" (the
/// calibration routine, then the T-pose held), "demo" (the calibration routine, then the demo's actions, looping).
std::vector<std::string_view> builtinMotionNames();
/// The spin rate of "spin", rad/s (counter-clockwise seen from above).
inline constexpr double kSpinRate_rad_s = 0.5 * kPi;

/// The largest motion file BodyMotion::fromSpec reads (body::parseBvh takes at most body::kMaxBvhValues values).
inline constexpr std::uintmax_t kMaxMotionFileBytes = std::uintmax_t{2} << 30;

class BodyMotion final : public MotionSource {
 public:
  /// "builtin:NAME" or the path of a BVH file (read, parsed and retargeted; errors name the file). A file larger
  /// than kMaxMotionFileBytes is refused before it is read. `stop` (may be null): a stop request, which ends the
  /// reading of a long file with Cancelled.
  static Result<BodyMotion> fromSpec(std::string_view spec, const BodyMotionParams& params,
                                     const std::atomic<bool>* stop = nullptr);
  static Result<BodyMotion> builtin(std::string_view name, const BodyMotionParams& params);
  /// A BVH clip (any skeleton; retargeted onto the profile, smoothed by a B-spline, looping).
  static Result<BodyMotion> fromBvhText(std::string_view text, const BodyMotionParams& params,
                                        const std::atomic<bool>* stop = nullptr);
  /// Any track (tests, other procedural motions).
  static Result<BodyMotion> fromTrack(std::shared_ptr<const BodyTrack> track, const BodyMotionParams& params);

  SensorKinematics kinematics(std::size_t channel, double t_s) const override;
  void sampleAll(double t_s, std::span<SensorKinematics> out) const override;

  /// Everything true at t_s: segment orientations (fingers included), joint positions, every sensor, gestures.
  BodyTruth truth(double t_s) const;
  /// The calibration routine at the start of the motion (builtin:calibration, builtin:demo, or
  /// params.calibration_routine); empty when the motion has none.
  const std::optional<CalibrationRoutineParams>& calibrationRoutine() const { return routine_; }

  /// The mounting of a channel; empty when the sensor map gives the channel no node.
  const std::optional<SensorMounting>& mounting(std::size_t channel) const { return mountings_[channel]; }
  const body::Skeleton& skeleton() const { return *skeleton_; }
  const BodyMotionParams& params() const { return params_; }

 private:
  struct Instant {
    double t_s = 0.0;
    body::SegmentOrientations q_world_segment;
    body::JointPositions joints;
    std::array<std::optional<GestureState>, 2> gestures{};
  };
  BodyMotion(std::shared_ptr<const BodyTrack> track, std::shared_ptr<const body::Skeleton> skeleton,
             const BodyMotionParams& params, std::optional<CalibrationRoutineParams> routine);
  static Result<BodyMotion> make(std::shared_ptr<const BodyTrack> track, const BodyMotionParams& params,
                                 bool has_routine);
  std::optional<GestureState> gestureOf(body::Side side, double t_s) const;
  Instant evaluate(double t_s) const;
  Vec3 sensorPosition(const Instant& at, const SensorMounting& m) const;
  SensorKinematics sensorKinematics(const Instant& before, const Instant& now, const Instant& after,
                                    const SensorMounting& m) const;
  SensorTruth sensorTruth(const Instant& before, const Instant& now, const Instant& after,
                          const SensorMounting& m) const;

  std::shared_ptr<const BodyTrack> track_;
  std::shared_ptr<const body::Skeleton> skeleton_;
  BodyMotionParams params_;
  std::array<std::optional<SensorMounting>, body::kChannelCount> mountings_{};
  GestureShapes shapes_;
  std::optional<GestureTimeline> default_gestures_;  ///< params.gestures, or the showcase under Gestures
  std::optional<CalibrationRoutineParams> routine_;
};

}  // namespace imucap::sim
