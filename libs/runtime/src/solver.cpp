// The solve of one frame: raw -> SI -> calibration -> orientation filter -> segments -> floor -> kinematics ->
// hands and objects -> Snapshot.

#include "imucap/protocol/units.hpp"

#include "solver_impl.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <bit>
#include <cmath>

namespace imucap::runtime {

namespace detail {

Result<RawScale> RawScale::from(const protocol::SensorRanges& ranges) {
  if (!protocol::isValidRanges(ranges)) {
    return makeError(ErrorCode::InvalidArgument,
                     fmt::format("unsupported sensor ranges: accelerometer {} g, gyroscope {} deg/s (allowed: 2, 4, 8, "
                                 "16 g and 250, 500, 1000, 2000 deg/s)",
                                 ranges.acc_fsr_g, ranges.gyr_fsr_dps));
  }
  RawScale s;
  s.acc_m_s2_per_lsb = kStandardGravity_m_s2 / protocol::accLsbPerG(ranges.acc_fsr_g);
  s.gyr_rad_s_per_lsb = kRadPerDeg / protocol::gyrLsbPerDps(ranges.gyr_fsr_dps);
  return s;
}

fusion::ImuSample RawScale::toSi(const protocol::NodeSample& raw, bool has_mag) const {
  fusion::ImuSample s;
  s.acc_m_s2 = Vec3(raw.acc[0], raw.acc[1], raw.acc[2]) * acc_m_s2_per_lsb;
  s.gyr_rad_s = Vec3(raw.gyr[0], raw.gyr[1], raw.gyr[2]) * gyr_rad_s_per_lsb;
  const auto m = protocol::magAxesToSensorFrame({raw.mag[0] * protocol::kMagUtPerLsb,
                                                 raw.mag[1] * protocol::kMagUtPerLsb,
                                                 raw.mag[2] * protocol::kMagUtPerLsb});
  s.mag_uT = Vec3(m[0], m[1], m[2]);
  // An all-zero field is no reading (a magnetometer that has not delivered yet, or none on the channel).
  s.has_mag = has_mag && (raw.mag[0] != 0 || raw.mag[1] != 0 || raw.mag[2] != 0);
  return s;
}

namespace {

/// The filters' rates: the suit's (Hello), the field at most at the sample rate.
fusion::FilterRates filterRates(const SolverParams& p) {
  return {p.sample_rate_hz, std::min<double>(p.mag_rate_hz, p.sample_rate_hz)};
}

bool bit(std::uint64_t mask, std::size_t i) { return ((mask >> i) & 1u) != 0; }

// Every object of a scene the parser accepts has its place in a snapshot (and in the solver's tables by object).
static_assert(kMaxObjects == interact::kMaxSceneObjects);

}  // namespace

SolverImpl::SolverImpl(const SolverParams& params, interact::GestureModel model, interact::Scene scene,
                       std::string scene_json)
    : params_(params),
      skeleton_(params.profile),
      floor_(params.floor),
      model_(std::move(model)),
      scene_json_(std::move(scene_json)) {
  scale_ = *RawScale::from(params_.ranges);
  interaction_.emplace(std::move(scene), model_, params_.interaction);
  filters_.assign(kNodeCount, fusion::OrientationFilter(filterRates(params_), params_.filter));
  return_t_.fill(-1.0);
  hinge_t_s_.fill(-1.0);
  const auto& objects = interaction_->scene().objects;
  for (std::size_t i = 0; i < std::min(objects.size(), kMaxObjects); ++i) positions_before_[i] = objects[i].position_m;
}

const fusion::SensorCalibration& SolverImpl::calibration(body::Channel channel) const {
  return calibration_[channel.valid() ? channel : body::Channel(body::kChannelCount - 1)];
}

std::optional<CalibrationUpdate> SolverImpl::takeCalibrationUpdate() {
  std::optional<CalibrationUpdate> out;
  out.swap(pending_update_);
  return out;
}

Quat SolverImpl::mountingOf(std::size_t node) const {
  if (alignment_ && alignment_->q_segment_sensor[node]) return *alignment_->q_segment_sensor[node];
  return params_.alignment.q_segment_sensor_nominal[node];
}

void SolverImpl::solve(const protocol::DataFrame& frame, Snapshot& out) {
  // Session time: the device clock since the first frame. A clock that goes back (the suit was power cycled and
  // counts from its boot again) starts a new stretch one sample period after the last frame's time.
  if (frames_ == 0) {
    first_device_time_us_ = frame.device_time_us;
  } else if (frame.device_time_us <= last_device_time_us_) {
    time_base_s_ = t_s_ + 1.0 / params_.sample_rate_hz;
    first_device_time_us_ = frame.device_time_us;
  }
  last_device_time_us_ = frame.device_time_us;
  ++frames_;
  const double t_s = time_base_s_ + static_cast<double>(frame.device_time_us - first_device_time_us_) * 1e-6;
  t_s_ = t_s;
  out.frame_index = frames_;
  out.sequence = frame.sequence;
  out.device_time_us = frame.device_time_us;
  out.t_s = t_s;
  out.arrived = {};
  out.published = {};

  run_.beginFrame(t_s);
  solveSensors(frame, out);
  if (auto outcome = run_.endFrame(t_s, params_, calibration_)) applyOutcome(*outcome);
  constrainHinges();

  holdAndReturn(t_s);
  q_world_segment_ = body::completeOrientations(driven_, held_, params_.undriven);
  for (const body::NodeId node : body::nodesInTreeOrder()) {
    // Where each live segment is on its parent, to hold it there should its data stop.
    const std::size_t n = body::index(node);
    if (!present_.test(n)) continue;
    const auto parent = body::parentOf(node);
    last_local_[n] = parent ? q_world_segment_[body::index(*parent)].inverse() * q_world_segment_[n]
                            : q_world_segment_[n];
  }
  const body::FloorContactResult floor = floor_.update(skeleton_, q_world_segment_);
  const body::HandAnchors anchors = placeHands(floor.root_m);
  joints_ = body::forwardKinematics(skeleton_, q_world_segment_, floor.root_m, anchors);
  out.root_m = joints_.joint_m[body::index(body::NodeId::Pelvis)];
  fillSegments(out);
  solveHands(t_s, out);
  fillObjects(out);
  run_.fill(out.calibration);
  out.calibration.aligned = alignment_ ? 1 : 0;
}

void SolverImpl::holdAndReturn(double t_s) {
  for (std::size_t n = 0; n < kNodeCount; ++n) {
    if (!filter_started_[n]) {
      held_.local[n].reset();
      continue;
    }
    if (!present_.test(n)) {
      held_.local[n] = last_local_[n];  // held where it was last seen
      return_t_[n] = -1.0;
      continue;
    }
    const double since = return_t_[n] >= 0.0 ? t_s - return_t_[n] : -1.0;
    if (held_.local[n] && since >= 0.0 && since < params_.gaps.return_blend_s) {
      held_.return_weight[n] = since / params_.gaps.return_blend_s;
    } else {
      held_.local[n].reset();
      held_.return_weight[n] = 1.0;
      return_t_[n] = -1.0;
    }
  }
}

void SolverImpl::alignmentChanged() {
  hinges_ = run_.hinges();
  hinge_heading_rad_.fill(0.0);
  hinge_t_s_.fill(-1.0);
}

void SolverImpl::constrainHinges() {
  if (!params_.joints.hinges || !alignment_) return;
  const double tau_s = std::max(params_.joints.hinge_heading_tau_s, 1e-3);
  const auto turn = [](double rad) { return Quat::fromAxisAngle(Vec3::UnitZ(), rad); };
  // Segments joined by hinges form a group (a thigh and its shank; a finger's three phalanges) whose headings
  // relative to each other the hinges give; the group as a whole keeps the mean of its sensors' own headings.
  std::array<std::size_t, kNodeCount> group{};
  std::array<double, kNodeCount> group_sum_rad{};
  std::array<int, kNodeCount> group_size{};
  for (const body::NodeId node : body::nodesInTreeOrder()) {
    const std::size_t n = body::index(node);
    group[n] = n;
    if (!driven_[n]) continue;
    const std::optional<Vec3> axis_segment = body::Skeleton::hingeAxis(node);
    const std::optional<body::NodeId> parent = body::parentOf(node);
    if (!axis_segment || !parent) {
      ++group_size[n];
      continue;
    }
    const std::size_t p = body::index(*parent);
    if (!driven_[p] || !alignment_->q_segment_sensor[n] || !alignment_->q_segment_sensor[p]) {
      ++group_size[n];
      continue;
    }
    // The axis in each sensor's frame: as the Mag step measured it, else the skeleton's through the mounting.
    const Quat mount_parent = mountingOf(p);
    const Quat mount_child = mountingOf(n);
    const Vec3 axis_parent_sensor =
        hinges_.by_child[n] ? hinges_.by_child[n]->axis_parent_sensor : mount_parent.inverse() * *axis_segment;
    const Vec3 axis_child_sensor =
        hinges_.by_child[n] ? hinges_.by_child[n]->axis_child_sensor : mount_child.inverse() * *axis_segment;
    // Both views of the axis in the world: the parent's as corrected already (parents come first), the child's
    // with its correction so far.
    const Vec3 a_parent = *driven_[p] * mount_parent * axis_parent_sensor;
    const Vec3 a_child = turn(hinge_heading_rad_[n]) * (*driven_[n] * mount_child * axis_child_sensor);
    const double weight = std::hypot(a_parent.x(), a_parent.y()) * std::hypot(a_child.x(), a_child.y());
    const double dt_s = hinge_t_s_[n] >= 0.0 ? std::clamp(t_s_ - hinge_t_s_[n], 0.0, tau_s) : 0.0;
    hinge_t_s_[n] = t_s_;
    if (weight > 1e-6 && dt_s > 0.0) {
      // The turn about the vertical that lays the child's horizontal view of the axis onto the parent's line: an
      // axis is a line, and a fit may give one side's direction the other way round, so the error is taken within
      // +-90 deg (an axis seen the opposite way round asks for no turn, not for half a turn).
      const double error_rad = std::remainder(std::atan2(a_child.x() * a_parent.y() - a_child.y() * a_parent.x(),
                                                         a_child.x() * a_parent.x() + a_child.y() * a_parent.y()),
                                              kPi);
      const double limit_rad = params_.joints.max_hinge_turn_rad;
      hinge_heading_rad_[n] =
          std::clamp(hinge_heading_rad_[n] + dt_s / tau_s * weight * error_rad, -limit_rad, limit_rad);
    }
    driven_[n] = turn(hinge_heading_rad_[n]) * *driven_[n];
    group[n] = group[p];
    group_sum_rad[group[n]] += hinge_heading_rad_[n];
    ++group_size[group[n]];
  }
  for (std::size_t n = 0; n < kNodeCount; ++n) {
    const std::size_t g = group[n];
    if (!driven_[n] || group_size[g] < 2) continue;
    driven_[n] = turn(-group_sum_rad[g] / group_size[g]) * *driven_[n];
  }
}

body::HandAnchors SolverImpl::placeHands(const Vec3& root_m) {
  body::HandPlacementInput input;
  const std::array<body::Side, 2> sides{body::Side::Left, body::Side::Right};
  for (std::size_t h = 0; h < 2; ++h) {
    // Tracked means "has delivered since the start", not "in this frame": a sample lost on the way must not make
    // the hand jump between its forearm and its place.
    const body::Side side = sides[h];
    const auto started = [&](body::NodeId n) { return filter_started_[body::index(n)]; };
    const bool left = side == body::Side::Left;
    input.arm_tracked[h] = started(left ? body::NodeId::LeftShoulder : body::NodeId::RightShoulder) ||
                           started(left ? body::NodeId::LeftUpperArm : body::NodeId::RightUpperArm) ||
                           started(left ? body::NodeId::LeftForearm : body::NodeId::RightForearm);
    input.glove_worn[h] = started(body::handOf(side));
    input.trackers[h] = hand_poses_[h];
  }
  body::HandAnchors anchors;
  placement_ = body::placeHands(params_.hand_placement, input, root_m, q_world_segment_, anchors);
  return anchors;
}

void SolverImpl::solveSensors(const protocol::DataFrame& frame, Snapshot& out) {
  present_.reset();
  for (const body::Channel c : body::allChannels()) {
    const std::optional<body::NodeId> node_id = params_.sensor_map.nodeOfChannel(c);
    if (!node_id) continue;
    const std::size_t node = body::index(*node_id);
    driven_[node].reset();
    if (!bit(frame.presence_mask, c.number())) continue;
    present_.set(node);
    raw_[c] = scale_.toSi(frame.nodes[c.number()], bit(frame.mag_new_mask, c.number()));
    const fusion::ImuSample cal = filterInput(c, raw_[c]);
    const bool mag_usable = params_.use_uncalibrated_mag ||
                            (calibration_[c].flags & fusion::SensorCalibration::kMagSoftHardIron) != 0;
    fusion::OrientationFilter& filter = filters_[node];
    // Sample periods since this sensor's last sample: more than one when samples were lost on the way or the suit
    // skipped sampling instants (its device time says so).
    double periods = 1.0;
    if (filter_started_[node]) {
      const double since_s = t_s_ - last_sample_t_[node];
      if (since_s > params_.gaps.reacquire_after_s) {
        // Back after a gap: the sensor may have turned any amount meanwhile.
        filter.reacquire(cal.acc_m_s2);
        return_t_[node] = t_s_;
      } else {
        // A short gap: the filter bridges the missing periods (a turn it did not integrate would only be
        // corrected at the pace of its time constants).
        periods = std::round(since_s * params_.sample_rate_hz);
      }
    }
    last_sample_t_[node] = t_s_;
    filter.update(cal, periods);
    filter_started_[node] = true;
    const Quat q_world_sensor = filter.orientation();
    driven_[node] = q_world_sensor * mountingOf(node).inverse();
    if (!alignment_ && !mag_usable) {
      if (!display_turn_[node]) {
        const double turn = params_.undriven.pelvis_heading_rad - body::headingOf(*driven_[node]);
        display_turn_[node] = Quat::fromAxisAngle(Vec3::UnitZ(), turn);
      }
      driven_[node] = *display_turn_[node] * *driven_[node];
    }
    if (run_.running()) {
      const Vec3 gyr_rad_s = cal.gyr_rad_s - filter.biasEstimate();
      run_.add({c, *node_id, &raw_[c], q_world_sensor, gyr_rad_s, mag_usable});
    }
  }
  (void)out;
}

void SolverImpl::fillSegments(Snapshot& out) const {
  for (std::size_t n = 0; n < kNodeCount; ++n) {
    SegmentSnapshot& s = out.segments[n];
    const std::optional<body::Channel> c = params_.sensor_map.channelOfNode(body::nodeAt(n));
    const fusion::OrientationFilter& filter = filters_[n];
    s.q_world_segment = q_world_segment_[n];
    s.q_world_sensor = filter_started_[n] ? filter.orientation() : Quat::identity();
    s.joint_m = joints_.joint_m[n];
    s.end_m = joints_.end_m[n].value_or(Vec3::Zero());
    std::uint16_t flags = 0;
    if (present_.test(n)) flags |= kSegmentPresent;
    if (driven_[n]) flags |= kSegmentDriven;
    if (alignment_ && alignment_->q_segment_sensor[n]) flags |= kSegmentAligned;
    if (c) {
      const std::uint32_t cal = calibration_[*c].flags;
      if ((cal & fusion::SensorCalibration::kGyroBias) != 0) flags |= kSegmentGyroCalibrated;
      if ((cal & fusion::SensorCalibration::kMagSoftHardIron) != 0) flags |= kSegmentMagCalibrated;
    }
    if (filter_started_[n] && filter.magDisturbed()) flags |= kSegmentMagDisturbed;
    if (filter_started_[n] && filter.atRest()) flags |= kSegmentAtRest;
    if (joints_.end_m[n]) flags |= kSegmentHasEnd;
    if (filter_started_[n] && !present_.test(n)) {
      flags |= t_s_ - last_sample_t_[n] > params_.gaps.lost_after_s ? kSegmentLost : kSegmentStale;
    }
    for (std::size_t h = 0; h < 2; ++h) {
      if (n != body::index(body::handOf(h == 0 ? body::Side::Left : body::Side::Right))) continue;
      if (placement_[h] != body::HandPlacement::Arm) flags |= kSegmentPlaced;
      if (placement_[h] == body::HandPlacement::Tracker) flags |= kSegmentTracked;
    }
    s.flags = flags;
    s.health = 0;  // the session fills it from the suit's status
    s.channel = c ? static_cast<std::int8_t>(c->number()) : std::int8_t{-1};
  }
}

void SolverImpl::solveHands(double t_s, Snapshot& out) {
  std::array<std::optional<interact::HandJoints>, 2> hands;
  const std::array<body::Side, 2> sides{body::Side::Left, body::Side::Right};
  for (std::size_t h = 0; h < 2; ++h) {
    if (present_.test(body::index(body::handOf(sides[h])))) hands[h] = interact::handFromBody(joints_, sides[h]);
  }
  // The events are not kept: the snapshot carries the resulting state.
  (void)interaction_->update(t_s, hands[0], hands[1]);
  for (std::size_t h = 0; h < 2; ++h) {
    HandSnapshot& hs = out.hands[h];
    const interact::HandState& state = interaction_->hand(sides[h]);
    hs.present = hands[h] ? 1 : 0;
    hs.gesture = static_cast<std::int8_t>(state.gesture);
    hs.raw_gesture = static_cast<std::int8_t>(hands[h] ? state.raw.index : -1);
    // Confidence: how far inside its threshold the winning class scored (score / threshold < 1 wins).
    hs.confidence = hands[h] && state.raw.index >= 0
                        ? static_cast<float>(std::clamp(1.0 - state.raw.score, 0.0, 1.0))
                        : 0.0f;
    copyText(hs.gesture_label, state.gesture >= 0 ? interaction_->gestureLabel(sides[h]) : std::string_view());
    hs.holding = static_cast<std::int16_t>(state.holding);
    const std::size_t contacts = std::min(state.contacts.size(), kMaxHandContacts);
    hs.contact_count = static_cast<std::uint8_t>(contacts);
    hs.contacts.fill(-1);
    for (std::size_t i = 0; i < contacts; ++i) hs.contacts[i] = static_cast<std::int16_t>(state.contacts[i].object);
    hs.palm_m = hands[h] ? hands[h]->palmCentre() : Vec3::Zero();
  }
}

void SolverImpl::fillObjects(Snapshot& out) {
  const auto& objects = interaction_->scene().objects;
  const std::size_t count = std::min(objects.size(), kMaxObjects);
  out.object_count = static_cast<std::uint16_t>(count);
  const interact::HandState& left = interaction_->hand(body::Side::Left);
  const interact::HandState& right = interaction_->hand(body::Side::Right);
  for (std::size_t i = 0; i < kMaxObjects; ++i) {
    ObjectSnapshot& o = out.objects[i];
    if (i >= count) {
      o = ObjectSnapshot{};
      continue;
    }
    const interact::SceneObject& obj = objects[i];
    copyText(o.id, obj.id);
    o.position_m = obj.position_m;
    o.q_world_object = obj.q_world_object;
    o.bounding_radius_m = static_cast<float>(obj.shape.bounds.centre_m.norm() + obj.shape.bounds.radius_m);
    std::uint8_t flags = 0;
    if (obj.hasTag("grabbable")) flags |= kObjectGrabbable;
    const int index = static_cast<int>(i);
    if (left.holding == index) flags |= kObjectHeldLeft;
    if (right.holding == index) flags |= kObjectHeldRight;
    const auto touches = [&](const interact::HandState& hand) {
      return std::any_of(hand.contacts.begin(), hand.contacts.end(),
                         [&](const interact::Contact& c) { return c.object == i; });
    };
    if (touches(left) || touches(right)) flags |= kObjectTouched;
    // Falling: not held, and it moved since the last frame (only released objects move by themselves).
    if (left.holding != index && right.holding != index && obj.position_m != positions_before_[i]) {
      flags |= kObjectFalling;
    }
    positions_before_[i] = obj.position_m;
    o.flags = flags;
  }
}

fusion::ImuSample SolverImpl::filterInput(body::Channel channel, const fusion::ImuSample& raw) const {
  fusion::ImuSample cal = calibration_[channel].apply(raw);
  const bool mag_usable = params_.use_uncalibrated_mag ||
                          (calibration_[channel].flags & fusion::SensorCalibration::kMagSoftHardIron) != 0;
  cal.has_mag = cal.has_mag && mag_usable;
  return cal;
}

bool SolverImpl::setCalibration(body::Channel channel, const fusion::SensorCalibration& cal,
                                std::span<const KeptSample> rerun) {
  const fusion::SensorCalibration before = calibration_[channel];
  calibration_[channel] = cal;
  const std::optional<body::NodeId> node = params_.sensor_map.nodeOfChannel(channel);
  if (!node) return false;
  const std::size_t n = body::index(*node);
  constexpr std::uint32_t kMag = fusion::SensorCalibration::kMagSoftHardIron;
  const bool heading_source_changed =
      !params_.use_uncalibrated_mag && (before.flags & kMag) == 0 && (cal.flags & kMag) != 0;
  fusion::OrientationFilter& filter = filters_[n];
  // A rerun starts from the state before the step's first sample; the adjustments below apply to it alike.
  fusion::OrientationFilterState state = rerun.empty() ? filter.state() : step_start_filters_[n];
  // The calibrated gyroscope now has (almost) no bias: the filter's own estimate starts again from zero. So too
  // after a new sensitivity matrix: the filter's estimate learnt the old matrix's errors during the moves as bias.
  if (cal.gyro_bias_rad_s != before.gyro_bias_rad_s || cal.gyro_matrix != before.gyro_matrix) {
    state.bias_rad_s = Vec3::Zero();
  }
  // A new field calibration changes the field's norm: the filter takes its reference (and heading) afresh.
  if (cal.mag_offset_uT != before.mag_offset_uT || cal.mag_matrix != before.mag_matrix) {
    state.mag_initialised = false;
    state.mag_disturbed = false;
    display_turn_[n].reset();
  }
  filter.setState(state);
  for (const KeptSample& k : rerun) filter.update(filterInput(channel, k.sample()));
  return heading_source_changed;
}

void SolverImpl::applyOutcome(const CalibrationRun::Outcome& outcome) {
  if (!outcome.channels.empty()) {
    CalibrationUpdate update;
    bool heading_source_changed = false;
    for (const auto& [channel, cal] : outcome.channels) {
      const std::span<const KeptSample> rerun =
          outcome.rerun_filters ? run_.kept(channel) : std::span<const KeptSample>{};
      heading_source_changed = setCalibration(channel, cal, rerun) || heading_source_changed;
      update.channels.emplace_back(channel, cal);
    }
    pending_update_ = std::move(update);
    // The sensors now take their heading from the field: an alignment made on their free 6-axis headings no
    // longer fits them.
    if (heading_source_changed && alignment_) {
      alignment_.reset();
      alignmentChanged();
      run_.appendMessage("; repeat the pose step");
    }
  }
  if (outcome.alignment) {
    alignment_ = outcome.alignment;
    alignmentChanged();
  }
  if (outcome.rerun_filters) run_.releaseSamples();
}

Status SolverImpl::loadScene(const std::string& scene_json, const std::shared_ptr<const interact::Scene>& parsed) {
  interact::Scene scene;
  if (parsed) {
    scene = *parsed;
  } else if (!scene_json.empty()) {
    auto read = interact::parseScene(scene_json);
    if (!read) return makeError(ErrorCode::InvalidArgument, "bad scene: " + read.error().message);
    scene = std::move(*read);
  }
  if (scene.objects.size() > kMaxObjects) {
    return makeError(ErrorCode::InvalidArgument, fmt::format("the scene has {} objects; at most {} are supported",
                                                             scene.objects.size(), kMaxObjects));
  }
  for (std::size_t i = 0; i < scene.objects.size(); ++i) positions_before_[i] = scene.objects[i].position_m;
  interaction_.emplace(std::move(scene), model_, params_.interaction);
  scene_json_ = scene_json;
  return ok();
}

Status SolverImpl::apply(const SolverCommand& command) {
  return std::visit([this](const auto& c) { return applyOne(c); }, command);
}

Status SolverImpl::applyOne(const Calibrate& c) {
  if (run_.running()) {
    return makeError(ErrorCode::Busy, "a calibration step is already running; cancel it or wait for it to end");
  }
  double duration_s = params_.gyro_calibration_s;
  if (c.step == CalibrationStep::Mag) duration_s = params_.mag_calibration_s;
  if (c.step == CalibrationStep::TPose || c.step == CalibrationStep::NPose) duration_s = params_.pose_calibration_s;
  run_.start(c.step, duration_s);
  for (std::size_t n = 0; n < kNodeCount; ++n) step_start_filters_[n] = filters_[n].state();
  return ok();
}

Status SolverImpl::applyOne(const CancelCalibration&) {
  run_.cancel();
  return ok();
}

Status SolverImpl::applyOne(const LoadScene& c) { return loadScene(c.scene_json, c.scene); }

Status SolverImpl::applyOne(const SetCalibration& c) {
  if (!c.channel.valid()) {
    return makeError(ErrorCode::InvalidArgument,
                     fmt::format("channel {} is out of range (0..{})", c.channel.number(), body::kChannelCount - 1));
  }
  if (setCalibration(c.channel, c.calibration)) {
    alignment_.reset();
    alignmentChanged();
  }
  return ok();
}

Status SolverImpl::applyOne(const ResetAlignment&) {
  alignment_.reset();
  alignmentChanged();
  return ok();
}

Status SolverImpl::applyOne(const SetAlignment& c) {
  alignment_ = c.alignment;
  alignmentChanged();
  return ok();
}

Status SolverImpl::applyOne(const SetFilterState& c) {
  for (const auto& [node, state] : c.filters) {
    if (body::index(node) >= kNodeCount) {
      return makeError(ErrorCode::InvalidArgument, fmt::format("node {} is out of range (0..46)", body::index(node)));
    }
  }
  for (const auto& [node, state] : c.filters) {
    filters_[body::index(node)].setState(state);
    filter_started_[body::index(node)] = state.samples > 0;
  }
  if (c.floor) floor_.restore(*c.floor);
  return ok();
}

Status SolverImpl::applyOne(const SetHandPose& c) {
  if (c.side != body::Side::Left && c.side != body::Side::Right) {
    return makeError(ErrorCode::InvalidArgument, "a hand pose is for the left or the right hand");
  }
  if (c.pose) {
    if (Status s = validateHandPose(*c.pose); !s) return s;
  }
  hand_poses_[c.side == body::Side::Left ? 0 : 1] = c.pose;
  return ok();
}

}  // namespace detail

Status validateHandPose(const body::HandPose& pose) {
  constexpr double kMaxDistance_m = 1000.0;
  if (!pose.wrist_m.allFinite() || pose.wrist_m.norm() > kMaxDistance_m) {
    return makeError(ErrorCode::InvalidArgument,
                     fmt::format("the wrist position ({}, {}, {}) m must be finite and within {} m of the origin",
                                 pose.wrist_m.x(), pose.wrist_m.y(), pose.wrist_m.z(), kMaxDistance_m));
  }
  if (pose.q_world_hand) {
    const Quat& q = *pose.q_world_hand;
    if (!std::isfinite(q.w()) || !std::isfinite(q.x()) || !std::isfinite(q.y()) || !std::isfinite(q.z())) {
      return makeError(ErrorCode::InvalidArgument, "the hand orientation must be finite");
    }
  }
  return ok();
}

namespace {

Status validate(const SolverParams& p) {
  if (!(p.sample_rate_hz > 0.0 && p.sample_rate_hz <= 10000.0)) {
    return makeError(ErrorCode::InvalidArgument,
                     fmt::format("sample rate {} Hz is out of range (0..10000 Hz)", p.sample_rate_hz));
  }
  if (p.mag_rate_hz == 0) return makeError(ErrorCode::InvalidArgument, "the magnetometer rate must be above 0 Hz");
  if (Status s = p.profile.validate(); !s) return makeError(ErrorCode::InvalidArgument, s.error().message);
  const auto positive = [](double v) { return std::isfinite(v) && v > 0.0; };
  const auto nonNegative = [](double v) { return std::isfinite(v) && v >= 0.0; };
  if (!nonNegative(p.gaps.reacquire_after_s) || !nonNegative(p.gaps.return_blend_s) ||
      !positive(p.gaps.lost_after_s)) {
    return makeError(ErrorCode::InvalidArgument,
                     "gaps: reacquire_after_s and return_blend_s must be >= 0 s, lost_after_s > 0 s");
  }
  if (!positive(p.gyro_calibration_s) || !positive(p.mag_calibration_s) || !positive(p.pose_calibration_s)) {
    return makeError(ErrorCode::InvalidArgument, "calibration step durations must be positive seconds");
  }
  for (std::size_t h = 0; h < 2; ++h) {
    const auto& wrist = p.hand_placement.wrist_m[h];
    if (wrist && !(wrist->allFinite() && wrist->norm() <= 1000.0)) {
      return makeError(ErrorCode::InvalidArgument,
                       fmt::format("the {} hand's place must be finite and within 1000 m of the origin",
                                   h == 0 ? "left" : "right"));
    }
  }
  if (!(p.hand_placement.default_offset_m.allFinite() && p.hand_placement.default_offset_m.norm() <= 3.0)) {
    return makeError(ErrorCode::InvalidArgument, "the hands' default offset must be finite and at most 3 m long");
  }
  if (p.gyro_calibration_s < p.gyro_bias.min_rest_s) {
    return makeError(ErrorCode::InvalidArgument,
                     fmt::format("the Gyro step ({} s) is shorter than the rest it needs ({} s)", p.gyro_calibration_s,
                                 p.gyro_bias.min_rest_s));
  }
  return ok();
}

}  // namespace

Result<std::unique_ptr<Solver>> Solver::create(const SolverParams& params, const std::string& scene_json) {
  if (Status s = validate(params); !s) return s.error();
  if (auto scale = detail::RawScale::from(params.ranges); !scale) return scale.error();
  auto model = interact::defaultGestureModel();
  if (!model) return makeError(ErrorCode::Internal, "the default gesture model: " + model.error().message);
  auto impl = std::make_unique<detail::SolverImpl>(params, std::move(*model), interact::Scene{}, std::string());
  if (Status s = impl->apply(LoadScene{scene_json, nullptr}); !s) return s.error();
  return std::unique_ptr<Solver>(new Solver(std::move(impl)));
}

Solver::Solver(std::unique_ptr<detail::SolverImpl> impl) : impl_(std::move(impl)) {}
Solver::~Solver() = default;
Status Solver::apply(const SolverCommand& command) { return impl_->apply(command); }
void Solver::solve(const protocol::DataFrame& frame, Snapshot& out) { impl_->solve(frame, out); }
std::optional<CalibrationUpdate> Solver::takeCalibrationUpdate() { return impl_->takeCalibrationUpdate(); }
const fusion::SensorCalibration& Solver::calibration(body::Channel channel) const {
  return impl_->calibration(channel);
}
const body::Alignment* Solver::alignment() const { return impl_->alignment(); }
const SolverParams& Solver::params() const { return impl_->params(); }
const fusion::OrientationFilterState* Solver::filterState(body::NodeId node) const {
  return impl_->filterState(node);
}
const body::FloorContactState& Solver::floorState() const { return impl_->floorState(); }
const std::optional<body::HandPose>& Solver::handPose(std::size_t hand) const { return impl_->handPose(hand); }
const std::string& Solver::sceneJson() const { return impl_->sceneJson(); }

}  // namespace imucap::runtime
