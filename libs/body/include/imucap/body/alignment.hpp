#pragma once
// Sensor-to-segment alignment from a T-pose or N-pose held still.
//
// 1. While the performer holds the pose, feed every node's fused orientation (q_world_sensor) and gyro reading to
//    a StillPoseRecorder. finish() averages each node's orientations (quaternion mean, Markley et al. 2007) and
//    refuses a node that moved (gyro peak or orientation spread above the limits).
// 2. align() finds the body's forward heading (from the hinge joints' axes when measured, else from the sensors'
//    own headings, or given) and returns, for every node
//    with a sensor, q_segment_sensor = (q_world_body * q_body_segment_rest)^-1 * q_world_sensor: the sensor's
//    orientation on its segment, with all headings brought to the body's forward direction. It refuses a sensor
//    whose implied segment orientation disagrees with the pose or with the body's heading.
// Afterwards, q_world_segment = q_world_sensor * q_segment_sensor^-1 (see Alignment::segmentOrientation).

#include "imucap/body/sensor_map.hpp"
#include "imucap/body/skeleton.hpp"
#include "imucap/body/topology.hpp"
#include "imucap/core/math.hpp"
#include "imucap/core/result.hpp"

#include <array>
#include <optional>
#include <span>
#include <vector>

namespace imucap::body {

/// The quaternion mean: the unit eigenvector of sum(q q^T) with the largest eigenvalue (Markley, Cheng, Crassidis
/// & Oshman 2007, "Averaging Quaternions", J. Guidance, Control, and Dynamics 30(4)); insensitive to the sign of
/// each q. Fails on an empty list.
Result<Quat> meanOrientation(std::span<const Quat> orientations);

struct StillnessParams {
  double max_gyro_rad_s = degToRad(10.0);         ///< peak angular rate allowed, rad/s
  double max_spread_rad = degToRad(3.0);          ///< largest angle of any sample from the mean, rad
  std::size_t min_samples = 20;                   ///< a node needs at least this many samples
};

/// One node's averaged still-pose data.
struct NodeStill {
  Quat q_world_sensor;      ///< mean orientation
  double spread_rad = 0.0;  ///< largest angle of a sample from the mean
  double peak_gyro_rad_s = 0.0;
  std::size_t samples = 0;
  /// False for a sensor whose heading is wherever its filter started (6-axis, no magnetometer calibration): it
  /// neither votes for the body's heading nor is checked against it; only its tilt is.
  bool heading_known = true;
};

struct StillPose {
  std::array<std::optional<NodeStill>, kNodeCount> nodes{};
  NodeMask present() const;
};

/// Collects samples of a still pose. No threads: the caller feeds it from its own loop.
class StillPoseRecorder {
 public:
  /// `heading_known` false: the sample's heading is wherever the sensor's filter started (6-axis); one such sample
  /// makes the node's NodeStill::heading_known false.
  void add(NodeId node, const Quat& q_world_sensor, const Vec3& gyro_rad_s, bool heading_known = true);
  void clear();
  std::size_t samples(NodeId node) const { return q_[index(node)].size(); }

  /// Averages every node that has samples. Fails, naming the node(s), when one moved or has too few samples.
  /// `map` (optional) adds the hardware channel to the messages.
  Result<StillPose> finish(const StillnessParams& params = {}, const SensorMap* map = nullptr) const;

 private:
  std::array<std::vector<Quat>, kNodeCount> q_{};
  std::array<double, kNodeCount> peak_gyro_rad_s_{};
  NodeMask headless_;
};

enum class HeadingSource : std::uint8_t {
  /// From the hinge joints' axes (HingeAxes: both knees, fingers) when measured: the axes are the body's, so no
  /// strap's turn on its segment enters; a symmetric toe-out cancels between the knees (one knee alone does not
  /// vote), the fingers' splay within each hand. Otherwise the circular mean heading of every present sensor. Either
  /// way taken again without the votes further than AlignmentParams::heading_outlier_rad from the first mean.
  AllSensors,
  PelvisAndChest,  ///< the mean heading of the pelvis and chest (whichever have sensors; else all sensors)
  Given,           ///< AlignmentParams::forward_heading_rad
};

struct AlignmentParams {
  RestPose pose = RestPose::TPose;
  HeadingSource heading_source = HeadingSource::AllSensors;
  double forward_heading_rad = 0.5 * kPi;  ///< for HeadingSource::Given; radians counter-clockwise from east
  /// How each sensor is nominally mounted on its segment (q_segment_sensor). Used only to find the heading and to
  /// check each sensor; the result measures the real mounting. Default: sensor axes parallel to segment axes.
  std::array<Quat, kNodeCount> q_segment_sensor_nominal{};
  /// A sensor whose implied segment (through its nominal mounting) is tilted more than this from the pose is
  /// refused (radians). Set to pi to switch the check off.
  double max_tilt_error_rad = degToRad(35.0);
  /// ... or whose implied heading is further than this from the body's forward heading (radians).
  double max_heading_error_rad = degToRad(45.0);
  /// HeadingSource::AllSensors: sensors turned further than this from the first mean do not vote in the second.
  double heading_outlier_rad = degToRad(20.0);
};

/// A hinge joint's axis measured in the frames of the sensors either side of it (hinge_axis.hpp).
struct MeasuredHinge {
  Vec3 axis_parent_sensor = Vec3::UnitY();  ///< unit, pointing as Skeleton::hingeAxis does through the mounting
  Vec3 axis_child_sensor = Vec3::UnitY();
};
/// The hinge axes measured from the body's motion, by the joint's child node (Skeleton::hingeAxis names them).
struct HingeAxes {
  std::array<std::optional<MeasuredHinge>, kNodeCount> by_child{};
};

struct Alignment {
  RestPose pose = RestPose::TPose;
  double forward_heading_rad = 0.0;  ///< the body's heading during the pose
  /// Votes of hinge axes (two per joint, one per sensor) the heading came from; 0: from the sensors' own headings,
  /// or given.
  std::size_t heading_from_hinges = 0;
  std::array<std::optional<Quat>, kNodeCount> q_segment_sensor{};  ///< set for every aligned node
  std::array<double, kNodeCount> tilt_error_rad{};     ///< per node, vs the nominal mounting (diagnostics)
  std::array<double, kNodeCount> heading_error_rad{};  ///< per node, vs the forward heading (diagnostics)

  NodeMask aligned() const;
  /// q_world_segment = q_world_sensor * q_segment_sensor^-1; empty for a node that was not aligned.
  std::optional<Quat> segmentOrientation(NodeId node, const Quat& q_world_sensor) const;
};

/// Computes every present node's sensor-to-segment rotation from a still pose (and, for the heading, the hinge
/// axes when given). Errors (InvalidArgument) name the node, its channel (when `map` is given), the measured angle and
/// the limit.
Result<Alignment> align(const StillPose& still, const AlignmentParams& params = {}, const SensorMap* map = nullptr,
                        const HingeAxes* hinges = nullptr);

}  // namespace imucap::body
