#include "imucap/body/floor_contact.hpp"


namespace imucap::body {
namespace {

std::array<Vec3, 4> solePoints(const JointPositions& p) {
  return {p.left_heel_m, p.left_toe_m, p.right_heel_m, p.right_toe_m};
}

}  // namespace

std::string_view toString(ContactPoint point) {
  switch (point) {
    case ContactPoint::LeftHeel: return "left_heel";
    case ContactPoint::LeftToe: return "left_toe";
    case ContactPoint::RightHeel: return "right_heel";
    case ContactPoint::RightToe: return "right_toe";
  }
  return "?";
}

FloorContactResult FloorContact::update(const Skeleton& skeleton, const SegmentOrientations& q) {
  const auto rel = solePoints(forwardKinematics(skeleton, q, Vec3::Zero()));
  std::size_t lowest = 0;
  for (std::size_t k = 1; k < rel.size(); ++k) {
    if (rel[k].z() < rel[lowest].z()) lowest = k;
  }

  FloorContactResult out;
  if (!state_.started) {
    state_.started = true;
    state_.contact = static_cast<ContactPoint>(lowest);
    state_.anchor_m = Vec3(params_.start_xy_m.x(), params_.start_xy_m.y(), params_.floor_height_m);
  } else {
    const auto current = static_cast<std::size_t>(state_.contact);
    if (lowest != current && rel[lowest].z() < rel[current].z() - params_.hysteresis_m) {
      // Anchor the new point where this frame's pose, still held by the old contact, puts it.
      const Vec3 root_old = state_.anchor_m - rel[current];
      state_.anchor_m.head<2>() = (root_old + rel[lowest]).head<2>();
      state_.contact = static_cast<ContactPoint>(lowest);
      ++state_.contact_changes;
      out.changed = true;
    }
  }
  const Vec3& held = rel[static_cast<std::size_t>(state_.contact)];
  out.root_m = Vec3(state_.anchor_m.x() - held.x(), state_.anchor_m.y() - held.y(),
                    params_.floor_height_m - rel[lowest].z());
  out.contact = state_.contact;
  return out;
}

}  // namespace imucap::body
