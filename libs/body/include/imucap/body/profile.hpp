#pragma once
// The body profile: the performer's segment lengths and hand size, from the height alone (anthropometric ratios)
// or from measurements, stored as JSON.
//
// Ratios (fractions of the standing height H), from Drillis, Contini & Bluestein (1964), "Body segment parameters",
// Artificial Limbs 8(1), as drawn in D. A. Winter, "Biomechanics and Motor Control of Human Movement" (4th ed.,
// 2009), Fig. 4.1: shoulder (acromion) height 0.818, elbow 0.630, wrist 0.485, hip (greater trochanter) 0.530,
// knee 0.285, ankle 0.039; upper arm 0.186, forearm 0.146, hand 0.108, thigh 0.245, leg 0.246, foot length 0.152,
// shoulder width 0.259, hip width 0.191. docs/body.md lists how each length below follows from them, and the
// finger proportions (fractions of hand length).

#include "imucap/body/topology.hpp"
#include "imucap/core/result.hpp"

#include <array>
#include <string>
#include <string_view>

namespace imucap::body {

/// Hand size. The phalanx lengths are joint-to-joint (the distal one joint-to-fingertip), metres.
struct HandProfile {
  double length_m = 0.189;  ///< wrist crease to the tip of the middle finger
  double width_m = 0.085;   ///< breadth across the knuckles (metacarpophalangeal joints)
  /// [finger][phalanx]: thumb metacarpal, proximal, distal; other fingers proximal, middle, distal.
  std::array<std::array<double, kPhalanxCount>, kFingerCount> phalanx_m = defaultPhalanges(0.189);

  /// Phalanx lengths for a hand of that length by the default finger proportions (docs/body.md).
  static std::array<std::array<double, kPhalanxCount>, kFingerCount> defaultPhalanges(double length_m);
  /// A hand of that size with the default finger proportions.
  static HandProfile fromSize(double length_m, double width_m);
};

/// Segment lengths in metres. Every length is joint centre to joint centre, in the T-pose.
struct BodyProfile {
  double height_m = 1.75;
  double pelvis_length_m = 0.175;    ///< hip-joint centre line up to the thoracolumbar joint (chest joint)
  double chest_length_m = 0.329;     ///< chest joint up to the neck base (head joint)
  double head_length_m = 0.319;      ///< neck base to the top of the head
  double shoulder_width_m = 0.453;   ///< between the two shoulder (glenohumeral) joint centres
  double upper_arm_length_m = 0.326; ///< shoulder to elbow
  double forearm_length_m = 0.256;   ///< elbow to wrist
  double hip_width_m = 0.167;        ///< between the two hip-joint centres
  double thigh_length_m = 0.429;     ///< hip to knee
  double shank_length_m = 0.431;     ///< knee to ankle
  double ankle_height_m = 0.068;     ///< ankle joint above the floor when standing
  double foot_length_m = 0.266;      ///< heel to toe tip
  HandProfile left_hand;
  HandProfile right_hand;

  /// Every length from the standing height by the ratios above. Fails for a height outside 0.5..2.5 m.
  static Result<BodyProfile> fromHeight(double height_m);

  /// Checks every length is finite and plausible (positive, below the height, legs shorter than the body).
  Status validate() const;

  /// Hip-joint height when standing: thigh + shank + ankle height.
  double hipHeight_m() const { return thigh_length_m + shank_length_m + ankle_height_m; }

  /// JSON: {"height_m": 1.75, "segments_m": {"pelvis": ..., "chest": ..., ...},
  ///        "hands": {"left": {"length_m": ..., "width_m": ..., "phalanges_m": {"thumb": [a, b, c], ...}}, ...}}.
  /// On reading, every field but height_m is optional: missing segments come from the height, a hand given by
  /// length_m/width_m only gets its phalanges from the proportions. The result is validated.
  static Result<BodyProfile> fromJson(std::string_view json);
  std::string toJson() const;
};

}  // namespace imucap::body
