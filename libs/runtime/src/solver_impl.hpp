#pragma once
// The solver's private parts: the implementation class and the calibration-step runner. Internal to libs/runtime.

#include "imucap/body/kinematics.hpp"
#include "imucap/body/skeleton.hpp"
#include "imucap/fusion/calibration_fit.hpp"
#include "imucap/interact/classifier.hpp"
#include "imucap/interact/interaction.hpp"
#include "imucap/runtime/solver.hpp"

#include <array>
#include <cstring>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace imucap::runtime::detail {

/// Copies text into a fixed, NUL-terminated field (cut to fit).
template <std::size_t N>
void copyText(char (&out)[N], std::string_view text) {
  const std::size_t n = text.size() < N - 1 ? text.size() : N - 1;
  if (n > 0) std::memcpy(out, text.data(), n);
  std::memset(out + n, 0, N - n);
}

/// Raw int16 registers -> SI units in the sensor frame (protocol/units.hpp).
struct RawScale {
  double acc_m_s2_per_lsb = 0.0;
  double gyr_rad_s_per_lsb = 0.0;
  static Result<RawScale> from(const protocol::SensorRanges& ranges);
  fusion::ImuSample toSi(const protocol::NodeSample& raw, bool has_mag) const;
};

/// What one frame tells a running calibration step, per hardware channel.
struct StepInput {
  body::Channel channel;
  body::NodeId node = body::NodeId::Pelvis;
  const fusion::ImuSample* raw = nullptr;  ///< SI, before calibration
  Quat q_world_sensor;                     ///< fused, after this frame
  Vec3 gyr_rad_s = Vec3::Zero();           ///< calibrated and bias-corrected by the filter
  bool has_heading = true;                 ///< the filter takes its heading from the magnetometer
};

/// One raw sample the Mag step keeps, to fit the gyroscope against and to run the filter again once the step has
/// calibrated the sensor. Floats: the readings are int16 scaled to SI, which a float holds to 1e-7.
struct KeptSample {
  double t_s = 0.0;
  std::array<float, 9> gyr_acc_mag{};
  bool has_mag = false;

  KeptSample() = default;
  KeptSample(double t, const fusion::ImuSample& s);
  fusion::ImuSample sample() const;
};

/// One calibration step at a time: collects what it needs over the frames while it runs, then fits.
class CalibrationRun {
 public:
  /// What a finished step changes in the solver.
  struct Outcome {
    std::vector<std::pair<body::Channel, fusion::SensorCalibration>> channels;  ///< Gyro, Mag
    std::optional<body::Alignment> alignment;                                 ///< TPose, NPose
    /// Mag: the filters of these channels should run again over the step's samples (kept()) with their new
    /// calibration, from their state when the step started, so that the moves' errors do not linger.
    bool rerun_filters = false;
  };

  void start(CalibrationStep step, double duration_s);
  void cancel();
  bool running() const { return phase_ == CalibrationPhase::Running; }

  /// Before the frame's samples: marks the start time on the first frame of a step.
  void beginFrame(double t_s);
  void add(const StepInput& input);
  /// After the frame: when the step's time is up, fits and returns what changed (or fails with a message).
  std::optional<Outcome> endFrame(double t_s, const SolverParams& params,
                                  const body::ByChannel<fusion::SensorCalibration>& current);

  void fill(CalibrationSnapshot& out) const;
  void appendMessage(std::string_view text);
  /// Frees the samples a step collected (endFrame does, except after a Mag step that succeeded: its samples stay
  /// for rerun_filters until this is called).
  void releaseSamples();
  /// The Mag step's samples of one channel.
  std::span<const KeptSample> kept(body::Channel channel) const { return kept_[channel]; }
  /// The hinge axes of the last Mag step (none before one).
  const body::HingeAxes& hinges() const { return hinges_; }

 private:
  std::optional<Outcome> finish(const SolverParams& params, const body::ByChannel<fusion::SensorCalibration>& current);
  std::optional<Outcome> finishGyro(const SolverParams& params,
                                    const body::ByChannel<fusion::SensorCalibration>& current);
  std::optional<Outcome> finishMag(const SolverParams& params,
                                   const body::ByChannel<fusion::SensorCalibration>& current);
  std::optional<Outcome> finishPose(const SolverParams& params);
  struct HingeTally {
    std::size_t knees = 0;
    std::size_t fingers = 0;
    std::size_t refused = 0;
    std::string first_refusal;
  };
  /// The Mag step's hinge axes (body::Skeleton::hingeAxis): each hinge whose two sensors both delivered samples,
  /// from their rates in the same frames, calibrated with the step's new calibrations (`calibrated`, by channel).
  body::HingeAxes fitHinges(const SolverParams& params,
                            std::span<const std::pair<body::Channel, fusion::SensorCalibration>> calibrated,
                            HingeTally& tally) const;
  void fail(std::string_view message);
  void succeed(std::string_view message);
  struct SensitivityTally {
    std::size_t fitted = 0;
    std::size_t refused = 0;
    double largest = 0.0;
    std::string first_refusal;
  };
  /// The Mag step's gyroscope sensitivity fit on channel c (its raw field samples with their times), with the
  /// magnetometer calibration just fitted in `cal`;
  /// on success it goes into `cal`, else `cal` keeps its matrix and the tally says why.
  void fitSensitivity(body::Channel c, std::span<const fusion::TimedField> raw_fields, const SolverParams& params,
                      fusion::SensorCalibration& cal, SensitivityTally& tally) const;

  CalibrationStep step_ = CalibrationStep::Gyro;
  CalibrationPhase phase_ = CalibrationPhase::Idle;
  double duration_s_ = 0.0;
  double elapsed_s_ = 0.0;  ///< suit time the step ran, at its end
  std::optional<double> start_t_s_;
  float progress_ = 0.0f;
  char message_[kMessageSize]{};
  body::ByChannel<std::vector<fusion::ImuSample>> samples_;  ///< Gyro: raw samples per channel
  body::ByChannel<std::vector<KeptSample>> kept_;            ///< Mag: every raw sample per channel
  double frame_t_s_ = 0.0;                                   ///< suit time of the frame being added
  body::StillPoseRecorder pose_;
  body::HingeAxes hinges_;  ///< from the last Mag step, for the pose steps after it
};

/// What a Solver holds and does (solver.hpp says what each public member does).
class SolverImpl {
 public:
  SolverImpl(const SolverParams& params, interact::GestureModel model, interact::Scene scene,
             std::string scene_json);

  Status apply(const SolverCommand& command);
  void solve(const protocol::DataFrame& frame, Snapshot& out);
  std::optional<CalibrationUpdate> takeCalibrationUpdate();
  const fusion::SensorCalibration& calibration(body::Channel channel) const;
  const body::Alignment* alignment() const { return alignment_ ? &*alignment_ : nullptr; }
  const SolverParams& params() const { return params_; }
  const std::string& sceneJson() const { return scene_json_; }
  const fusion::OrientationFilterState* filterState(body::NodeId node) const {
    const std::size_t n = body::index(node);
    return n < kNodeCount && filter_started_[n] ? &filters_[n].state() : nullptr;
  }
  const body::FloorContactState& floorState() const { return floor_.state(); }
  const std::optional<body::HandPose>& handPose(std::size_t hand) const { return hand_poses_[hand & 1u]; }

 private:
  Status applyOne(const Calibrate& c);
  Status applyOne(const CancelCalibration& c);
  Status applyOne(const LoadScene& c);
  Status applyOne(const SetCalibration& c);
  Status applyOne(const ResetAlignment& c);
  Status applyOne(const SetAlignment& c);
  Status applyOne(const SetFilterState& c);
  Status applyOne(const SetHandPose& c);
  void solveSensors(const protocol::DataFrame& frame, Snapshot& out);
  void solveHands(double t_s, Snapshot& out);
  void fillSegments(Snapshot& out) const;
  void fillObjects(Snapshot& out);
  void applyOutcome(const CalibrationRun::Outcome& outcome);
  /// True when the channel's node now takes its heading from the magnetometer (it did not before). With `rerun`,
  /// the node's filter goes back to its state when the step began and runs again over those samples.
  bool setCalibration(body::Channel channel, const fusion::SensorCalibration& cal,
                      std::span<const KeptSample> rerun = {});
  /// What the channel's filter is given for a raw sample: calibrated, the field only when it is usable.
  fusion::ImuSample filterInput(body::Channel channel, const fusion::ImuSample& raw) const;
  /// `parsed`: scene_json parsed already (by the session, off this thread); null: parsed here.
  Status loadScene(const std::string& scene_json, const std::shared_ptr<const interact::Scene>& parsed);
  Quat mountingOf(std::size_t node) const;
  /// The hands whose arm is not tracked: at their place or their tracker's pose (changes q_world_segment_).
  body::HandAnchors placeHands(const Vec3& root_m);
  /// Segments whose data stopped are held; ones whose data came back after a gap turn back (held_).
  void holdAndReturn(double t_s);
  /// A new alignment (or none): the hinge constraints start again from it, with the last Mag step's axes.
  void alignmentChanged();
  /// The hinge constraints (JointConstraintParams) on this frame's driven segments, parents before children.
  void constrainHinges();

  SolverParams params_;
  RawScale scale_;
  body::Skeleton skeleton_;
  body::FloorContact floor_;
  interact::GestureModel model_;
  std::optional<interact::InteractionSession> interaction_;
  std::string scene_json_;

  // Hardware channels are renamed to nodes by params_.sensor_map alone.
  body::ByChannel<fusion::SensorCalibration> calibration_;

  std::vector<fusion::OrientationFilter> filters_;                     ///< by node (kNodeCount)
  std::array<bool, kNodeCount> filter_started_{};
  /// Before an alignment, a node without a usable magnetometer has no true heading: its display is turned so that
  /// its segment (through the nominal mounting) faced the undriven pelvis heading at its first sample.
  std::array<std::optional<Quat>, kNodeCount> display_turn_{};
  std::optional<body::Alignment> alignment_;
  CalibrationRun run_;
  body::HingeAxes hinges_;  ///< the axes the hinge constraints use (the Mag step's, taken with the alignment)
  std::array<double, kNodeCount> hinge_heading_rad_{};  ///< each hinge child's turn about the vertical
  std::array<double, kNodeCount> hinge_t_s_{};          ///< the frame time of its last correction (-1: none yet)
  std::array<fusion::OrientationFilterState, kNodeCount> step_start_filters_{};  ///< by node, as a step began
  std::optional<CalibrationUpdate> pending_update_;
  std::array<std::optional<body::HandPose>, 2> hand_poses_{};  ///< tracker poses, [0] left, [1] right
  // Data gaps (SolverParams::gaps), by node.
  std::array<double, kNodeCount> last_sample_t_{};  ///< session time of the last sample (once filter_started_)
  std::array<double, kNodeCount> return_t_{};       ///< when samples came back after a gap, -1 none
  std::array<Quat, kNodeCount> last_local_{};       ///< the segment on its parent in its last live frame
  body::HeldSegments held_{};
  double t_s_ = 0.0;                     ///< this frame's session time
  double time_base_s_ = 0.0;             ///< session time at first_device_time_us_
  std::uint64_t last_device_time_us_ = 0;

  // Per-frame working state (kept to avoid allocating).
  body::PartialOrientations driven_{};
  body::SegmentOrientations q_world_segment_{};
  body::JointPositions joints_;
  body::NodeMask present_;
  std::array<body::HandPlacement, 2> placement_{body::HandPlacement::Arm, body::HandPlacement::Arm};
  body::ByChannel<fusion::ImuSample> raw_;  ///< this frame
  std::array<Vec3, kMaxObjects> positions_before_{};  ///< objects, the previous frame
  std::uint64_t frames_ = 0;
  std::uint64_t first_device_time_us_ = 0;
};

}  // namespace imucap::runtime::detail
