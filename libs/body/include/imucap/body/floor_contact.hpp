#pragma once
// The root on the floor: the foot in contact stays put, so the body walks instead of floating.
//
// Each frame the skeleton is posed with the pelvis at the origin and four sole points are looked at: left/right
// heel and toe tip.
// - Height: the lowest sole point stands on the floor, so the pelvis height follows the legs (crouching lowers
//   it). The lowest of four continuous heights is continuous, so the pelvis never jumps, and the height cannot
//   drift.
// - Horizontal: one sole point is the contact point and is pinned (x, y) at its anchor; the pelvis moves so that
//   it stays there. The contact passes to another point only when that point is lower than the current one by
//   more than the hysteresis; the new point is anchored where it is at that moment, so nothing jumps.
// Both feet off the floor (a jump) is not detected: the lowest point stays on the floor.

#include "imucap/body/kinematics.hpp"
#include "imucap/body/skeleton.hpp"

#include <cstdint>

namespace imucap::body {

enum class ContactPoint : std::uint8_t { LeftHeel, LeftToe, RightHeel, RightToe };
std::string_view toString(ContactPoint point);

struct FloorContactParams {
  double hysteresis_m = 0.02;           ///< another point must be this much lower to take over (metres)
  double floor_height_m = 0.0;          ///< world z of the floor (metres)
  Vec3 start_xy_m = Vec3::Zero();       ///< where the first contact point is placed (x, y used; metres)
};

/// Everything the tracker remembers between frames; plain data, can be saved and restored.
struct FloorContactState {
  bool started = false;
  ContactPoint contact = ContactPoint::LeftHeel;
  Vec3 anchor_m = Vec3::Zero();  ///< world position of the contact point (z: the floor)
  std::uint64_t contact_changes = 0;
};

struct FloorContactResult {
  Vec3 root_m = Vec3::Zero();  ///< world position of the pelvis joint
  ContactPoint contact = ContactPoint::LeftHeel;
  bool changed = false;  ///< the contact point changed this frame
};

class FloorContact {
 public:
  explicit FloorContact(FloorContactParams params = {}) : params_(params) {}

  /// One frame: returns the root position that keeps the contact point still and the lowest point on the floor.
  FloorContactResult update(const Skeleton& skeleton, const SegmentOrientations& q_world_segment);

  const FloorContactState& state() const { return state_; }
  void restore(const FloorContactState& state) { state_ = state; }
  void reset() { state_ = {}; }
  const FloorContactParams& params() const { return params_; }

 private:
  FloorContactParams params_;
  FloorContactState state_;
};

}  // namespace imucap::body
