// The C ABI on the built-in simulator: scenes, recording, log lines, reconnecting, polling while another thread
// connects. Through libimucap.so only.

#include "imucap/imucap.h"

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <string>
#include <thread>
#include <unistd.h>
#include <vector>
#include <cmath>

namespace {

using namespace std::chrono_literals;

struct Session {
  imucap_session* s = nullptr;
  explicit Session(const imucap_session_config* config = nullptr) {
    EXPECT_EQ(imucap_session_create(config, &s), IMUCAP_OK);
  }
  ~Session() { imucap_session_destroy(s); }
  Session(const Session&) = delete;
  Session& operator=(const Session&) = delete;
  std::string error() const { return imucap_last_error_message(s); }
};

/// Polls until `done(frame)`, or fails the test after `timeout` (generous: the machine may be loaded).
bool pollUntil(imucap_session* s, imucap_frame& frame, const std::function<bool(const imucap_frame&)>& done,
               std::chrono::seconds timeout = 30s) {
  const auto end = std::chrono::steady_clock::now() + timeout;
  while (std::chrono::steady_clock::now() < end) {
    const int32_t r = imucap_session_poll(s, &frame);
    EXPECT_GE(r, 0) << imucap_error_string(r);
    if (r < 0) return false;
    if (r == 1 && done(frame)) return true;
    std::this_thread::sleep_for(5ms);
  }
  ADD_FAILURE() << "the condition did not hold within " << timeout.count() << " s";
  return false;
}

imucap_frame newFrame() {
  imucap_frame f;
  imucap_frame_init(&f);
  return f;
}

std::filesystem::path tempPath(const std::string& name) {
  return std::filesystem::temp_directory_path() / ("imucap_capi_" + std::to_string(::getpid()) + "_" + name);
}

constexpr const char* kScene = R"({"gravity": false, "objects": [
  {"id": "ball", "shape": {"type": "sphere", "radius_m": 0.05}, "position_m": [0.5, 0.5, 1.0], "tags": ["grabbable"]}]})";
constexpr const char* kTwoObjects = R"({"gravity": false, "objects": [
  {"id": "crate", "shape": {"type": "box", "half_extents_m": [0.1, 0.1, 0.1]}, "position_m": [2, 0, 0.1]},
  {"id": "bar", "shape": {"type": "capsule", "radius_m": 0.02, "half_length_m": 0.1}, "position_m": [0, 2, 1]}]})";

TEST(CapiSession, SceneObjectsAppearInTheFrames) {
  Session session;
  ASSERT_EQ(imucap_session_load_scene(session.s, kScene), IMUCAP_OK) << session.error();
  ASSERT_EQ(imucap_session_connect_simulator(session.s, nullptr), IMUCAP_OK) << session.error();
  imucap_frame frame = newFrame();
  ASSERT_TRUE(pollUntil(session.s, frame, [](const imucap_frame& f) { return f.frame_index > 0; }));
  ASSERT_EQ(frame.object_count, 1);
  EXPECT_STREQ(frame.objects[0].id, "ball");
  EXPECT_NEAR(static_cast<double>(frame.objects[0].position_m.x), 0.5, 1e-5);
  EXPECT_NEAR(static_cast<double>(frame.objects[0].position_m.z), 1.0, 1e-5);
  EXPECT_TRUE(frame.objects[0].flags & IMUCAP_OBJECT_GRABBABLE);
  EXPECT_GT(frame.objects[0].bounding_radius_m, 0.04f);

  ASSERT_EQ(imucap_session_load_scene(session.s, kTwoObjects), IMUCAP_OK) << session.error();
  ASSERT_TRUE(pollUntil(session.s, frame, [](const imucap_frame& f) { return f.object_count == 2; }));
  EXPECT_STREQ(frame.objects[0].id, "crate");
  EXPECT_STREQ(frame.objects[1].id, "bar");
  EXPECT_FALSE(frame.objects[0].flags & IMUCAP_OBJECT_GRABBABLE);

  EXPECT_EQ(imucap_session_load_scene(session.s, R"({"objects": [{"shape": {"type": "cone"}, "position_m": [0,0,0]}]})"),
            IMUCAP_ERROR_INVALID_ARGUMENT);
  EXPECT_NE(session.error().find("cone"), std::string::npos) << session.error();
}

TEST(CapiSession, RecordsFramesIntoANewFile) {
  const std::filesystem::path path = tempPath("rec.imucap");
  std::filesystem::remove(path);
  {
    Session session;
    ASSERT_EQ(imucap_session_connect_simulator(session.s, nullptr), IMUCAP_OK) << session.error();
    ASSERT_EQ(imucap_session_start_recording(session.s, path.c_str()), IMUCAP_OK) << session.error();
    imucap_frame frame = newFrame();
    ASSERT_TRUE(pollUntil(session.s, frame,
                          [](const imucap_frame& f) { return f.recording.active == 1 && f.recording.frames >= 100; }));
    EXPECT_STREQ(frame.recording.path, path.c_str());
    EXPECT_STREQ(frame.recording.error, "");
    EXPECT_EQ(imucap_session_stop_recording(session.s), IMUCAP_OK) << session.error();
    EXPECT_EQ(imucap_session_stop_recording(session.s), IMUCAP_ERROR_STATE);
    ASSERT_TRUE(pollUntil(session.s, frame, [](const imucap_frame& f) { return f.recording.active == 0; }));
    // The file is there now: a second recording into it is refused, nothing is overwritten.
    const auto size = std::filesystem::file_size(path);
    EXPECT_GT(size, 100U * 47U * 18U);
    EXPECT_LT(imucap_session_start_recording(session.s, path.c_str()), 0);
    EXPECT_FALSE(session.error().empty());
    EXPECT_EQ(std::filesystem::file_size(path), size);
  }
  std::filesystem::remove(path);
}

/// Every frame of a replay of `path`, and the code it ended with.
std::vector<imucap_frame> replayAll(const std::filesystem::path& path, int32_t& end) {
  std::vector<imucap_frame> frames;
  imucap_replay* replay = nullptr;
  char message[IMUCAP_MESSAGE_SIZE] = "x";
  end = imucap_replay_open(path.c_str(), &replay, message);
  EXPECT_EQ(end, IMUCAP_OK) << message;
  if (end != IMUCAP_OK) return frames;
  EXPECT_STREQ(message, "");
  imucap_frame frame = newFrame();
  while ((end = imucap_replay_next(replay, &frame)) == 1) frames.push_back(frame);
  EXPECT_EQ(imucap_replay_next(replay, &frame), end);  // the end stays the end
  imucap_replay_close(replay);
  return frames;
}

TEST(CapiReplay, ARecordingIsReSolvedFrameByFrameTheSameEveryTime) {
  const std::filesystem::path path = tempPath("replay.imucap");
  std::filesystem::remove(path);
  uint64_t recorded = 0;
  {
    Session session;
    imucap_simulator_config sim;
    imucap_simulator_config_init(&sim);
    std::strcpy(sim.motion, "builtin:idle");
    ASSERT_EQ(imucap_session_connect_simulator(session.s, &sim), IMUCAP_OK) << session.error();
    ASSERT_EQ(imucap_session_start_recording(session.s, path.c_str()), IMUCAP_OK) << session.error();
    imucap_frame frame = newFrame();
    ASSERT_TRUE(pollUntil(session.s, frame, [](const imucap_frame& f) { return f.recording.frames >= 300; }));
    ASSERT_EQ(imucap_session_stop_recording(session.s), IMUCAP_OK) << session.error();
    ASSERT_TRUE(pollUntil(session.s, frame, [](const imucap_frame& f) { return f.recording.active == 0; }));
    recorded = frame.recording.frames;
  }
  int32_t end = 0;
  const std::vector<imucap_frame> first = replayAll(path, end);
  EXPECT_EQ(end, 0);
  ASSERT_GE(first.size(), 300U);
  EXPECT_GE(first.size(), recorded);  // the last snapshot may precede the last frames written
  for (std::size_t i = 0; i < first.size(); ++i) {
    EXPECT_EQ(first[i].hardware.phase, IMUCAP_LINK_REPLAY);
    EXPECT_EQ(first[i].age_us, 0);
    EXPECT_EQ(first[i].frame_index, i + 1);
    if (i > 0) {
      EXPECT_GT(first[i].time_us, first[i - 1].time_us);
    }
    const imucap_quat q = first[i].segments[2].q_world_segment;
    EXPECT_NEAR(q.w * q.w + q.x * q.x + q.y * q.y + q.z * q.z, 1.0, 1e-4);
  }
  // The head moves in the idle motion: the frames are the solved poses, not one held pose.
  const imucap_quat a = first.front().segments[2].q_world_segment;
  const imucap_quat b = first.back().segments[2].q_world_segment;
  EXPECT_LT(std::abs(a.w * b.w + a.x * b.x + a.y * b.y + a.z * b.z), 0.99999);

  const std::vector<imucap_frame> second = replayAll(path, end);
  ASSERT_EQ(second.size(), first.size());
  for (std::size_t i = 0; i < first.size(); ++i) {
    EXPECT_EQ(std::memcmp(first[i].segments, second[i].segments, sizeof(first[i].segments)), 0) << "frame " << i;
    EXPECT_EQ(first[i].time_us, second[i].time_us);
  }

  // Closed before its end: the worker stops (the test would hang otherwise).
  imucap_replay* replay = nullptr;
  ASSERT_EQ(imucap_replay_open(path.c_str(), &replay, nullptr), IMUCAP_OK);
  imucap_frame frame = newFrame();
  EXPECT_EQ(imucap_replay_next(replay, &frame), 1);
  frame.struct_size = 12;
  EXPECT_EQ(imucap_replay_next(replay, &frame), IMUCAP_ERROR_ABI_MISMATCH);
  EXPECT_NE(std::string(imucap_replay_error(replay)).find("imucap_frame.struct_size"), std::string::npos);
  EXPECT_EQ(imucap_replay_next(replay, nullptr), IMUCAP_ERROR_INVALID_ARGUMENT);
  imucap_replay_close(replay);
  imucap_replay_close(nullptr);
  std::filesystem::remove(path);
}

TEST(CapiReplay, AMissingOrForeignFileIsRefusedWithTheReason) {
  imucap_replay* replay = reinterpret_cast<imucap_replay*>(&replay);
  char message[IMUCAP_MESSAGE_SIZE];
  const std::filesystem::path missing = tempPath("missing.imucap");
  EXPECT_EQ(imucap_replay_open(missing.c_str(), &replay, message), IMUCAP_ERROR_NOT_FOUND);
  EXPECT_EQ(replay, nullptr);
  EXPECT_NE(std::string(message).find("missing.imucap"), std::string::npos) << message;
  const std::filesystem::path foreign = tempPath("foreign.imucap");
  std::ofstream(foreign) << "this is not a recording, only some text that is long enough to be read\n";
  EXPECT_LT(imucap_replay_open(foreign.c_str(), &replay, message), 0);
  EXPECT_EQ(replay, nullptr);
  EXPECT_STRNE(message, "");
  std::filesystem::remove(foreign);
  EXPECT_EQ(imucap_replay_open(nullptr, &replay, message), IMUCAP_ERROR_INVALID_ARGUMENT);
  EXPECT_EQ(imucap_replay_open(missing.c_str(), nullptr, nullptr), IMUCAP_ERROR_INVALID_ARGUMENT);
  EXPECT_EQ(imucap_replay_next(nullptr, nullptr), IMUCAP_ERROR_INVALID_ARGUMENT);
  EXPECT_STREQ(imucap_replay_error(nullptr), "");
}

TEST(CapiSession, LogLinesAreQueuedForTheCaller) {
  Session session;
  ASSERT_EQ(imucap_session_connect_simulator(session.s, nullptr), IMUCAP_OK) << session.error();
  imucap_log_message line;
  std::memset(&line, 0, sizeof(line));
  line.struct_size = sizeof(line) + 1;
  EXPECT_EQ(imucap_session_next_log(session.s, &line), IMUCAP_ERROR_ABI_MISMATCH);
  line.struct_size = sizeof(line);
  int lines = 0;
  while (imucap_session_next_log(session.s, &line) == 1) {
    ++lines;
    EXPECT_GE(line.level, IMUCAP_LOG_INFO);
    EXPECT_LT(std::strlen(line.component), sizeof(line.component));
  }
  EXPECT_GT(lines, 0);
  EXPECT_EQ(imucap_session_next_log(session.s, &line), 0);
}

TEST(CapiSession, DisconnectsAndConnectsAgain) {
  Session session;
  imucap_simulator_config sim;
  imucap_simulator_config_init(&sim);
  std::strcpy(sim.motion, "builtin:spin");
  sim.sample_rate_hz = 100;
  ASSERT_EQ(imucap_session_connect_simulator(session.s, &sim), IMUCAP_OK) << session.error();
  imucap_frame frame = newFrame();
  ASSERT_TRUE(pollUntil(session.s, frame, [](const imucap_frame& f) { return f.frame_index >= 50; }));
  EXPECT_EQ(frame.hardware.sample_rate_hz, 100);
  EXPECT_EQ(imucap_session_disconnect(session.s), IMUCAP_OK);
  EXPECT_EQ(imucap_session_disconnect(session.s), IMUCAP_OK);
  imucap_stats stats;
  std::memset(&stats, 0, sizeof(stats));
  stats.struct_size = sizeof(stats);
  ASSERT_EQ(imucap_session_stats(session.s, &stats), IMUCAP_OK);
  EXPECT_GE(stats.frames_solved, 50U);  // kept after the disconnect

  sim.sample_rate_hz = 400;
  ASSERT_EQ(imucap_session_connect_simulator(session.s, &sim), IMUCAP_OK) << session.error();
  ASSERT_TRUE(pollUntil(session.s, frame, [](const imucap_frame& f) { return f.frame_index > 0; }));
  EXPECT_EQ(frame.hardware.sample_rate_hz, 400);
  EXPECT_LT(frame.frame_index, 50U * 400U);  // counted from the new connection
}

TEST(CapiSession, PollNeverWaitsForAConnectOnAnotherThread) {
  Session session;
  std::atomic<int32_t> connected{1};
  std::thread connector([&] { connected = imucap_session_connect_simulator(session.s, nullptr); });
  imucap_frame frame = newFrame();
  int polls = 0;
  int errors = 0;
  while (connected.load() == 1) {
    if (imucap_session_poll(session.s, &frame) < 0) ++errors;
    ++polls;
    std::this_thread::sleep_for(1ms);
  }
  connector.join();
  EXPECT_EQ(connected.load(), IMUCAP_OK) << session.error();
  EXPECT_GT(polls, 0);
  EXPECT_EQ(errors, 0);
  ASSERT_TRUE(pollUntil(session.s, frame, [](const imucap_frame& f) { return f.frame_index > 0; }));
}

TEST(CapiSession, ConnectingToAnAbsentSuitFailsInTime) {
  imucap_session_config config;
  imucap_session_config_init(&config);
  std::strcpy(config.bind_address, "127.0.0.1");
  config.discovery_port = 0;  // an ephemeral port nobody announces to
  config.find_timeout_ms = 300;
  Session session(&config);
  const int32_t code = imucap_session_connect(session.s, "0x12345678");
  EXPECT_TRUE(code == IMUCAP_ERROR_TIMEOUT || code == IMUCAP_ERROR_NOT_FOUND) << imucap_error_string(code);
  EXPECT_FALSE(session.error().empty());
  imucap_frame frame = newFrame();
  EXPECT_EQ(imucap_session_poll(session.s, &frame), 0);
  EXPECT_EQ(frame.hardware.phase, IMUCAP_LINK_STOPPED);
}

}  // namespace
