#pragma once
// imucap eval sim: the simulated suit's frames, in process, through the runtime's solver, scored against the
// simulator's ground truth (docs/sim.md, "Evaluation").

#include "imucap/body/retarget.hpp"
#include "imucap/body/topology.hpp"
#include "imucap/core/result.hpp"
#include "imucap/sim/sensor_model.hpp"

#include <array>
#include <atomic>
#include <cstdint>
#include <string>
#include <vector>

namespace imucap::app {

struct SimEvalOptions {
  std::string motion = "builtin:demo";
  body::RetargetOverrides retarget_map;     ///< a clip's retarget map over the guessed one (--retarget-map)
  const std::atomic<bool>* stop = nullptr;  ///< a stop request (may be null): ends the reading of a motion file
  std::uint64_t seed = 1;
  double height_m = 1.75;
  double duration_s = 30.0;      ///< scored seconds after the calibration routine (and settle_s)
  double settle_s = 2.0;         ///< after the routine's blend, before scoring starts
  unsigned rate_hz = 200;
  sim::Icm20948Params sensor;    ///< the sensor model (error_model off: an ideal chip); ranges are the solver's
  bool remove_heading = true;    ///< remove one global heading offset before scoring
  sim::MagneticEnvironment magnetic;  ///< the field (--magnet, --field-gradient); the Earth's alone by default
  /// The disturbances in `magnetic` act during the calibration routine too (--disturb-calibration); by default
  /// they start with the motion after it (the suit calibrated in a clean spot).
  bool disturb_calibration = false;
  bool hinge_constraints = true;      ///< the solver's hinge constraints (runtime::JointConstraintParams)
  /// The suit configuration: the nodes fitted (body/configuration.hpp). Only their channels are present in the
  /// frames; only the segments they drive are scored.
  body::NodeMask nodes = body::allNodesMask();
  std::string config = "full";   ///< its name as given (for the report)
};

struct StepReport {
  std::string step;     ///< "gyro", "mag", "tpose"
  bool ok = false;
  std::string message;  ///< the solver's message
};

struct SimEvalReport {
  std::string motion;
  std::string config;                 ///< the configuration as given
  body::NodeMask driven;              ///< the fitted nodes, i.e. the segments with a sensor
  std::size_t scored_segments = 0;    ///< segments whose orientation is scored (the driven ones)
  std::size_t scored_joints = 0;      ///< joint angles scored: node and parent both driven
  std::size_t scored_fingertips = 0;  ///< fingertips scored: the hand and the finger's three phalanges driven
  std::size_t scored_hands = 0;       ///< wrist-vs-pelvis scored: every segment from the pelvis to the hand driven
  bool root_scored = false;           ///< root scored: pelvis and both legs driven (floor contact needs the feet)
  /// Over every scored frame and undriven segment: the largest angle between the solved segment and the
  /// documented rule (body::UndrivenParams: neutral relative to its parent; an undriven pelvis upright, facing the
  /// chest or the default heading). Zero when every segment is driven.
  double undriven_max_deviation_deg = 0.0;
  double scored_s = 0.0;
  std::size_t frames = 0;
  double heading_offset_deg = 0.0;                      ///< truth heading minus solved heading (removed if asked)
  std::array<double, body::kNodeCount> segment_rms_deg{};  ///< per node, orientation (0 when not scored)
  std::array<double, body::kNodeCount> joint_rms_deg{};    ///< per node, relative to its parent (pelvis, unscored: 0)
  std::array<bool, body::kNodeCount> joint_scored{};       ///< per node: joint_rms_deg is a figure
  double body_segment_rms_deg = 0.0;   ///< the driven ones of the 15 body segments
  double hand_segment_rms_deg = 0.0;   ///< the driven backs of the hands
  double finger_segment_rms_deg = 0.0; ///< the driven phalanges
  double body_joint_rms_deg = 0.0;     ///< the scored body joints and wrists
  double finger_joint_rms_deg = 0.0;   ///< the scored finger joints
  double fingertip_rms_mm = 0.0;       ///< scored fingertips relative to their wrist
  double hand_rms_mm = 0.0;            ///< scored wrists relative to the pelvis joint
  double root_rms_mm = 0.0;            ///< the pelvis joint in the world (floor contact vs the true root), if scored
  double gesture_agreement = 0.0;      ///< fitted gloves: fraction of held-gesture frames (0.5 s after) labelled right
  std::size_t gesture_frames = 0;
  std::vector<StepReport> calibration;
};

/// Runs the whole evaluation. Errors: a bad motion, a calibration step that does not fit the routine, a solver
/// that cannot be created.
Result<SimEvalReport> runSimEval(const SimEvalOptions& options);

}  // namespace imucap::app
