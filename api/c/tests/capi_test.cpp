// The C ABI without a connection: layout, versions, names, errors, configuration checks, Unity conversions.
// Everything goes through libimucap.so, like any user.

#include "imucap/imucap.h"

#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstddef>
#include <cstring>
#include <set>
#include <string>
#include <thread>

namespace {

TEST(CapiVersion, MatchesTheHeaderAndTheProject) {
  EXPECT_EQ(imucap_version(), static_cast<std::uint32_t>(IMUCAP_VERSION));
  EXPECT_STREQ(imucap_version_string(), IMUCAP_PROJECT_VERSION);
}

TEST(CapiLayout, StructSizesAgreeWithTheHeader) {
  EXPECT_EQ(imucap_struct_size(IMUCAP_STRUCT_VEC3), sizeof(imucap_vec3));
  EXPECT_EQ(imucap_struct_size(IMUCAP_STRUCT_QUAT), sizeof(imucap_quat));
  EXPECT_EQ(imucap_struct_size(IMUCAP_STRUCT_SEGMENT), sizeof(imucap_segment));
  EXPECT_EQ(imucap_struct_size(IMUCAP_STRUCT_HAND), sizeof(imucap_hand));
  EXPECT_EQ(imucap_struct_size(IMUCAP_STRUCT_OBJECT), sizeof(imucap_object));
  EXPECT_EQ(imucap_struct_size(IMUCAP_STRUCT_HARDWARE), sizeof(imucap_hardware));
  EXPECT_EQ(imucap_struct_size(IMUCAP_STRUCT_CALIBRATION), sizeof(imucap_calibration));
  EXPECT_EQ(imucap_struct_size(IMUCAP_STRUCT_RECORDING), sizeof(imucap_recording));
  EXPECT_EQ(imucap_struct_size(IMUCAP_STRUCT_FRAME), sizeof(imucap_frame));
  EXPECT_EQ(imucap_struct_size(IMUCAP_STRUCT_SESSION_CONFIG), sizeof(imucap_session_config));
  EXPECT_EQ(imucap_struct_size(IMUCAP_STRUCT_SIMULATOR_CONFIG), sizeof(imucap_simulator_config));
  EXPECT_EQ(imucap_struct_size(IMUCAP_STRUCT_STATS), sizeof(imucap_stats));
  EXPECT_EQ(imucap_struct_size(IMUCAP_STRUCT_LOG_MESSAGE), sizeof(imucap_log_message));
  EXPECT_EQ(imucap_struct_size(-1), 0U);
  EXPECT_EQ(imucap_struct_size(IMUCAP_STRUCT_COUNT), 0U);
  // The layout the bindings spell out: 8-byte fields on 8-byte offsets, whole struct a multiple of 8.
  EXPECT_EQ(offsetof(imucap_frame, segments) % 8, 0U);
  EXPECT_EQ(offsetof(imucap_frame, hardware) % 8, 0U);
  EXPECT_EQ(offsetof(imucap_frame, recording) % 8, 0U);
  EXPECT_EQ(sizeof(imucap_frame) % 8, 0U);
  EXPECT_EQ(offsetof(imucap_simulator_config, seed), 8U);
}

TEST(CapiNodes, NamesAndParentsFormTheSkeletonTree) {
  ASSERT_EQ(imucap_node_count(), 47);
  std::set<std::string> names;
  for (int i = 0; i < imucap_node_count(); ++i) {
    const char* name = imucap_node_name(i);
    ASSERT_NE(name, nullptr);
    names.insert(name);
    EXPECT_EQ(imucap_node_find(name), i) << name;
  }
  EXPECT_EQ(names.size(), 47U);
  EXPECT_STREQ(imucap_node_name(IMUCAP_NODE_LEFT_HAND), "left_hand");
  EXPECT_STREQ(imucap_node_name(IMUCAP_NODE_LEFT_HAND + 1), "left_thumb_metacarpal");
  EXPECT_STREQ(imucap_node_name(46), "right_little_distal");
  EXPECT_EQ(imucap_node_parent(IMUCAP_NODE_HEAD), IMUCAP_NODE_CHEST);
  EXPECT_EQ(imucap_node_parent(IMUCAP_NODE_RIGHT_HAND), IMUCAP_NODE_RIGHT_FOREARM);
  EXPECT_EQ(imucap_node_parent(46), 45);
  EXPECT_EQ(imucap_node_parent(-3), IMUCAP_ERROR_INVALID_ARGUMENT);
}

TEST(CapiErrors, EveryCodeHasItsOwnText) {
  std::set<std::string> texts;
  for (int code = IMUCAP_ERROR_INTERNAL; code <= IMUCAP_OK; ++code) texts.insert(imucap_error_string(code));
  EXPECT_EQ(texts.size(), 15U);
  EXPECT_STREQ(imucap_error_string(IMUCAP_ERROR_TIMEOUT), "timeout");
  EXPECT_STREQ(imucap_error_string(-1000), "unknown error");
}

struct SessionPtr {
  imucap_session* s = nullptr;
  ~SessionPtr() { imucap_session_destroy(s); }
};

TEST(CapiConfig, DefaultsAreValidAndBadValuesAreNamed) {
  imucap_session_config config;
  imucap_session_config_init(&config);
  EXPECT_EQ(config.struct_size, sizeof(config));
  EXPECT_EQ(config.discovery_port, 47800);
  EXPECT_STREQ(config.bind_address, "0.0.0.0");
  {
    SessionPtr p;
    ASSERT_EQ(imucap_session_create(&config, &p.s), IMUCAP_OK);
    ASSERT_NE(p.s, nullptr);
  }
  auto rejects = [](imucap_session_config c) {
    SessionPtr p;
    const int32_t code = imucap_session_create(&c, &p.s);
    EXPECT_EQ(p.s, nullptr);
    return code;
  };
  imucap_session_config bad = config;
  bad.find_timeout_ms = 0;
  EXPECT_EQ(rejects(bad), IMUCAP_ERROR_INVALID_ARGUMENT);
  bad = config;
  bad.gyro_calibration_s = -1.0f;
  EXPECT_EQ(rejects(bad), IMUCAP_ERROR_INVALID_ARGUMENT);
  bad = config;
  bad.pose_calibration_s = NAN;
  EXPECT_EQ(rejects(bad), IMUCAP_ERROR_INVALID_ARGUMENT);
  bad = config;
  bad.reconnect = 2;
  EXPECT_EQ(rejects(bad), IMUCAP_ERROR_INVALID_ARGUMENT);
  bad = config;
  bad.log_level = 9;
  EXPECT_EQ(rejects(bad), IMUCAP_ERROR_INVALID_ARGUMENT);
  bad = config;
  std::memset(bad.bind_address, 'x', sizeof(bad.bind_address));
  EXPECT_EQ(rejects(bad), IMUCAP_ERROR_INVALID_ARGUMENT);
  bad = config;
  bad.struct_size = 0;
  EXPECT_EQ(rejects(bad), IMUCAP_ERROR_ABI_MISMATCH);

  imucap_simulator_config sim;
  imucap_simulator_config_init(&sim);
  EXPECT_EQ(sim.struct_size, sizeof(sim));
  EXPECT_EQ(sim.sample_rate_hz, 200);
  EXPECT_STREQ(sim.motion, "builtin:idle");
}

TEST(CapiConfig, SimulatorOptionsAreCheckedBeforeAnythingStarts) {
  SessionPtr p;
  ASSERT_EQ(imucap_session_create(nullptr, &p.s), IMUCAP_OK);
  imucap_simulator_config sim;
  imucap_simulator_config_init(&sim);
  sim.height_m = 3.0f;
  EXPECT_EQ(imucap_session_connect_simulator(p.s, &sim), IMUCAP_ERROR_INVALID_ARGUMENT);
  EXPECT_NE(std::string(imucap_last_error_message(p.s)).find("height"), std::string::npos);
  imucap_simulator_config_init(&sim);
  std::strcpy(sim.motion, "still");
  sim.hold_tpose_s = 2.0f;
  EXPECT_EQ(imucap_session_connect_simulator(p.s, &sim), IMUCAP_ERROR_INVALID_ARGUMENT);
  EXPECT_NE(std::string(imucap_last_error_message(p.s)).find("body motion"), std::string::npos);
  imucap_simulator_config_init(&sim);
  std::memset(sim.motion, 'a', sizeof(sim.motion));
  EXPECT_EQ(imucap_session_connect_simulator(p.s, &sim), IMUCAP_ERROR_INVALID_ARGUMENT);
  imucap_simulator_config_init(&sim);
  std::strcpy(sim.motion, "/nonexistent/clip.bvh");
  EXPECT_EQ(imucap_session_connect_simulator(p.s, &sim), IMUCAP_ERROR_NOT_FOUND);
  EXPECT_NE(std::string(imucap_last_error_message(p.s)).find("/nonexistent/clip.bvh"), std::string::npos);
}

TEST(CapiErrors, LastErrorIsPerThread) {
  SessionPtr p;
  ASSERT_EQ(imucap_session_create(nullptr, &p.s), IMUCAP_OK);
  EXPECT_EQ(imucap_session_calibrate(p.s, IMUCAP_CALIBRATION_GYRO), IMUCAP_ERROR_STATE);
  const std::string mine = imucap_last_error_message(p.s);
  EXPECT_NE(mine.find("not connected"), std::string::npos);
  std::string other = "unset";
  std::thread t([&] { other = imucap_last_error_message(p.s); });
  t.join();
  EXPECT_EQ(other, "");
  EXPECT_EQ(imucap_last_error_message(p.s), mine);
}

// ------------------------------------------------------------------------------------------------ Unity

std::array<double, 3> rotate(const imucap_quat& q, std::array<double, 3> v) {
  // v' = q v q*, with doubles.
  const double w = static_cast<double>(q.w), x = static_cast<double>(q.x), y = static_cast<double>(q.y),
               z = static_cast<double>(q.z);
  const double tx = 2.0 * (y * v[2] - z * v[1]);
  const double ty = 2.0 * (z * v[0] - x * v[2]);
  const double tz = 2.0 * (x * v[1] - y * v[0]);
  return {v[0] + w * tx + (y * tz - z * ty), v[1] + w * ty + (z * tx - x * tz), v[2] + w * tz + (x * ty - y * tx)};
}

imucap_quat axisAngle(double x, double y, double z, double deg) {
  const double n = std::sqrt(x * x + y * y + z * z);
  const double h = deg * M_PI / 360.0;
  return {static_cast<float>(std::cos(h)), static_cast<float>(std::sin(h) * x / n),
          static_cast<float>(std::sin(h) * y / n), static_cast<float>(std::sin(h) * z / n)};
}

std::array<double, 3> toUnity(std::array<double, 3> v) { return {v[0], v[2], v[1]}; }

void expectNear(std::array<double, 3> a, std::array<double, 3> b) {
  for (std::size_t i = 0; i < 3; ++i) EXPECT_NEAR(a[i], b[i], 1e-5) << "component " << i;
}

TEST(CapiUnity, PositionsSwapYAndZ) {
  const imucap_vec3 enu{1.0f, 2.0f, 3.0f};  // 1 m east, 2 m north, 3 m up
  imucap_vec3 u{};
  imucap_unity_position(&enu, &u);
  EXPECT_EQ(u.x, 1.0f);  // right = east
  EXPECT_EQ(u.y, 3.0f);  // up
  EXPECT_EQ(u.z, 2.0f);  // forward = north
}

TEST(CapiUnity, RotationsActOnConvertedVectorsAsOnTheOriginals) {
  // For every rotation q and vector v: unity(q) applied to unity(v) == unity(q applied to v).
  for (const imucap_quat q : {axisAngle(0, 0, 1, 90), axisAngle(1, 0, 0, 30), axisAngle(1, -2, 0.5, 123)}) {
    imucap_quat u{};
    imucap_unity_rotation(&q, &u);
    for (const std::array<double, 3> v : {std::array<double, 3>{1, 0, 0}, {0, 1, 0}, {0.3, -0.2, 0.9}}) {
      expectNear(rotate(u, toUnity(v)), toUnity(rotate(q, v)));
    }
  }
}

TEST(CapiUnity, ASegmentInTheTPoseFacingNorthIsTheAvatarsRest) {
  // T-pose facing north: the body frame (x forward, y left, z up) is turned +90 deg about up from ENU.
  const imucap_quat north = axisAngle(0, 0, 1, 90);
  imucap_quat u{};
  imucap_unity_segment_rotation(&north, &u);
  EXPECT_NEAR(std::abs(static_cast<double>(u.w)), 1.0, 1e-6);
  // Facing east: the avatar turns to +x (east), a +90 deg turn about Unity's y.
  const imucap_quat east = axisAngle(0, 0, 1, 0);
  imucap_unity_segment_rotation(&east, &u);
  expectNear(rotate(u, {0, 0, 1}), {1, 0, 0});
  // Any pose: the segment's forward (body x) maps to where the avatar's forward (+z) goes, its left (body y) to
  // where the avatar's left (-x) goes, its up to +y.
  const imucap_quat q = axisAngle(0.2, 1, -0.4, 77);
  imucap_unity_segment_rotation(&q, &u);
  expectNear(rotate(u, {0, 0, 1}), toUnity(rotate(q, {1, 0, 0})));
  expectNear(rotate(u, {-1, 0, 0}), toUnity(rotate(q, {0, 1, 0})));
  expectNear(rotate(u, {0, 1, 0}), toUnity(rotate(q, {0, 0, 1})));
}

}  // namespace

namespace gesture {

/// A right hand in the OpenXR joint order, palm facing -z, fingers along +x, every finger joint flexed by curl[f]
/// radians (thumb first), with a little jitter from `seed`: enough of a hand for the calibration.
std::string handJson(const std::array<double, 5>& curl, unsigned seed, const char* label) {
  std::array<std::array<double, 3>, 26> j{};
  auto jitter = [&seed]() {
    seed = seed * 1103515245U + 12345U;
    return (static_cast<double>((seed >> 16) & 0x7fff) / 32767.0 - 0.5) * 0.1;  // +-0.05 rad
  };
  j[1] = {0.0, 0.0, 0.0};  // wrist
  const std::array<double, 4> knuckle_y{0.025, 0.005, -0.015, -0.033};
  const std::array<double, 3> bone{0.04, 0.025, 0.02};
  for (int f = 0; f < 4; ++f) {
    const int first = 6 + 5 * f;  // metacarpal joint
    j[static_cast<std::size_t>(first)] = {0.02, knuckle_y[static_cast<std::size_t>(f)] * 0.6, 0.0};
    std::array<double, 3> p{0.09, knuckle_y[static_cast<std::size_t>(f)], 0.0};
    j[static_cast<std::size_t>(first + 1)] = p;
    double angle = 0.0;
    for (int k = 0; k < 3; ++k) {
      angle += curl[static_cast<std::size_t>(f + 1)] + jitter();
      p = {p[0] + bone[static_cast<std::size_t>(k)] * std::cos(angle), p[1],
           p[2] - bone[static_cast<std::size_t>(k)] * std::sin(angle)};
      j[static_cast<std::size_t>(first + 2 + k)] = p;
    }
  }
  std::array<double, 3> t{0.02, 0.03, 0.0};
  j[2] = t;
  double angle = 0.0;
  for (int k = 0; k < 3; ++k) {
    angle += curl[0] + jitter();
    const double len = std::array<double, 3>{0.04, 0.03, 0.025}[static_cast<std::size_t>(k)];
    t = {t[0] + len * std::cos(angle) * 0.7, t[1] + len * 0.7 - len * std::sin(angle) * 0.3, t[2] - len * std::sin(angle) * 0.7};
    j[static_cast<std::size_t>(3 + k)] = t;
  }
  j[0] = {0.05, 0.0, 0.0};  // palm
  std::string out = std::string("{\"side\": \"right\", \"label\": \"") + label + "\", \"joints\": [";
  for (std::size_t i = 0; i < j.size(); ++i) {
    out += (i ? ", [" : "[") + std::to_string(j[i][0]) + ", " + std::to_string(j[i][1]) + ", " + std::to_string(j[i][2]) + "]";
  }
  return out + "]}";
}

std::string userSamples() {
  std::string doc = "[";
  unsigned seed = 1;
  for (int k = 0; k < 12; ++k) {
    for (const auto& [curl, label] : {std::pair{std::array<double, 5>{0.1, 0.05, 0.05, 0.05, 0.05}, "open"},
                                      std::pair{std::array<double, 5>{0.5, 1.3, 1.3, 1.3, 1.3}, "grab"},
                                      std::pair{std::array<double, 5>{0.5, 0.05, 1.3, 1.3, 0.05}, "rock"}}) {
      doc += (doc.size() > 1 ? ", " : "") + handJson(curl, seed++, label);
    }
  }
  return doc + "]";
}

}  // namespace gesture

TEST(CapiGestures, CalibrationReturnsTemplatesWithTheUsersGestures) {
#ifdef IMUCAP_SLOW_BUILD
  GTEST_SKIP() << "the user's calibration (a training) takes a minute or more in the -O0 sanitizer build; the optimised builds run it";
#endif
  const std::string samples = gesture::userSamples();
  char message[IMUCAP_MESSAGE_SIZE] = "x";
  std::uint32_t length = 0;
  // Asking for the length first.
  ASSERT_EQ(imucap_gesture_calibrate(samples.c_str(), nullptr, nullptr, 0, &length, message),
            IMUCAP_ERROR_INVALID_ARGUMENT);
  ASSERT_GT(length, 1000U);
  EXPECT_NE(std::string(message).find("the templates need"), std::string::npos) << message;
  std::string out(length + 1, '\0');
  ASSERT_EQ(imucap_gesture_calibrate(samples.c_str(), nullptr, out.data(), length + 1, &length, message), IMUCAP_OK)
      << message;
  EXPECT_STREQ(message, "");
  out.resize(length);
  EXPECT_NE(out.find("imucap-gesture-templates"), std::string::npos);
  EXPECT_NE(out.find("\"label\": \"rock\""), std::string::npos);  // the user's own gesture
  EXPECT_NE(out.find("\"label\": \"grab\""), std::string::npos);
  // The result can be calibrated further (it is a templates file like the built-in one).
  std::uint32_t again = 0;
  EXPECT_EQ(imucap_gesture_calibrate(samples.c_str(), out.c_str(), nullptr, 0, &again, nullptr),
            IMUCAP_ERROR_INVALID_ARGUMENT);
  EXPECT_GT(again, 1000U);
}

TEST(CapiGestures, CalibrationErrorsSayWhatIsWrong) {
  char message[IMUCAP_MESSAGE_SIZE];
  char out[16];
  EXPECT_EQ(imucap_gesture_calibrate(nullptr, nullptr, out, sizeof out, nullptr, message), IMUCAP_ERROR_INVALID_ARGUMENT);
  EXPECT_STREQ(message, "samples_json is NULL");
  EXPECT_EQ(imucap_gesture_calibrate("[{", nullptr, out, sizeof out, nullptr, message), IMUCAP_ERROR_INVALID_ARGUMENT);
  EXPECT_NE(std::string(message).find("not valid JSON"), std::string::npos) << message;
  EXPECT_EQ(imucap_gesture_calibrate("[]", "{}", out, sizeof out, nullptr, message), IMUCAP_ERROR_INVALID_ARGUMENT);
  EXPECT_NE(std::string(message).find("templates"), std::string::npos) << message;
  const std::string few = "[" + gesture::handJson({0.5, 1.3, 1.3, 1.3, 1.3}, 3, "grab") + "]";
  EXPECT_EQ(imucap_gesture_calibrate(few.c_str(), nullptr, out, sizeof out, nullptr, message),
            IMUCAP_ERROR_INVALID_ARGUMENT);
  EXPECT_NE(std::string(message).find("at least 5"), std::string::npos) << message;
}
