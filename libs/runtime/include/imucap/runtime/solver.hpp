#pragma once
// The solve of one frame, deterministic and single-threaded: raw frame -> sensor map -> per-node calibration ->
// orientation filter -> sensor-to-segment alignment -> segment orientations (undriven rule) -> floor contact ->
// forward kinematics -> hands (gestures, contacts, grab/carry/release) -> Snapshot.
//
// The Session runs it on its processing thread; replay and `imucap eval sim` run it on theirs. Commands (calibration
// steps, scene loads) are applied between frames; replay re-applies them before the same frames, so a recording
// solves to the same result bit for bit.

#include "imucap/body/alignment.hpp"
#include "imucap/body/floor_contact.hpp"
#include "imucap/body/kinematics.hpp"
#include "imucap/body/profile.hpp"
#include "imucap/body/sensor_map.hpp"
#include "imucap/core/result.hpp"
#include "imucap/fusion/calibration.hpp"
#include "imucap/fusion/calibration_fit.hpp"
#include "imucap/fusion/hinge_axis.hpp"
#include "imucap/fusion/orientation_filter.hpp"
#include "imucap/interact/interaction.hpp"
#include "imucap/protocol/messages.hpp"
#include "imucap/runtime/snapshot.hpp"

#include <array>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <variant>
#include <vector>

namespace imucap::runtime {

/// Gaps in a fitted node's data: a dropout, lost frames, a network cut (docs/runtime.md, "Faults"). Without a
/// sample the node's segment is held at its last rotation on its parent (flagged Stale, and Lost once the gap is
/// longer than lost_after_s). A sample after a shorter gap is bridged: the filter integrates every missing sample
/// period (OrientationFilter::update(sample, periods)), and the segment goes on from the bridged pose. When samples
/// come back after more than reacquire_after_s, the node's filter
/// reacquires its inclination and heading at once (fusion::OrientationFilter::reacquire), and the segment turns from
/// where it was held to the sensor's pose over return_blend_s, so the pose does not jump.
struct DataGapParams {
  double reacquire_after_s = 0.25;
  double return_blend_s = 0.25;
  double lost_after_s = 1.0;
};

/// The joints' constraints on the live segments (docs/runtime.md, "Joint constraints"). Indoors the field differs
/// from one sensor to the next (steel in the floor, a magnet near a hand), and each filter's heading follows its own
/// magnetometer. A hinge joint (the knees, the fingers' middle and end joints: body::Skeleton::hingeAxis) fixes its
/// child's heading relative to its parent without any field: its axis is one line in the world, seen by both
/// sensors. After an alignment, each hinge's child turns about the vertical towards the heading that lays its view
/// of the axis onto its parent's (the axes the Mag step measured, else the skeleton's through the mountings).
struct JointConstraintParams {
  bool hinges = true;
  /// Time constant of a hinge's heading correction, s: each frame turns the child by dt / tau * weight of the way,
  /// the weight being how horizontal the axis is seen from both sensors (0..1: a vertical axis says nothing).
  double hinge_heading_tau_s = 0.5;
  /// The largest turn a hinge gives its child, rad: a disturbance turns one sensor's heading against its
  /// neighbour's by tens of degrees at most, while an axis fitted wrong could ask for any turn.
  double max_hinge_turn_rad = degToRad(45.0);
};

struct SolverParams {
  double sample_rate_hz = 200.0;            ///< the suit's rate (Hello); the filters' sample rate
  std::uint8_t mag_rate_hz = 100;           ///< the magnetometer's (Hello); the filters' field rate
  protocol::SensorRanges ranges{16, 2000};  ///< full-scale ranges (Hello), for the raw -> SI conversion
  fusion::OrientationFilterParams filter;   ///< the filters' tuning (their rates are the two above)
  body::BodyProfile profile;
  body::SensorMap sensor_map = body::SensorMap::defaultMap();
  body::AlignmentParams alignment;
  body::FloorContactParams floor;
  interact::InteractionParams interaction;
  double gyro_calibration_s = 3.0;          ///< Gyro step: how long to hold still
  double mag_calibration_s = 20.0;          ///< Mag step: how long to collect the field
  double pose_calibration_s = 3.0;          ///< TPose/NPose step: how long to hold the pose
  body::UndrivenParams undriven;            ///< the rule for segments without a sensor
  DataGapParams gaps;                       ///< segments whose sensor has no data for a while
  /// Where a glove goes when no sensor of its arm (shoulder, upper arm, forearm) has delivered data: gloves only,
  /// one glove (docs/body.md "Hands without arms"); a tracker pose (SetHandPose) takes precedence.
  body::HandPlacementParams hand_placement;
  fusion::GyroBiasParams gyro_bias;         ///< Gyro step: rest detection (at the rate the samples arrived)
  fusion::MagFitParams mag_fit;             ///< Mag step: the ellipsoid fit's limits
  /// Mag step: also fit each gyroscope's sensitivity matrix (scale and cross-axis) against the calibrated field
  /// turning during the moves. A sensor whose fit is refused keeps its matrix (the step still succeeds).
  bool fit_gyro_sensitivity = true;
  fusion::GyroSensitivityParams gyro_sensitivity;
  /// Mag step: also fit the axis of each hinge joint (knees, the fingers' middle and end joints:
  /// body::Skeleton::hingeAxis) in the frames of its two sensors from the moves (fusion/hinge_axis.hpp); a pose step
  /// afterwards takes the body's heading from them (body::HeadingSource::AllSensors). A joint whose fit is refused
  /// has no axis (the step still succeeds).
  bool fit_hinge_axes = true;
  fusion::HingeAxisParams hinge_axes;
  JointConstraintParams joints;             ///< hinge constraints on the live segments
  body::StillnessParams stillness;          ///< TPose/NPose step: how still the pose must be held
  /// false (default): a channel's magnetometer is used (9-axis) only once it has a hard/soft-iron calibration;
  /// before that it runs 6-axis, since an uncalibrated field (hundreds of uT of hard iron) gives a wrong heading.
  bool use_uncalibrated_mag = false;
};

// ---- Commands: applied between two frames (recorded with the index of the frame they precede) ----------------

/// Starts a calibration step (docs/calibration.md); Busy while another one runs.
struct Calibrate {
  CalibrationStep step = CalibrationStep::Gyro;
};
/// Ends a running calibration step without a result.
struct CancelCalibration {};
/// Replaces the scene ("" none).
struct LoadScene {
  std::string scene_json;  ///< the scene (recorded) ...
  /// ... and, when the caller parsed it already (off the processing thread), the parsed scene_json; null: the
  /// solver parses scene_json. Not recorded: a replay parses the recorded JSON.
  std::shared_ptr<const interact::Scene> scene;
};
/// Sets one hardware channel's calibration (read from the suit, or restored when a recording starts).
struct SetCalibration {
  body::Channel channel;
  fusion::SensorCalibration calibration;
};
/// Forgets the sensor-to-segment alignment.
struct ResetAlignment {};
/// Restores an alignment found earlier (the session uses it when a recording starts).
struct SetAlignment {
  body::Alignment alignment;
};
/// Restores orientation filter and floor contact states (likewise): per node, its filter's whole state; and the
/// floor contact's.
struct SetFilterState {
  std::vector<std::pair<body::NodeId, fusion::OrientationFilterState>> filters;
  std::optional<body::FloorContactState> floor;
};
/// A hand's pose from another tracker (a VR controller): its wrist, and its orientation when given, replace the
/// placement of a hand whose arm is not tracked; without a pose the hand returns to its place.
struct SetHandPose {
  body::Side side = body::Side::Left;  ///< Left or Right ...
  std::optional<body::HandPose> pose;  ///< ... and the tracker's pose; empty: released
};

using SolverCommand = std::variant<Calibrate, CancelCalibration, LoadScene, SetCalibration, ResetAlignment,
                                   SetAlignment, SetFilterState, SetHandPose>;

/// Checks a tracker's hand pose: finite numbers, the wrist within 1 km of the origin. Errors: InvalidArgument.
Status validateHandPose(const body::HandPose& pose);

/// What a finished calibration step produced, for storing on the suit (per hardware channel).
struct CalibrationUpdate {
  std::vector<std::pair<body::Channel, fusion::SensorCalibration>> channels;
};

/// JSON forms, used by recordings (the settings block and command records) and the C ABI. Every field of
/// SolverParams that changes the result is written; reading fills missing fields with the defaults.
std::string toJson(const SolverParams& params);
Result<SolverParams> solverParamsFromJson(std::string_view json);
std::string toJson(const SolverCommand& command);
Result<SolverCommand> solverCommandFromJson(std::string_view json);

namespace detail {
class SolverImpl;
}

class Solver {
 public:
  /// `scene_json` empty: no objects. Fails on a bad scene or parameters.
  static Result<std::unique_ptr<Solver>> create(const SolverParams& params, const std::string& scene_json = {});
  ~Solver();
  Solver(const Solver&) = delete;
  Solver& operator=(const Solver&) = delete;

  /// Applies a command before the next frame. Errors: InvalidArgument (bad scene, channel), Busy-like
  /// InvalidArgument when a calibration step is already running.
  Status apply(const SolverCommand& command);

  /// Solves one frame (in sequence order; lost frames are simply missing) and writes every part of `out` that the
  /// solver owns (all but hardware and recording). `out` is fully overwritten, nothing is allocated.
  void solve(const protocol::DataFrame& frame, Snapshot& out);

  /// Takes the calibration produced by the last finished Gyro/Mag step (once; empty when none is pending).
  std::optional<CalibrationUpdate> takeCalibrationUpdate();

  /// The per-channel calibration in use (a channel out of range: the last channel's).
  const fusion::SensorCalibration& calibration(body::Channel channel) const;
  const body::Alignment* alignment() const;
  const SolverParams& params() const;
  /// The orientation filter state of a node; nullptr before the node's first sample.
  const fusion::OrientationFilterState* filterState(body::NodeId node) const;
  const body::FloorContactState& floorState() const;
  /// The tracker pose of a hand (0 left, 1 right) set by SetHandPose; empty when none is set.
  const std::optional<body::HandPose>& handPose(std::size_t hand) const;
  /// The scene in use, as it was loaded ("" none).
  const std::string& sceneJson() const;

 private:
  explicit Solver(std::unique_ptr<detail::SolverImpl> impl);
  std::unique_ptr<detail::SolverImpl> impl_;
};

}  // namespace imucap::runtime
