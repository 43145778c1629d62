// The solver on frames from the simulated suit (in process): the avatar moves at once, each calibration step does
// what it says or fails with a reason, the alignment brings every segment onto the simulator's ground truth, the
// scene's objects and the hands are reported, and the same frames and commands give the same snapshots bit for bit.

#include "sim_frames.hpp"
#include "snapshot_compare.hpp"

#include "imucap/runtime/solver.hpp"
#include "imucap/sim/performances.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <map>
#include <string>
#include <type_traits>
#include <utility>

namespace imucap::runtime {
namespace {

using testing::bodyMotion;
using testing::SimFrames;

constexpr std::uint16_t kRate = 100;

SolverParams paramsFor(const SimFrames& frames) {
  SolverParams p;
  p.sample_rate_hz = frames.rate_hz();
  p.mag_rate_hz = 100;
  return p;
}

std::unique_ptr<Solver> makeSolver(const SolverParams& params, const std::string& scene = {}) {
  auto solver = Solver::create(params, scene);
  EXPECT_TRUE(solver) << (solver ? "" : solver.error().describe());
  return solver ? std::move(*solver) : nullptr;
}

SolverCommand calibrate(CalibrationStep step) { return Calibrate{step}; }

/// Solves frames until motion time `until_s`.
void run(Solver& solver, SimFrames& frames, double until_s, Snapshot& out) {
  while (frames.t_s() + 0.5 / frames.rate_hz() < until_s) solver.solve(frames.next(), out);
}

constexpr const char* kCupScene =
    R"({"gravity": true, "objects": [{"id": "cup", "shape": {"type": "sphere", "radius_m": 0.05},
        "position_m": [0.3, 0.4, 1.0], "tags": ["grabbable"]},
       {"id": "table", "shape": {"type": "box", "half_extents_m": [0.4, 0.3, 0.02]}, "position_m": [1, 1, 0.7]}]})";

// The solver takes hardware channels as body::Channel and nodes as body::NodeId: one passed for the other, or a bare
// number for either, does not compile.
static_assert(!std::is_invocable_v<decltype(&Solver::calibration), const Solver&, body::NodeId>);
static_assert(!std::is_invocable_v<decltype(&Solver::calibration), const Solver&, std::size_t>);
static_assert(!std::is_invocable_v<decltype(&Solver::filterState), const Solver&, body::Channel>);
static_assert(!std::is_invocable_v<decltype(&Solver::filterState), const Solver&, std::size_t>);
static_assert(!std::is_constructible_v<SetCalibration, body::NodeId, fusion::SensorCalibration>);

TEST(Solver, RefusesBadParametersAndScenes) {
  SolverParams p;
  p.sample_rate_hz = 0.0;
  EXPECT_FALSE(Solver::create(p));
  p = SolverParams{};
  p.ranges.acc_fsr_g = 3;
  auto bad_range = Solver::create(p);
  ASSERT_FALSE(bad_range);
  EXPECT_NE(bad_range.error().message.find("accelerometer 3 g"), std::string::npos) << bad_range.error().message;
  p = SolverParams{};
  p.gyro_calibration_s = 1.0;  // shorter than the 2 s of rest the bias estimate needs
  EXPECT_FALSE(Solver::create(p));

  auto bad_scene = Solver::create(SolverParams{}, R"({"objects": [{"id": "x", "shape": {"type": "blob"}}]})");
  ASSERT_FALSE(bad_scene);
  EXPECT_EQ(bad_scene.error().code, ErrorCode::InvalidArgument);
  EXPECT_NE(bad_scene.error().message.find("scene"), std::string::npos) << bad_scene.error().message;

  auto solver = makeSolver(SolverParams{}, kCupScene);
  ASSERT_TRUE(solver);
  EXPECT_FALSE(solver->apply(LoadScene{"{not json", nullptr}));
  EXPECT_EQ(solver->sceneJson(), kCupScene);  // the old scene stays
  EXPECT_FALSE(solver->apply(SetCalibration{body::Channel(47), {}}));
}

TEST(Solver, TheAvatarMovesBeforeAnyCalibration) {
  SimFrames frames(bodyMotion("builtin:idle"), kRate);
  auto solver = makeSolver(paramsFor(frames));
  ASSERT_TRUE(solver);
  Snapshot s;
  run(*solver, frames, 0.5, s);
  const Quat forearm_early = s.segments[body::index(body::NodeId::LeftForearm)].q_world_segment;
  const Quat head_early = s.segments[body::index(body::NodeId::Head)].q_world_segment;
  run(*solver, frames, 2.5, s);
  EXPECT_EQ(s.frame_index, static_cast<std::uint64_t>(s.sequence) + 1);
  EXPECT_NEAR(s.t_s, frames.t_s(), 1e-9);
  for (std::size_t n = 0; n < kNodeCount; ++n) {
    const SegmentSnapshot& seg = s.segments[n];
    EXPECT_TRUE(seg.flags & kSegmentPresent) << n;
    EXPECT_TRUE(seg.flags & kSegmentDriven) << n;
    EXPECT_FALSE(seg.flags & kSegmentAligned) << n;
    EXPECT_EQ(seg.channel, static_cast<std::int8_t>(n));
    EXPECT_TRUE(seg.joint_m.allFinite());
  }
  EXPECT_GT(radToDeg(forearm_early.angleTo(s.segments[body::index(body::NodeId::LeftForearm)].q_world_segment)), 2.0);
  EXPECT_GT(radToDeg(head_early.angleTo(s.segments[body::index(body::NodeId::Head)].q_world_segment)), 1.0);
  // Standing on the floor: the lowest sole point is at z = 0, so the pelvis is about hip height up.
  EXPECT_NEAR(s.root_m.z(), SolverParams{}.profile.hipHeight_m(), 0.15);
  EXPECT_TRUE(s.segments[body::index(body::NodeId::Head)].flags & kSegmentHasEnd);
  EXPECT_FALSE(s.segments[body::index(body::NodeId::Chest)].flags & kSegmentHasEnd);
  EXPECT_EQ(s.calibration.phase, CalibrationPhase::Idle);
  EXPECT_EQ(s.calibration.aligned, 0);
}

TEST(Solver, GyroStepOnAStillSuitFindsEachSensorsBias) {
  SimFrames frames(bodyMotion("builtin:tpose"), kRate);
  auto solver = makeSolver(paramsFor(frames));
  ASSERT_TRUE(solver);
  Snapshot s;
  run(*solver, frames, 0.5, s);
  ASSERT_TRUE(solver->apply(calibrate(CalibrationStep::Gyro)));
  EXPECT_FALSE(solver->apply(calibrate(CalibrationStep::Mag)));  // one step at a time
  run(*solver, frames, 2.0, s);
  EXPECT_EQ(s.calibration.phase, CalibrationPhase::Running);
  EXPECT_GT(s.calibration.progress, 0.3f);
  EXPECT_LT(s.calibration.progress, 0.7f);
  EXPECT_NE(std::string(s.calibration.message).find("still"), std::string::npos) << s.calibration.message;
  run(*solver, frames, 4.0, s);
  ASSERT_EQ(s.calibration.phase, CalibrationPhase::Done) << s.calibration.message;
  EXPECT_EQ(s.calibration.step, CalibrationStep::Gyro);
  double worst_dps = 0.0;
  for (std::size_t c = 0; c < kNodeCount; ++c) {
    const Vec3 truth_dps = frames.generator().sensor(c).gyroBias_dps();
    const Vec3 estimate_dps = solver->calibration(body::Channel(c)).gyro_bias_rad_s * kDegPerRad;
    worst_dps = std::max(worst_dps, (truth_dps - estimate_dps).cwiseAbs().maxCoeff());
    EXPECT_TRUE(s.segments[c].flags & kSegmentGyroCalibrated);
  }
  EXPECT_LT(worst_dps, 0.1);
  auto update = solver->takeCalibrationUpdate();
  ASSERT_TRUE(update);
  EXPECT_EQ(update->channels.size(), kNodeCount);
  EXPECT_FALSE(solver->takeCalibrationUpdate());  // taken once
}

TEST(Solver, GyroStepOnAStillSuitSucceedsWhenFortyPercentOfTheFramesAreLost) {
  SimFrames frames(bodyMotion("builtin:tpose"), kRate);
  // The step runs 3 s and needs 2 s of rest: the lost frames must not count as time without rest.
  auto solver = makeSolver(paramsFor(frames));
  ASSERT_TRUE(solver);
  Snapshot s;
  ASSERT_TRUE(solver->apply(calibrate(CalibrationStep::Gyro)));
  std::uint64_t k = 0;
  while (frames.t_s() < 3.5) {
    const protocol::DataFrame& frame = frames.next();
    if (++k % 5 >= 2) solver->solve(frame, s);  // two frames in five lost on the way
  }
  ASSERT_EQ(s.calibration.phase, CalibrationPhase::Done) << s.calibration.message;
  EXPECT_TRUE(solver->takeCalibrationUpdate());
}

TEST(Solver, GyroStepFailsClearlyWhenThePersonMoves) {
  SimFrames frames(bodyMotion("builtin:idle"), kRate);
  auto solver = makeSolver(paramsFor(frames));
  ASSERT_TRUE(solver);
  Snapshot s;
  ASSERT_TRUE(solver->apply(calibrate(CalibrationStep::Gyro)));
  run(*solver, frames, 3.5, s);
  ASSERT_EQ(s.calibration.phase, CalibrationPhase::Failed);
  EXPECT_NE(std::string(s.calibration.message).find("of rest found"), std::string::npos) << s.calibration.message;
  EXPECT_FALSE(solver->takeCalibrationUpdate());
  EXPECT_EQ(solver->calibration(body::Channel(4)).flags, 0u);
}

TEST(Solver, MagStepFailsWithTheFitsReasonWhenTheSensorsDoNotTurn) {
  SimFrames frames(bodyMotion("builtin:tpose"), kRate);
  SolverParams p = paramsFor(frames);
  p.mag_calibration_s = 3.0;
  auto solver = makeSolver(p);
  ASSERT_TRUE(solver);
  Snapshot s;
  ASSERT_TRUE(solver->apply(calibrate(CalibrationStep::Mag)));
  run(*solver, frames, 3.5, s);
  ASSERT_EQ(s.calibration.phase, CalibrationPhase::Failed);
  const std::string message = s.calibration.message;
  EXPECT_NE(message.find("Mag failed on 47 sensor(s)"), std::string::npos) << message;
  EXPECT_NE(message.find("magnetometer fit refused"), std::string::npos) << message;  // the fit's own reason
}

TEST(Solver, CalibrationRoutineThenTheSegmentsFollowTheGroundTruth) {
  SimFrames frames(bodyMotion("builtin:demo"), kRate);
  const auto& routine = frames.motion().calibrationRoutine();
  ASSERT_TRUE(routine);
  SolverParams p = paramsFor(frames);
  // The simulated performer faces north; with the heading given, the alignment has no heading to guess.
  p.alignment.heading_source = body::HeadingSource::Given;
  p.alignment.forward_heading_rad = 0.5 * kPi;
  sim::CalibrationSchedule schedule;
  ASSERT_TRUE(sim::calibrationSchedule(*routine, p.gyro_calibration_s, p.mag_calibration_s, p.pose_calibration_s,
                                       schedule));
  auto solver = makeSolver(p);
  ASSERT_TRUE(solver);
  Snapshot s;
  run(*solver, frames, schedule.gyro_start_s, s);
  ASSERT_TRUE(solver->apply(calibrate(CalibrationStep::Gyro)));
  run(*solver, frames, schedule.mag_start_s, s);
  ASSERT_EQ(s.calibration.phase, CalibrationPhase::Done) << s.calibration.message;
  ASSERT_TRUE(solver->apply(calibrate(CalibrationStep::Mag)));
  run(*solver, frames, schedule.pose_start_s, s);
  ASSERT_EQ(s.calibration.phase, CalibrationPhase::Done) << s.calibration.message;
  ASSERT_EQ(s.calibration.step, CalibrationStep::Mag);
  double worst_offset_uT = 0.0;
  for (std::size_t c = 0; c < kNodeCount; ++c) {
    const Vec3 truth = frames.generator().sensor(c).errors().mag_hard_iron_uT;
    worst_offset_uT = std::max(worst_offset_uT, (solver->calibration(body::Channel(c)).mag_offset_uT - truth).norm());
    EXPECT_TRUE(s.segments[c].flags & kSegmentMagCalibrated) << c;
  }
  EXPECT_LT(worst_offset_uT, 5.0);
  ASSERT_TRUE(solver->apply(calibrate(CalibrationStep::TPose)));
  run(*solver, frames, schedule.done_s, s);
  ASSERT_EQ(s.calibration.phase, CalibrationPhase::Done) << s.calibration.message;
  EXPECT_EQ(s.calibration.aligned, 1);
  ASSERT_NE(solver->alignment(), nullptr);
  EXPECT_EQ(solver->alignment()->aligned().count(), kNodeCount);

  // The demo's actions: reach, grab, carry, point, wave. Every segment near the truth.
  double worst_deg = 0.0;
  std::size_t worst_node = 0;
  double sum_deg = 0.0;
  std::size_t samples = 0;
  for (double t = schedule.done_s + 2.0; t < schedule.done_s + 16.0; t += 0.5) {
    run(*solver, frames, t, s);
    const sim::BodyTruth truth = frames.motion().truth(frames.t_s());
    for (std::size_t n = 0; n < kNodeCount; ++n) {
      ASSERT_TRUE(s.segments[n].flags & kSegmentAligned) << n;
      const double err = radToDeg(s.segments[n].q_world_segment.angleTo(truth.q_world_segment[n]));
      sum_deg += err;
      ++samples;
      if (err > worst_deg) {
        worst_deg = err;
        worst_node = n;
      }
    }
  }
  // Mostly within a few degrees; the largest errors come during the fast reach and wave, on the arms and the
  // small finger segments.
  EXPECT_LT(sum_deg / static_cast<double>(samples), 3.0);
  EXPECT_LT(worst_deg, 12.0) << body::nodeName(body::nodeAt(worst_node));
}

TEST(Solver, ReportsTheScenesObjectsAndTheHands) {
  SimFrames frames(bodyMotion("builtin:idle"), kRate);
  auto solver = makeSolver(paramsFor(frames), kCupScene);
  ASSERT_TRUE(solver);
  Snapshot s;
  run(*solver, frames, 1.0, s);
  ASSERT_EQ(s.object_count, 2);
  EXPECT_STREQ(s.objects[0].id, "cup");
  EXPECT_STREQ(s.objects[1].id, "table");
  EXPECT_TRUE(s.objects[0].flags & kObjectGrabbable);
  EXPECT_FALSE(s.objects[1].flags & kObjectGrabbable);
  EXPECT_NEAR(s.objects[0].bounding_radius_m, 0.05, 0.01);
  EXPECT_TRUE(s.objects[1].position_m.isApprox(Vec3(1, 1, 0.7)));
  for (std::size_t h = 0; h < 2; ++h) {
    const HandSnapshot& hand = s.hands[h];
    EXPECT_EQ(hand.present, 1);
    const auto node = body::index(body::handOf(h == 0 ? body::Side::Left : body::Side::Right));
    // The palm centre lies within a hand's length of the wrist.
    EXPECT_LT((hand.palm_m - s.segments[node].joint_m).norm(), 0.15);
    EXPECT_EQ(hand.gesture < 0, hand.gesture_label[0] == '\0');
  }
  // The fingers go through gestures in the idle motion: some stable gesture shows up on the left hand.
  bool labelled = false;
  for (double t = 1.0; t < 12.0 && !labelled; t += 0.05) {
    run(*solver, frames, t, s);
    labelled = s.hands[0].gesture >= 0 && s.hands[0].gesture_label[0] != '\0' && s.hands[0].confidence > 0.0f;
  }
  EXPECT_TRUE(labelled);

  ASSERT_TRUE(solver->apply(LoadScene{}));
  run(*solver, frames, frames.t_s() + 0.1, s);
  EXPECT_EQ(s.object_count, 0);
  EXPECT_EQ(s.objects[0].id[0], '\0');
}

// The largest scene a snapshot carries, loaded as JSON or parsed already (the session parses off the processing
// thread): every object is solved in its place; one more is refused and the old scene stays.
TEST(Solver, SolvesTheLargestSceneAndRefusesOneObjectMore) {
  const auto spheres = [](std::size_t count) {
    std::string objects;
    for (std::size_t i = 0; i < count; ++i) {
      objects += (i ? "," : "") + std::string(R"({"id": "s)") + std::to_string(i) +
                 R"(", "shape": {"type": "sphere", "radius_m": 0.03}, "position_m": [)" + std::to_string(0.1 * static_cast<double>(i)) +
                 ", 5, 1]}";
    }
    return R"({"objects": [)" + objects + "]}";
  };
  SimFrames frames(bodyMotion("builtin:idle"), kRate);
  auto solver = makeSolver(paramsFor(frames), spheres(kMaxObjects));
  ASSERT_TRUE(solver);
  Snapshot s;
  run(*solver, frames, 0.5, s);
  ASSERT_EQ(s.object_count, kMaxObjects);
  for (std::size_t i = 0; i < kMaxObjects; ++i) {
    EXPECT_STREQ(s.objects[i].id, ("s" + std::to_string(i)).c_str());
    EXPECT_NEAR(s.objects[i].position_m.x(), 0.1 * static_cast<double>(i), 1e-6);
    EXPECT_EQ(s.objects[i].flags & kObjectFalling, 0) << i;
  }

  LoadScene load{spheres(kMaxObjects + 1), nullptr};
  const Status refused = solver->apply(load);
  ASSERT_FALSE(refused);
  EXPECT_NE(refused.error().message.find("at most 64"), std::string::npos) << refused.error().message;
  // A scene parsed elsewhere is held to the same limit (objects added past what the parser allows).
  auto parsed = interact::parseScene(spheres(kMaxObjects));
  ASSERT_TRUE(parsed);
  parsed->objects.push_back(parsed->objects.back());
  load.scene = std::make_shared<const interact::Scene>(std::move(*parsed));
  EXPECT_FALSE(solver->apply(load));
  EXPECT_EQ(solver->sceneJson(), spheres(kMaxObjects));
  run(*solver, frames, 0.6, s);
  EXPECT_EQ(s.object_count, kMaxObjects);

  // The same scene parsed already solves as the JSON does.
  auto again = interact::parseScene(spheres(3));
  ASSERT_TRUE(again);
  load.scene_json = spheres(3);
  load.scene = std::make_shared<const interact::Scene>(std::move(*again));
  ASSERT_TRUE(solver->apply(load));
  run(*solver, frames, 0.7, s);
  EXPECT_EQ(s.object_count, 3);
  EXPECT_EQ(solver->sceneJson(), spheres(3));
}

TEST(Solver, SameFramesAndCommandsGiveBitIdenticalSnapshots) {
  SimFrames frames(bodyMotion("builtin:demo"), kRate);
  std::vector<protocol::DataFrame> recorded;
  for (int k = 0; k < 12 * kRate; ++k) recorded.push_back(frames.next());
  // Every kind of command, at fixed frames.
  std::vector<std::pair<std::size_t, SolverCommand>> commands;
  commands.emplace_back(50, calibrate(CalibrationStep::Gyro));
  commands.emplace_back(120, LoadScene{kCupScene, nullptr});
  SetCalibration set;
  set.channel = body::Channel(3);
  set.calibration.flags = fusion::SensorCalibration::kGyroBias;
  set.calibration.gyro_bias_rad_s = Vec3(0.001, -0.002, 0.003);
  commands.emplace_back(500, set);
  commands.emplace_back(900, calibrate(CalibrationStep::TPose));

  const auto solveAll = [&](std::vector<Snapshot>& out) {
    auto solver = makeSolver(paramsFor(frames));
    ASSERT_TRUE(solver);
    out.resize(recorded.size());
    std::size_t next = 0;
    for (std::size_t k = 0; k < recorded.size(); ++k) {
      while (next < commands.size() && commands[next].first == k) {
        // What a recording holds: the command's JSON, read back.
        auto parsed = solverCommandFromJson(toJson(commands[next++].second));
        ASSERT_TRUE(parsed);
        (void)solver->apply(*parsed);
      }
      solver->solve(recorded[k], out[k]);
    }
  };
  std::vector<Snapshot> a;
  std::vector<Snapshot> b;
  solveAll(a);
  solveAll(b);
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t k = 0; k < a.size(); ++k) {
    const std::string diff = testing::firstDifference(a[k], b[k]);
    ASSERT_TRUE(diff.empty()) << "frame " << k << ": " << diff;
  }
  EXPECT_EQ(a.back().object_count, 2);
}

// ------------------------------------------------------------------------------------------- every field
/// Converts to any type: an aggregate's field count is the largest number of these it can be initialised from.
struct AnyField {
  template <typename T>
  operator T() const;  // declared only: used in unevaluated checks
};

template <typename T, std::size_t... I>
constexpr bool initialisableFrom(std::index_sequence<I...>) {
  return requires { T{(static_cast<void>(I), AnyField{})...}; };
}

/// The number of fields of the aggregate T.
template <typename T, std::size_t N = 0>
constexpr std::size_t fieldCount() {
  if constexpr (initialisableFrom<T>(std::make_index_sequence<N + 1>{})) {
    return fieldCount<T, N + 1>();
  } else {
    return N;
  }
}

static_assert(fieldCount<protocol::SensorRanges>() == 2);  // the counting itself
static_assert(fieldCount<body::HandPlacementParams>() == 2);
static_assert(fieldCount<body::FloorContactParams>() == 3);

using Json = nlohmann::json;

/// Every value of a JSON document by its path ("filter.tau_acc_s"); arrays (vectors, quaternions, tables) are
/// single values.
void leavesOf(const Json& j, const std::string& path, std::map<std::string, Json>& out) {
  if (j.is_object()) {
    for (const auto& [key, value] : j.items()) leavesOf(value, path.empty() ? key : path + "." + key, out);
  } else {
    out[path] = j;
  }
}

/// A struct's JSON object has one key per field but the fields the solver sets itself (`derived`).
template <typename T>
void expectEveryFieldWritten(const Json& json, const std::string& where, std::size_t derived = 0,
                             std::size_t keys_per_field = 1) {
  ASSERT_TRUE(json.contains(where) || where.empty()) << where;
  const Json& object = where.empty() ? json : json.at(where);
  ASSERT_TRUE(object.is_object()) << where;
  EXPECT_EQ(object.size(), (fieldCount<T>() - derived) * keys_per_field)
      << "'" << (where.empty() ? "solver" : where) << "' has " << object.size() << " keys for " << fieldCount<T>()
      << " fields (" << derived << " set by the solver itself): a field of the struct has no JSON form in "
         "solver_json.cpp, or the fields the solver sets itself changed (say so here)";
}

/// A double changed to another value that needs all 17 digits to read back.
double changed(double v) { return v * 1.25 + 1.0 / 3.0; }

/// SolverParams with every field that is written set to a value other than its default.
SolverParams everyFieldChanged() {
  SolverParams p;
  p.sample_rate_hz = 1000.0;
  p.mag_rate_hz = 50;
  p.ranges = {8, 1000};

  fusion::OrientationFilterParams& f = p.filter;
  for (double* v : {&f.tau_acc_s, &f.tau_mag_s, &f.correction_rate_hz, &f.bias_tau_motion_s, &f.bias_tau_rest_s,
                    &f.bias_max_rad_s, &f.rest_filter_tau_s, &f.rest_gyr_threshold_rad_s, &f.rest_acc_threshold_m_s2,
                    &f.rest_min_time_s, &f.mag_norm_threshold, &f.mag_dip_threshold_rad,
                    &f.mag_min_undisturbed_time_s, &f.mag_max_rejection_time_s, &f.mag_rejection_factor,
                    &f.mag_new_time_s, &f.mag_new_heading_threshold_rad, &f.mag_new_first_time_s, &f.mag_ref_tau_s}) {
    *v = changed(*v);
  }
  f.motion_bias_estimation = !f.motion_bias_estimation;
  f.mag_bias_estimation = !f.mag_bias_estimation;

  auto profile = body::BodyProfile::fromHeight(1.62);
  EXPECT_TRUE(profile);
  if (profile) p.profile = *profile;
  body::BodyProfile& b = p.profile;
  for (double* v : {&b.pelvis_length_m, &b.chest_length_m, &b.head_length_m, &b.shoulder_width_m,
                    &b.upper_arm_length_m, &b.forearm_length_m, &b.hip_width_m, &b.thigh_length_m,
                    &b.shank_length_m, &b.ankle_height_m, &b.foot_length_m}) {
    *v += 1.0 / 300.0;
  }
  b.left_hand = body::HandProfile::fromSize(0.17 + 1.0 / 3000.0, 0.08);
  b.right_hand = body::HandProfile::fromSize(0.2, 0.09 + 1.0 / 3000.0);

  body::SensorMap map = body::SensorMap::empty();  // node n on channel n + 1, the last node on channel 0
  for (std::size_t n = 0; n < kNodeCount; ++n) {
    EXPECT_TRUE(map.assign(body::Channel((n + 1) % kNodeCount), body::nodeAt(n)));
  }
  p.sensor_map = map;

  body::AlignmentParams& a = p.alignment;
  a.pose = body::RestPose::NPose;
  a.heading_source = body::HeadingSource::Given;
  a.forward_heading_rad = changed(a.forward_heading_rad);
  for (std::size_t n = 0; n < kNodeCount; ++n) {
    a.q_segment_sensor_nominal[n] = Quat::fromAxisAngle(Vec3(1.0, 2.0, 3.0 + static_cast<double>(n)), 0.3);
  }
  a.max_tilt_error_rad = changed(a.max_tilt_error_rad);
  a.max_heading_error_rad = changed(a.max_heading_error_rad);
  a.heading_outlier_rad = changed(a.heading_outlier_rad);

  p.floor.hysteresis_m = changed(p.floor.hysteresis_m);
  p.floor.floor_height_m = changed(p.floor.floor_height_m);
  p.floor.start_xy_m = Vec3(1.0 / 3.0, 2.0, 0.0);

  interact::InteractionParams& i = p.interaction;
  for (double* v : {&i.filter.hold_s, &i.filter.enter_ratio, &i.filter.release_ratio,
                    &i.colliders.finger_radius_ratio, &i.colliders.palm_radius_ratio, &i.grid_cell_m,
                    &i.velocity_smoothing_s, &i.fall_step_s}) {
    *v = changed(*v);
  }

  p.gyro_calibration_s = changed(p.gyro_calibration_s);
  p.mag_calibration_s = changed(p.mag_calibration_s);
  p.pose_calibration_s = changed(p.pose_calibration_s);
  p.undriven.neutral_pose = body::RestPose::TPose;
  p.undriven.pelvis_heading_rad = changed(p.undriven.pelvis_heading_rad);
  p.gaps.reacquire_after_s = changed(p.gaps.reacquire_after_s);
  p.gaps.return_blend_s = changed(p.gaps.return_blend_s);
  p.gaps.lost_after_s = changed(p.gaps.lost_after_s);
  p.joints.hinges = !p.joints.hinges;
  p.joints.hinge_heading_tau_s = changed(p.joints.hinge_heading_tau_s);
  p.joints.max_hinge_turn_rad = changed(p.joints.max_hinge_turn_rad);
  p.hand_placement.wrist_m = {Vec3(-0.1, 1.0 / 3.0, 1.2), Vec3(0.1, 1.0 / 7.0, 1.1)};
  p.hand_placement.default_offset_m = Vec3(0.4, 0.2, 1.0 / 9.0);

  fusion::GyroBiasParams& g = p.gyro_bias;
  for (double* v : {&g.window_s, &g.max_gyr_std_rad_s, &g.max_gyr_mean_rad_s, &g.max_acc_std_m_s2, &g.min_rest_s}) {
    *v = changed(*v);
  }
  p.mag_fit.field_norm_uT = changed(p.mag_fit.field_norm_uT);
  p.mag_fit.min_coverage = changed(p.mag_fit.min_coverage);
  p.mag_fit.max_residual = changed(p.mag_fit.max_residual);
  p.mag_fit.min_samples += 3;
  p.fit_gyro_sensitivity = !p.fit_gyro_sensitivity;
  fusion::GyroSensitivityParams& s = p.gyro_sensitivity;
  for (double* v : {&s.window_s, &s.stride_s, &s.min_turn_rad, &s.max_gap_s, &s.max_correction}) *v = changed(*v);
  s.min_windows += 3;
  s.iterations += 3;
  p.fit_hinge_axes = !p.fit_hinge_axes;
  fusion::HingeAxisParams& h = p.hinge_axes;
  for (double* v : {&h.min_rate_rad_s, &h.min_flexion_rate_rad_s, &h.max_relative_residual}) *v = changed(*v);
  h.min_samples += 3;
  h.max_iterations += 3;
  p.stillness.max_gyro_rad_s = changed(p.stillness.max_gyro_rad_s);
  p.stillness.max_spread_rad = changed(p.stillness.max_spread_rad);
  p.stillness.min_samples += 3;
  p.use_uncalibrated_mag = !p.use_uncalibrated_mag;
  return p;
}

TEST(SolverJson, EveryFieldOfTheParamsIsWrittenAndReadBackExactly) {
  const Json defaults = Json::parse(toJson(SolverParams{}));

  // Every field of every struct has its key (the fields the solver sets itself aside): a field added to a struct
  // without a JSON form fails here.
  expectEveryFieldWritten<SolverParams>(defaults, "");
  expectEveryFieldWritten<protocol::SensorRanges>(defaults, "ranges");
  expectEveryFieldWritten<fusion::OrientationFilterParams>(defaults, "filter");
  // profile: height_m, segments_m (one key per length), hands (left, right)
  expectEveryFieldWritten<body::BodyProfile>(defaults["profile"], "segments_m", 3);
  EXPECT_EQ(defaults["profile"].size(), 3u);
  expectEveryFieldWritten<body::HandProfile>(defaults["profile"]["hands"], "left");
  expectEveryFieldWritten<body::AlignmentParams>(defaults, "alignment");
  expectEveryFieldWritten<body::FloorContactParams>(defaults, "floor");
  expectEveryFieldWritten<interact::InteractionParams>(defaults, "interaction");
  expectEveryFieldWritten<interact::GestureFilterParams>(defaults["interaction"], "filter");
  expectEveryFieldWritten<interact::HandColliderParams>(defaults["interaction"], "colliders");
  expectEveryFieldWritten<body::UndrivenParams>(defaults, "undriven");
  expectEveryFieldWritten<DataGapParams>(defaults, "gaps");
  expectEveryFieldWritten<JointConstraintParams>(defaults, "joints");
  expectEveryFieldWritten<fusion::GyroBiasParams>(defaults, "gyro_bias");
  expectEveryFieldWritten<fusion::MagFitParams>(defaults, "mag_fit");
  expectEveryFieldWritten<fusion::GyroSensitivityParams>(defaults, "gyro_sensitivity");
  expectEveryFieldWritten<fusion::HingeAxisParams>(defaults, "hinge_axes");
  expectEveryFieldWritten<body::StillnessParams>(defaults, "stillness");
  // hand_placement: the wrists (one key per hand, left out while unset) and the default offset
  const SolverParams p = everyFieldChanged();
  const Json json = Json::parse(toJson(p));
  EXPECT_EQ(json["hand_placement"].size(), fieldCount<body::HandPlacementParams>() + 1);

  // Every value differs from its default (a key the test does not change fails here), and none is lost.
  std::map<std::string, Json> before;
  std::map<std::string, Json> after;
  leavesOf(defaults, "", before);
  leavesOf(json, "", after);
  for (const auto& [path, value] : before) EXPECT_TRUE(after.contains(path)) << path << " is lost";
  for (const auto& [path, value] : after) {
    if (path == "sensor_map.base") continue;  // the form's marker: the channels are written over an empty map
    const auto it = before.find(path);
    if (it != before.end()) {
      EXPECT_NE(value, it->second) << path << " keeps its default " << value.dump();
    }
  }
  EXPECT_GT(after.size(), 150u);

  // The round trip is exact: the same JSON, the same bits.
  auto back = solverParamsFromJson(toJson(p));
  ASSERT_TRUE(back) << back.error().describe();
  EXPECT_EQ(Json::parse(toJson(*back)), json);
  EXPECT_EQ(toJson(*back), toJson(p));
  EXPECT_EQ(back->sample_rate_hz, 1000.0);
  EXPECT_EQ(back->ranges, (protocol::SensorRanges{8, 1000}));
  EXPECT_EQ(back->alignment.forward_heading_rad, p.alignment.forward_heading_rad);
  EXPECT_EQ(back->floor.start_xy_m.x(), 1.0 / 3.0);
  EXPECT_EQ(back->sensor_map, p.sensor_map);
  EXPECT_EQ(back->gyro_sensitivity.iterations, p.gyro_sensitivity.iterations);
  EXPECT_EQ(back->profile.left_hand.phalanx_m, p.profile.left_hand.phalanx_m);
  EXPECT_EQ(back->hand_placement.wrist_m, p.hand_placement.wrist_m);
  for (std::size_t n = 0; n < kNodeCount; ++n) {
    const Quat& qa = back->alignment.q_segment_sensor_nominal[n];
    const Quat& qb = p.alignment.q_segment_sensor_nominal[n];
    EXPECT_TRUE(qa.w() == qb.w() && qa.x() == qb.x() && qa.y() == qb.y() && qa.z() == qb.z()) << n;
  }
}

TEST(SolverJson, ParamsAreRefusedWithTheFieldsName) {
  // Missing fields are the defaults; wrong ones are refused with the field's name.
  auto defaults = solverParamsFromJson("{}");
  ASSERT_TRUE(defaults);
  EXPECT_EQ(toJson(*defaults), toJson(SolverParams{}));
  auto wrong = solverParamsFromJson(R"({"filter": {"tau_acc_s": "slow"}})");
  ASSERT_FALSE(wrong);
  EXPECT_NE(wrong.error().message.find("solver.filter.tau_acc_s"), std::string::npos) << wrong.error().message;
  auto pose = solverParamsFromJson(R"({"alignment": {"pose": "apose"}})");
  ASSERT_FALSE(pose);
  EXPECT_NE(pose.error().message.find("tpose, npose"), std::string::npos) << pose.error().message;
  EXPECT_FALSE(solverParamsFromJson("[1, 2"));
  EXPECT_FALSE(solverParamsFromJson(R"({"mag_rate_hz": 300})"));
}

TEST(SolverJson, CommandsRoundTrip) {
  std::vector<SolverCommand> commands;
  commands.push_back(calibrate(CalibrationStep::NPose));
  commands.push_back(CancelCalibration{});
  commands.push_back(LoadScene{kCupScene, nullptr});
  SetCalibration set;
  set.channel = body::Channel(12);
  set.calibration.flags = 5;
  set.calibration.gyro_bias_rad_s = Vec3(0.1, 0.2, 1.0 / 7.0);
  set.calibration.mag_matrix(0, 1) = 0.01;
  set.calibration.mag_matrix(1, 0) = 0.01;
  set.calibration.mag_fit_coverage = 0.77;
  commands.push_back(set);
  commands.push_back(ResetAlignment{});
  SetAlignment align;
  align.alignment.pose = body::RestPose::NPose;
  align.alignment.forward_heading_rad = 1.25;
  align.alignment.q_segment_sensor[3] = Quat::fromAxisAngle(Vec3(0, 1, 1), 0.4);
  align.alignment.tilt_error_rad[3] = 0.02;
  commands.push_back(align);

  SetFilterState filters;
  fusion::OrientationFilterState state;
  state.q_gyr = {0.5, 0.5, 0.5, 0.5000000000000001};  // kept as is, not normalised
  state.bias_rad_s = Vec3(1e-3, 2e-3, -3e-3);
  state.mag_initialised = true;
  state.samples = 123456789;
  filters.filters.emplace_back(body::nodeAt(9), state);
  filters.floor = body::FloorContactState{true, body::ContactPoint::RightToe, Vec3(0.1, 0.2, 0.0), 3};
  commands.push_back(filters);

  for (const SolverCommand& command : commands) {
    const std::string json = toJson(command);
    auto back = solverCommandFromJson(json);
    ASSERT_TRUE(back) << json << ": " << back.error().describe();
    EXPECT_EQ(back->index(), command.index());
    EXPECT_EQ(toJson(*back), json);
  }
  auto set_back = solverCommandFromJson(toJson(commands[3]));
  ASSERT_TRUE(set_back);
  EXPECT_EQ(std::get<SetCalibration>(*set_back).calibration, set.calibration);
  auto align_back = solverCommandFromJson(toJson(commands[5]));
  ASSERT_TRUE(align_back);
  EXPECT_TRUE(std::get<SetAlignment>(*align_back).alignment.q_segment_sensor[3].has_value());
  EXPECT_FALSE(std::get<SetAlignment>(*align_back).alignment.q_segment_sensor[4].has_value());

  auto filters_back = solverCommandFromJson(toJson(commands[6]));
  ASSERT_TRUE(filters_back);
  const auto& restored = std::get<SetFilterState>(*filters_back);
  ASSERT_EQ(restored.filters.size(), 1u);
  EXPECT_EQ(restored.filters[0].first, body::nodeAt(9));
  EXPECT_EQ(restored.filters[0].second.q_gyr, state.q_gyr);
  EXPECT_EQ(restored.filters[0].second.samples, 123456789u);
  ASSERT_TRUE(restored.floor);
  EXPECT_EQ(restored.floor->contact, body::ContactPoint::RightToe);

  auto unknown = solverCommandFromJson(R"({"kind": "dance"})");
  ASSERT_FALSE(unknown);
  EXPECT_NE(unknown.error().message.find("calibrate"), std::string::npos) << unknown.error().message;
  EXPECT_FALSE(solverCommandFromJson(R"({"kind": "calibrate"})"));
  EXPECT_FALSE(solverCommandFromJson(R"({"kind": "set_calibration", "channel": -1})"));
}

// Recordings hold these forms: a command written today must read as the same bytes that recordings made before
// hold (the JSON is compared as text).
TEST(SolverJson, EachCommandIsWrittenInItsRecordedForm) {
  SetCalibration set;
  set.channel = body::Channel(12);
  set.calibration.flags = 5;
  SetFilterState filters;
  fusion::OrientationFilterState state;
  state.samples = 7;
  filters.filters.emplace_back(body::nodeAt(9), state);
  filters.floor = body::FloorContactState{true, body::ContactPoint::RightToe, Vec3(0.5, 0.25, 0.0), 3};
  SetAlignment align;
  align.alignment.q_segment_sensor[3] = Quat(0.5, 0.5, -0.5, 0.5);
  align.alignment.tilt_error_rad[3] = 0.125;
  const std::pair<SolverCommand, std::string> expected[] = {
      {Calibrate{CalibrationStep::TPose}, R"({"kind":"calibrate","step":"tpose"})"},
      {CancelCalibration{}, R"({"kind":"cancel_calibration"})"},
      {LoadScene{R"({"objects": []})", nullptr}, R"({"kind":"load_scene","scene":"{\"objects\": []}"})"},
      {ResetAlignment{}, R"({"kind":"reset_alignment"})"},
      {SetHandPose{body::Side::Left, std::nullopt}, R"({"kind":"set_hand_pose","release":true,"side":"left"})"},
      {SetHandPose{body::Side::Right, body::HandPose{Vec3(0.25, -0.5, 1.125), Quat(0.5, 0.5, -0.5, 0.5)}},
       R"({"kind":"set_hand_pose","q_world_hand":[0.5,0.5,-0.5,0.5],"side":"right","wrist_m":[0.25,-0.5,1.125]})"},
  };
  for (const auto& [command, json] : expected) EXPECT_EQ(toJson(command), json);
  // The longer forms: their keys, and the values that name things.
  const Json set_json = Json::parse(toJson(set));
  EXPECT_EQ(set_json["kind"], "set_calibration");
  EXPECT_EQ(set_json["channel"], 12);
  EXPECT_EQ(set_json["calibration"]["flags"], 5);
  EXPECT_EQ(set_json.size(), 3u);
  const Json filters_json = Json::parse(toJson(filters));
  EXPECT_EQ(filters_json["kind"], "set_filter_state");
  EXPECT_EQ(filters_json["filters"]["left_thigh"]["samples"], 7);
  EXPECT_EQ(filters_json["floor"]["contact"], "right_toe");
  EXPECT_EQ(filters_json.size(), 3u);
  const Json align_json = Json::parse(toJson(align));
  EXPECT_EQ(align_json["kind"], "set_alignment");
  EXPECT_EQ(align_json["alignment"]["q_segment_sensor"].size(), 1u);
  EXPECT_EQ(align_json["alignment"]["tilt_error_rad"][std::string(body::nodeName(body::nodeAt(3)))], 0.125);
}

}  // namespace
}  // namespace imucap::runtime
