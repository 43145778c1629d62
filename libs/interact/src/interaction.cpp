// Grab, carry and release (interaction.hpp).
#include "imucap/interact/interaction.hpp"

#include <algorithm>
#include <cmath>

namespace imucap::interact {
namespace {

bool isGrasp(std::string_view label) { return label == "grab" || label == "pinch"; }

double lowestPoint(const SceneObject& o) {
  double z = 1e300;
  for (const auto& s : o.shape.spheres) z = std::min(z, (o.position_m + o.q_world_object * s.centre_m).z() - s.radius_m);
  return z;
}

}  // namespace

InteractionSession::InteractionSession(Scene scene, GestureModel model, InteractionParams params)
    : scene_(std::move(scene)),
      model_(std::move(model)),
      params_(params),
      filters_{GestureFilter(params.filter), GestureFilter(params.filter)},
      moving_(scene_.objects.size(), false),
      fall_velocity_m_s_(scene_.objects.size(), Vec3::Zero()),
      grid_(params.grid_cell_m) {
  for (const auto& o : scene_.objects) placed_.push_back({&o.shape, o.position_m, o.q_world_object});
}

std::string_view InteractionSession::gestureLabel(Side side) const {
  return model_.active().label(hand(side).gesture);
}

void InteractionSession::rebuildGrid() {
  grid_.clear();
  for (std::size_t i = 0; i < placed_.size(); ++i) {
    if (moving_[i]) continue;
    const auto& p = placed_[i];
    grid_.insert(static_cast<std::uint32_t>(i),
                 {p.position_m + p.q_world_object * p.shape->bounds.centre_m, p.shape->bounds.radius_m});
  }
  grid_dirty_ = false;
}

InteractionEvent InteractionSession::event(EventType type, Side side, int obj, double t_s) const {
  InteractionEvent e;
  e.type = type;
  e.side = side;
  e.object = obj;
  e.t_s = t_s;
  e.gesture = std::string(gestureLabel(side));
  if (obj >= 0) {
    e.object_id = scene_.objects[static_cast<std::size_t>(obj)].id;
    e.position_m = scene_.objects[static_cast<std::size_t>(obj)].position_m;
  }
  return e;
}

bool InteractionSession::restsOnSomething(std::size_t obj) const {
  if (lowestPoint(scene_.objects[obj]) <= 0.0) return true;
  for (std::size_t i = 0; i < placed_.size(); ++i)
    if (i != obj && !moving_[i] && touches(placed_[obj], placed_[i])) return true;
  return false;
}

void InteractionSession::fall(std::size_t obj, double dt) {
  SceneObject& o = scene_.objects[obj];
  for (double done = 0.0; done < dt - 1e-12; done += params_.fall_step_s) {
    const double step = std::min(params_.fall_step_s, dt - done);
    const Vec3 start = o.position_m;
    fall_velocity_m_s_[obj].z() -= kStandardGravity_m_s2 * step;
    o.position_m = start + step * fall_velocity_m_s_[obj];
    placed_[obj].position_m = o.position_m;
    if (!restsOnSomething(obj)) continue;
    // Back off to the first touch (bisection), then rest there.
    Vec3 lo = start, hi = o.position_m;
    for (int k = 0; k < 12; ++k) {
      o.position_m = 0.5 * (lo + hi);
      placed_[obj].position_m = o.position_m;
      (restsOnSomething(obj) ? hi : lo) = o.position_m;
    }
    o.position_m = hi;
    const double below = lowestPoint(o);
    if (below < 0.0) o.position_m.z() -= below;
    placed_[obj].position_m = o.position_m;
    moving_[obj] = false;
    grid_dirty_ = true;
    return;
  }
}

void InteractionSession::updateHand(std::size_t h, Side side, const HandJoints& joints, double t_s, double dt,
                                    std::vector<InteractionEvent>& events) {
  HandState& hs = hands_[h];
  hs.present = true;
  const int before = hs.gesture;
  hs.raw = model_.active().classify(computeFeatures(joints));
  hs.gesture = filters_[h].update(hs.raw, t_s);
  if (hs.gesture != before) {
    auto e = event(EventType::GestureChanged, side, -1, t_s);
    e.position_m = joints.wrist_m;
    events.push_back(std::move(e));
  }
  const HandFrame frame = handFrame(joints);

  // Carry.
  if (hs.holding >= 0) {
    const auto obj = static_cast<std::size_t>(hs.holding);
    SceneObject& o = scene_.objects[obj];
    const Vec3 new_pos = frame.origin_m + frame.q_world_hand * holds_[h].p_hand_object;
    if (dt > 0) {
      const double a = dt / (params_.velocity_smoothing_s + dt);
      holds_[h].velocity_m_s += a * ((new_pos - o.position_m) / dt - holds_[h].velocity_m_s);
    }
    o.position_m = new_pos;
    o.q_world_object = frame.q_world_hand * holds_[h].q_hand_object;
    placed_[obj] = {&o.shape, o.position_m, o.q_world_object};
  }

  // Contacts.
  if (grid_dirty_) rebuildGrid();
  const auto colliders = handColliders(joints, params_.colliders);
  std::vector<std::uint32_t> candidates;
  grid_.query(handBounds(colliders), candidates);
  for (std::size_t i = 0; i < moving_.size(); ++i)
    if (moving_[i]) candidates.push_back(static_cast<std::uint32_t>(i));
  auto contacts = handContacts(colliders, placed_, candidates);
  std::sort(contacts.begin(), contacts.end(), [](const Contact& a, const Contact& b) { return a.object < b.object; });
  for (const auto& c : contacts) {
    const bool was = std::any_of(hs.contacts.begin(), hs.contacts.end(), [&](const Contact& p) { return p.object == c.object; });
    events.push_back(event(was ? EventType::ContactStay : EventType::ContactBegin, side, static_cast<int>(c.object), t_s));
  }
  for (const auto& p : hs.contacts)
    if (std::none_of(contacts.begin(), contacts.end(), [&](const Contact& c) { return c.object == p.object; }))
      events.push_back(event(EventType::ContactEnd, side, static_cast<int>(p.object), t_s));
  hs.contacts = std::move(contacts);

  const std::string_view label = model_.active().label(hs.gesture);
  // Release.
  if (hs.holding >= 0 && !isGrasp(label)) {
    const auto obj = static_cast<std::size_t>(hs.holding);
    auto e = event(EventType::Released, side, hs.holding, t_s);
    e.velocity_m_s = holds_[h].velocity_m_s;
    events.push_back(std::move(e));
    hs.holding = -1;
    fall_velocity_m_s_[obj] = holds_[h].velocity_m_s;
    moving_[obj] = scene_.gravity && !restsOnSomething(obj);
    grid_dirty_ = true;
  }
  // Grab: only when the grasp starts.
  const bool grasp_started = isGrasp(label) && !isGrasp(model_.active().label(before));
  if (hs.holding < 0 && grasp_started) {
    const std::size_t other = 1 - h;
    int best = -1;
    double depth = -1.0;
    for (const auto& c : hs.contacts) {
      if (!scene_.objects[c.object].hasTag("grabbable") || hands_[other].holding == static_cast<int>(c.object)) continue;
      if (c.depth_m > depth) {
        depth = c.depth_m;
        best = static_cast<int>(c.object);
      }
    }
    if (best >= 0) {
      const auto obj = static_cast<std::size_t>(best);
      const SceneObject& o = scene_.objects[obj];
      const Quat inv = frame.q_world_hand.inverse();
      holds_[h] = {inv * (o.position_m - frame.origin_m), inv * o.q_world_object, Vec3::Zero()};
      hs.holding = best;
      moving_[obj] = true;
      grid_dirty_ = true;
      events.push_back(event(EventType::Grabbed, side, best, t_s));
    }
  }
}

std::vector<InteractionEvent> InteractionSession::update(double t_s, const std::optional<HandJoints>& left,
                                                         const std::optional<HandJoints>& right) {
  std::vector<InteractionEvent> events;
  const double dt = last_t_s_ ? std::max(0.0, t_s - *last_t_s_) : 0.0;
  last_t_s_ = t_s;
  const std::array<const std::optional<HandJoints>*, 2> in{&left, &right};
  for (std::size_t h = 0; h < 2; ++h) {
    hands_[h].present = in[h]->has_value();
    if (*in[h]) updateHand(h, h == 0 ? Side::Left : Side::Right, **in[h], t_s, dt, events);
  }
  for (std::size_t i = 0; i < moving_.size(); ++i) {
    const bool held = hands_[0].holding == static_cast<int>(i) || hands_[1].holding == static_cast<int>(i);
    if (moving_[i] && !held && dt > 0) fall(i, dt);
  }
  return events;
}

}  // namespace imucap::interact
