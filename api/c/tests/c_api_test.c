/* The C ABI from C99: what a C (or FFI) user does. A session on the built-in simulator calibrates (gyroscope, then
 * T-pose, while the simulated performer holds still in the T-pose), then reads moving poses once the performer
 * moves; bad arguments give the documented codes; destroy is safe with work pending.
 * Compiled with -Wpadded -Werror: no struct of imucap.h has implicit padding. */
#define _POSIX_C_SOURCE 200809L

#include "imucap/imucap.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

static int failures = 0;

#define CHECK(cond)                                                            \
  do {                                                                         \
    if (!(cond)) {                                                             \
      fprintf(stderr, "%s:%d: CHECK failed: %s\n", __FILE__, __LINE__, #cond); \
      ++failures;                                                              \
    }                                                                          \
  } while (0)

#define CHECK_CODE(expr, expected)                                                                        \
  do {                                                                                                    \
    int32_t got_ = (expr);                                                                                \
    if (got_ != (expected)) {                                                                             \
      fprintf(stderr, "%s:%d: %s returned %d (%s), expected %d (%s)\n", __FILE__, __LINE__, #expr, got_, \
              imucap_error_string(got_), (int)(expected), imucap_error_string(expected));                 \
      ++failures;                                                                                         \
    }                                                                                                     \
  } while (0)

/* Fails the whole test at once (later steps need this one). */
#define REQUIRE(cond, session)                                                                               \
  do {                                                                                                       \
    if (!(cond)) {                                                                                           \
      fprintf(stderr, "%s:%d: REQUIRE failed: %s (%s)\n", __FILE__, __LINE__, #cond,                         \
              imucap_last_error_message(session));                                                           \
      exit(1);                                                                                               \
    }                                                                                                        \
  } while (0)

static double now_s(void) {
  struct timespec t;
  clock_gettime(CLOCK_MONOTONIC, &t);
  return (double)t.tv_sec + (double)t.tv_nsec * 1e-9;
}

static void sleep_ms(long ms) {
  struct timespec t;
  t.tv_sec = ms / 1000;
  t.tv_nsec = (ms % 1000) * 1000000L;
  nanosleep(&t, NULL);
}

static double quat_norm(const imucap_quat* q) {
  return sqrt((double)q->w * q->w + (double)q->x * q->x + (double)q->y * q->y + (double)q->z * q->z);
}

/* Angle between two rotations, degrees. */
static double angle_deg(const imucap_quat* a, const imucap_quat* b) {
  double dot = fabs((double)a->w * b->w + (double)a->x * b->x + (double)a->y * b->y + (double)a->z * b->z);
  if (dot > 1.0) dot = 1.0;
  return 2.0 * acos(dot) * 180.0 / 3.14159265358979323846;
}

static void drain_log(imucap_session* session) {
  imucap_log_message line;
  memset(&line, 0, sizeof(line));
  line.struct_size = (uint32_t)sizeof(line);
  while (imucap_session_next_log(session, &line) == 1) {
    if (line.level >= IMUCAP_LOG_WARN) fprintf(stderr, "  log %s: %s\n", line.component, line.text);
  }
}

/* Polls until pred(frame) holds or timeout_s passes; returns 1 when it held. */
typedef int (*frame_predicate)(const imucap_frame* frame, const void* arg);

static int poll_until(imucap_session* session, imucap_frame* frame, frame_predicate pred, const void* arg,
                      double timeout_s) {
  const double end = now_s() + timeout_s;
  while (now_s() < end) {
    const int32_t r = imucap_session_poll(session, frame);
    if (r < 0) {
      fprintf(stderr, "poll failed: %s (%s)\n", imucap_error_string(r), imucap_last_error_message(session));
      return 0;
    }
    if (r == 1 && pred(frame, arg)) return 1;
    drain_log(session);
    sleep_ms(10);
  }
  return 0;
}

static int solved(const imucap_frame* frame, const void* arg) {
  (void)arg;
  return frame->frame_index > 0;
}

static int calibration_finished(const imucap_frame* frame, const void* arg) {
  const int step = *(const int*)arg;
  return frame->calibration.step == step && (frame->calibration.phase == IMUCAP_CALIBRATION_DONE ||
                                             frame->calibration.phase == IMUCAP_CALIBRATION_FAILED);
}

static int after_time(const imucap_frame* frame, const void* arg) {
  return frame->time_us >= *(const int64_t*)arg;
}

static void test_globals(void) {
  CHECK(imucap_version() == (uint32_t)IMUCAP_VERSION);
  CHECK(strlen(imucap_version_string()) >= 5);
  CHECK(imucap_struct_size(IMUCAP_STRUCT_FRAME) == sizeof(imucap_frame));
  CHECK(imucap_struct_size(IMUCAP_STRUCT_SEGMENT) == sizeof(imucap_segment));
  CHECK(imucap_struct_size(IMUCAP_STRUCT_HAND) == sizeof(imucap_hand));
  CHECK(imucap_struct_size(IMUCAP_STRUCT_OBJECT) == sizeof(imucap_object));
  CHECK(imucap_struct_size(IMUCAP_STRUCT_HARDWARE) == sizeof(imucap_hardware));
  CHECK(imucap_struct_size(IMUCAP_STRUCT_CALIBRATION) == sizeof(imucap_calibration));
  CHECK(imucap_struct_size(IMUCAP_STRUCT_RECORDING) == sizeof(imucap_recording));
  CHECK(imucap_struct_size(IMUCAP_STRUCT_SESSION_CONFIG) == sizeof(imucap_session_config));
  CHECK(imucap_struct_size(IMUCAP_STRUCT_SIMULATOR_CONFIG) == sizeof(imucap_simulator_config));
  CHECK(imucap_struct_size(IMUCAP_STRUCT_STATS) == sizeof(imucap_stats));
  CHECK(imucap_struct_size(IMUCAP_STRUCT_LOG_MESSAGE) == sizeof(imucap_log_message));
  CHECK(imucap_struct_size(IMUCAP_STRUCT_COUNT) == 0);

  CHECK(imucap_node_count() == IMUCAP_NODE_COUNT);
  CHECK(strcmp(imucap_node_name(IMUCAP_NODE_PELVIS), "pelvis") == 0);
  CHECK(strcmp(imucap_node_name(IMUCAP_NODE_RIGHT_HAND), "right_hand") == 0);
  CHECK(imucap_node_name(IMUCAP_NODE_COUNT) == NULL);
  CHECK(imucap_node_name(-1) == NULL);
  CHECK(imucap_node_parent(IMUCAP_NODE_PELVIS) == -1);
  CHECK(imucap_node_parent(IMUCAP_NODE_LEFT_FOREARM) == IMUCAP_NODE_LEFT_UPPER_ARM);
  CHECK(imucap_node_parent(IMUCAP_NODE_LEFT_HAND + 1) == IMUCAP_NODE_LEFT_HAND);
  CHECK_CODE(imucap_node_parent(47), IMUCAP_ERROR_INVALID_ARGUMENT);
  CHECK(imucap_node_find("left_index_distal") == IMUCAP_NODE_LEFT_HAND + 6);
  CHECK_CODE(imucap_node_find("tail"), IMUCAP_ERROR_NOT_FOUND);
  CHECK_CODE(imucap_node_find(NULL), IMUCAP_ERROR_INVALID_ARGUMENT);
  {
    int i;
    for (i = 1; i < IMUCAP_NODE_COUNT; ++i) CHECK(imucap_node_parent(i) >= 0 && imucap_node_parent(i) < i);
    for (i = -14; i <= 0; ++i) CHECK(strcmp(imucap_error_string(i), "unknown error") != 0);
    CHECK(strcmp(imucap_error_string(-99), "unknown error") == 0);
  }
}

static void test_bad_arguments(void) {
  imucap_session* session = (imucap_session*)&failures; /* must be overwritten with NULL on failure */
  imucap_session_config config;
  imucap_frame frame;

  CHECK_CODE(imucap_session_create(NULL, NULL), IMUCAP_ERROR_INVALID_ARGUMENT);
  imucap_session_config_init(&config);
  config.struct_size = (uint32_t)sizeof(config) - 4u;
  CHECK_CODE(imucap_session_create(&config, &session), IMUCAP_ERROR_ABI_MISMATCH);
  CHECK(session == NULL);
  imucap_session_config_init(&config);
  config.sample_rate_hz = 123;
  CHECK_CODE(imucap_session_create(&config, &session), IMUCAP_ERROR_INVALID_ARGUMENT);
  CHECK(session == NULL);

  imucap_session_destroy(NULL);
  CHECK_CODE(imucap_session_poll(NULL, &frame), IMUCAP_ERROR_INVALID_ARGUMENT);
  CHECK_CODE(imucap_session_calibrate(NULL, IMUCAP_CALIBRATION_GYRO), IMUCAP_ERROR_INVALID_ARGUMENT);
  CHECK(strcmp(imucap_last_error_message(NULL), "") == 0);

  REQUIRE(imucap_session_create(NULL, &session) == IMUCAP_OK && session != NULL, NULL);
  CHECK(strcmp(imucap_last_error_message(session), "") == 0);
  CHECK_CODE(imucap_session_poll(session, NULL), IMUCAP_ERROR_INVALID_ARGUMENT);
  CHECK(strstr(imucap_last_error_message(session), "out") != NULL);

  imucap_frame_init(&frame);
  frame.struct_size = 16;
  CHECK_CODE(imucap_session_poll(session, &frame), IMUCAP_ERROR_ABI_MISMATCH);
  CHECK(strstr(imucap_last_error_message(session), "imucap_frame") != NULL);

  /* Not connected: poll says "nothing new" and the phase says why; commands need a connection. */
  imucap_frame_init(&frame);
  CHECK_CODE(imucap_session_poll(session, &frame), 0);
  CHECK(frame.hardware.phase == IMUCAP_LINK_STOPPED);
  CHECK(frame.frame_index == 0);
  CHECK(frame.segments[0].q_world_segment.w == 1.0f);
  CHECK_CODE(imucap_session_calibrate(session, IMUCAP_CALIBRATION_GYRO), IMUCAP_ERROR_STATE);
  CHECK_CODE(imucap_session_calibrate(session, 9), IMUCAP_ERROR_INVALID_ARGUMENT);
  CHECK_CODE(imucap_session_start_recording(session, "/tmp/never.rec"), IMUCAP_ERROR_STATE);
  CHECK_CODE(imucap_session_stop_recording(session), IMUCAP_ERROR_STATE);
  {
    const float wrist[3] = {0.0f, 0.4f, 1.1f};
    const float nan_wrist[3] = {0.0f, NAN, 1.1f};
    const float zero[4] = {0.0f, 0.0f, 0.0f, 0.0f};
    CHECK_CODE(imucap_session_set_hand_pose(NULL, IMUCAP_HAND_LEFT, wrist, NULL), IMUCAP_ERROR_INVALID_ARGUMENT);
    CHECK_CODE(imucap_session_set_hand_pose(session, IMUCAP_HAND_LEFT, wrist, NULL), IMUCAP_ERROR_STATE);
    CHECK_CODE(imucap_session_clear_hand_pose(session, IMUCAP_HAND_RIGHT), IMUCAP_ERROR_STATE);
    CHECK_CODE(imucap_session_set_hand_pose(session, 2, wrist, NULL), IMUCAP_ERROR_INVALID_ARGUMENT);
    CHECK(strstr(imucap_last_error_message(session), "IMUCAP_HAND_LEFT") != NULL);
    CHECK_CODE(imucap_session_clear_hand_pose(session, -1), IMUCAP_ERROR_INVALID_ARGUMENT);
    CHECK_CODE(imucap_session_set_hand_pose(session, IMUCAP_HAND_LEFT, NULL, NULL), IMUCAP_ERROR_INVALID_ARGUMENT);
    CHECK_CODE(imucap_session_set_hand_pose(session, IMUCAP_HAND_LEFT, nan_wrist, NULL),
               IMUCAP_ERROR_INVALID_ARGUMENT);
    CHECK(strstr(imucap_last_error_message(session), "position_m[1]") != NULL);
    CHECK_CODE(imucap_session_set_hand_pose(session, IMUCAP_HAND_LEFT, wrist, zero), IMUCAP_ERROR_INVALID_ARGUMENT);
  }
  CHECK_CODE(imucap_session_connect(session, NULL), IMUCAP_ERROR_INVALID_ARGUMENT);
  CHECK_CODE(imucap_session_connect(session, "not-a-device"), IMUCAP_ERROR_INVALID_ARGUMENT);
  CHECK_CODE(imucap_session_load_scene(session, "{ not json"), IMUCAP_ERROR_INVALID_ARGUMENT);
  CHECK(strlen(imucap_last_error_message(session)) > 0);
  CHECK_CODE(imucap_session_load_scene_file(session, "/nonexistent/scene.json"), IMUCAP_ERROR_NOT_FOUND);
  CHECK_CODE(imucap_session_disconnect(session), IMUCAP_OK);
  {
    imucap_simulator_config sim;
    imucap_simulator_config_init(&sim);
    strcpy(sim.motion, "builtin:moonwalk");
    CHECK_CODE(imucap_session_connect_simulator(session, &sim), IMUCAP_ERROR_NOT_FOUND);
    CHECK(strstr(imucap_last_error_message(session), "moonwalk") != NULL);
    imucap_simulator_config_init(&sim);
    sim.sample_rate_hz = 300;
    CHECK_CODE(imucap_session_connect_simulator(session, &sim), IMUCAP_ERROR_INVALID_ARGUMENT);
    imucap_simulator_config_init(&sim);
    sim.configuration = 6;
    CHECK_CODE(imucap_session_connect_simulator(session, &sim), IMUCAP_ERROR_INVALID_ARGUMENT);
    CHECK(strstr(imucap_last_error_message(session), "configuration") != NULL);
    imucap_simulator_config_init(&sim);
    sim.struct_size = 8;
    CHECK_CODE(imucap_session_connect_simulator(session, &sim), IMUCAP_ERROR_ABI_MISMATCH);
  }
  imucap_session_destroy(session);
}

static void run_calibration(imucap_session* session, imucap_frame* frame, int step) {
  CHECK_CODE(imucap_session_calibrate(session, step), IMUCAP_OK);
  REQUIRE(poll_until(session, frame, calibration_finished, &step, 30.0), session);
  if (frame->calibration.phase != IMUCAP_CALIBRATION_DONE) {
    fprintf(stderr, "calibration step %d failed: %s\n", step, frame->calibration.message);
    exit(1);
  }
}

static void test_simulator_session(void) {
  const float hold_s = 9.0f;
  imucap_session* session = NULL;
  imucap_session_config config;
  imucap_simulator_config sim;
  imucap_frame frame;
  imucap_quat first[IMUCAP_NODE_COUNT];
  int64_t first_time_us, later_us, moving_from_us;
  int i, moved = 0;
  double largest = 0.0;

  imucap_session_config_init(&config);
  config.log_level = IMUCAP_LOG_INFO;
  REQUIRE(imucap_session_create(&config, &session) == IMUCAP_OK, NULL);
  imucap_simulator_config_init(&sim);
  sim.hold_tpose_s = hold_s;
  sim.seed = 7;
  REQUIRE(imucap_session_connect_simulator(session, &sim) == IMUCAP_OK, session);
  CHECK_CODE(imucap_session_connect_simulator(session, &sim), IMUCAP_ERROR_STATE);

  imucap_frame_init(&frame);
  REQUIRE(poll_until(session, &frame, solved, NULL, 20.0), session);
  CHECK(frame.hardware.phase == IMUCAP_LINK_STREAMING);
  CHECK(frame.hardware.sample_rate_hz == 200);
  CHECK(strcmp(frame.hardware.device_name, "imucap-builtin-sim") == 0);
  CHECK(frame.hardware.nodes_ok == IMUCAP_NODE_COUNT);

  /* The performer holds still in the T-pose: the gyroscope step, then the T-pose step. */
  run_calibration(session, &frame, IMUCAP_CALIBRATION_GYRO);
  run_calibration(session, &frame, IMUCAP_CALIBRATION_TPOSE);
  CHECK(frame.calibration.aligned == 1);
  CHECK(frame.time_us < (int64_t)(hold_s * 1e6f));
  fprintf(stderr, "calibrated by %.2f s of session time\n", (double)frame.time_us * 1e-6);

  /* Then the performer moves (idle: swaying, arms swinging, fingers opening and closing). */
  moving_from_us = (int64_t)((hold_s + 1.5f) * 1e6f);
  REQUIRE(poll_until(session, &frame, after_time, &moving_from_us, 30.0), session);
  for (i = 0; i < IMUCAP_NODE_COUNT; ++i) {
    first[i] = frame.segments[i].q_world_segment;
    CHECK(fabs(quat_norm(&first[i]) - 1.0) < 1e-3);
    CHECK((frame.segments[i].flags & IMUCAP_SEGMENT_ALIGNED) != 0);
  }
  first_time_us = frame.time_us;
  /* The head is above the pelvis, the pelvis about hip height above the floor. */
  CHECK(frame.segments[IMUCAP_NODE_HEAD].joint_m.z > frame.root_m.z + 0.3f);
  CHECK(frame.root_m.z > 0.6f && frame.root_m.z < 1.3f);
  later_us = first_time_us + 1000000;
  REQUIRE(poll_until(session, &frame, after_time, &later_us, 30.0), session);
  for (i = 0; i < IMUCAP_NODE_COUNT; ++i) {
    const double a = angle_deg(&first[i], &frame.segments[i].q_world_segment);
    if (a > 2.0) ++moved;
    if (a > largest) largest = a;
  }
  fprintf(stderr, "over %.2f s, %d of 47 segments turned by more than 2 deg (largest %.1f deg)\n",
          (double)(frame.time_us - first_time_us) * 1e-6, moved, largest);
  CHECK(moved >= 20);
  CHECK(largest > 10.0);
  CHECK(frame.latency_us >= 0);

  {
    imucap_stats stats;
    memset(&stats, 0, sizeof(stats));
    stats.struct_size = (uint32_t)sizeof(stats);
    CHECK_CODE(imucap_session_stats(session, &stats), IMUCAP_OK);
    CHECK(stats.frames_solved > 1000);
    CHECK(stats.polls > 0);
    stats.struct_size = 1;
    CHECK_CODE(imucap_session_stats(session, &stats), IMUCAP_ERROR_ABI_MISMATCH);
  }
  drain_log(session);
  CHECK_CODE(imucap_session_disconnect(session), IMUCAP_OK);
  CHECK_CODE(imucap_session_poll(session, &frame), 0);
  CHECK(frame.hardware.phase == IMUCAP_LINK_STOPPED);
  imucap_session_destroy(session);
}

static float distance_m(const imucap_vec3* a, const float b[3]) {
  const float dx = a->x - b[0], dy = a->y - b[1], dz = a->z - b[2];
  return sqrtf(dx * dx + dy * dy + dz * dz);
}

typedef struct hand_wait {
  int node;
  int flag;
  int set;
} hand_wait;

static int hand_flag(const imucap_frame* frame, const void* arg) {
  const hand_wait* w = (const hand_wait*)arg;
  return ((frame->segments[w->node].flags & w->flag) != 0) == (w->set != 0);
}

/* Gloves only: the hands float at their place in front of the body; a tracker pose moves the left wrist and turns
 * the hand (its fingers with it); clearing it brings the hand back. */
static void test_hands_only_tracker_pose(void) {
  imucap_session* session = NULL;
  imucap_simulator_config sim;
  imucap_frame frame;
  const float wrist[3] = {-0.25f, 0.6f, 1.3f};
  const float moved[3] = {0.1f, 0.5f, 1.0f};
  const float c = 0.70710678f;
  const float quarter_turn[4] = {c, 0.0f, 0.0f, c}; /* 90 degrees about up: facing north, palm down */
  const imucap_quat expected = {c, 0.0f, 0.0f, c};
  hand_wait wait;
  imucap_vec3 place;
  int i;

  REQUIRE(imucap_session_create(NULL, &session) == IMUCAP_OK, NULL);
  imucap_simulator_config_init(&sim);
  sim.configuration = IMUCAP_CONFIGURATION_HANDS;
  REQUIRE(imucap_session_connect_simulator(session, &sim) == IMUCAP_OK, session);
  imucap_frame_init(&frame);
  REQUIRE(poll_until(session, &frame, solved, NULL, 20.0), session);
  CHECK(frame.hardware.nodes_ok == 32);
  CHECK((frame.segments[IMUCAP_NODE_LEFT_HAND].flags & IMUCAP_SEGMENT_DRIVEN) != 0);
  CHECK((frame.segments[IMUCAP_NODE_LEFT_FOREARM].flags & IMUCAP_SEGMENT_DRIVEN) == 0);
  CHECK((frame.segments[IMUCAP_NODE_LEFT_HAND].flags & IMUCAP_SEGMENT_PLACED) != 0);
  CHECK((frame.segments[IMUCAP_NODE_LEFT_HAND].flags & IMUCAP_SEGMENT_TRACKED) == 0);
  /* The default place: in front of the pelvis (north of it) at about elbow height, the left hand to the west. */
  place = frame.segments[IMUCAP_NODE_LEFT_HAND].joint_m;
  CHECK(place.y > frame.root_m.y + 0.3f);
  CHECK(place.x < frame.segments[IMUCAP_NODE_RIGHT_HAND].joint_m.x - 0.3f);
  CHECK(place.z > frame.root_m.z + 0.1f);

  CHECK_CODE(imucap_session_set_hand_pose(session, IMUCAP_HAND_LEFT, wrist, quarter_turn), IMUCAP_OK);
  wait.node = IMUCAP_NODE_LEFT_HAND;
  wait.flag = IMUCAP_SEGMENT_TRACKED;
  wait.set = 1;
  REQUIRE(poll_until(session, &frame, hand_flag, &wait, 10.0), session);
  CHECK(distance_m(&frame.segments[IMUCAP_NODE_LEFT_HAND].joint_m, wrist) < 1e-5f);
  CHECK(angle_deg(&frame.segments[IMUCAP_NODE_LEFT_HAND].q_world_segment, &expected) < 0.1);
  /* The fingers hang from the tracked wrist. */
  for (i = IMUCAP_NODE_LEFT_HAND + 1; i < IMUCAP_NODE_RIGHT_HAND; ++i) {
    CHECK(distance_m(&frame.segments[i].joint_m, wrist) < 0.25f);
  }
  /* The right hand keeps its place. */
  CHECK((frame.segments[IMUCAP_NODE_RIGHT_HAND].flags & IMUCAP_SEGMENT_TRACKED) == 0);

  /* A position only: the glove turns the hand again. */
  CHECK_CODE(imucap_session_set_hand_pose(session, IMUCAP_HAND_LEFT, moved, NULL), IMUCAP_OK);
  {
    const double end = now_s() + 10.0;
    while (now_s() < end) {
      if (imucap_session_poll(session, &frame) == 1 &&
          distance_m(&frame.segments[IMUCAP_NODE_LEFT_HAND].joint_m, moved) < 1e-5f) {
        break;
      }
      sleep_ms(5);
    }
  }
  CHECK(distance_m(&frame.segments[IMUCAP_NODE_LEFT_HAND].joint_m, moved) < 1e-5f);
  CHECK((frame.segments[IMUCAP_NODE_LEFT_HAND].flags & IMUCAP_SEGMENT_TRACKED) != 0);

  CHECK_CODE(imucap_session_clear_hand_pose(session, IMUCAP_HAND_LEFT), IMUCAP_OK);
  wait.set = 0;
  REQUIRE(poll_until(session, &frame, hand_flag, &wait, 10.0), session);
  CHECK((frame.segments[IMUCAP_NODE_LEFT_HAND].flags & IMUCAP_SEGMENT_PLACED) != 0);
  {
    const float at[3] = {place.x, place.y, place.z};
    CHECK(distance_m(&frame.segments[IMUCAP_NODE_LEFT_HAND].joint_m, at) < 0.01f);
  }
  drain_log(session);
  imucap_session_destroy(session);
}

/* Destroy while a calibration step and a recording are running, right after connecting. */
static void test_destroy_with_pending_work(void) {
  imucap_session* session = NULL;
  imucap_simulator_config sim;
  char path[128];
  FILE* file;
  snprintf(path, sizeof(path), "/tmp/imucap_c_test_%ld.rec", (long)getpid());
  remove(path);

  REQUIRE(imucap_session_create(NULL, &session) == IMUCAP_OK, NULL);
  imucap_simulator_config_init(&sim);
  sim.sample_rate_hz = 1000;
  REQUIRE(imucap_session_connect_simulator(session, &sim) == IMUCAP_OK, session);
  CHECK_CODE(imucap_session_calibrate(session, IMUCAP_CALIBRATION_MAG), IMUCAP_OK);
  CHECK_CODE(imucap_session_calibrate(session, IMUCAP_CALIBRATION_GYRO), IMUCAP_ERROR_BUSY);
  CHECK(strstr(imucap_last_error_message(session), "running") != NULL);
  CHECK_CODE(imucap_session_start_recording(session, path), IMUCAP_OK);
  CHECK_CODE(imucap_session_start_recording(session, path), IMUCAP_ERROR_STATE);
  sleep_ms(200);
  imucap_session_destroy(session);

  file = fopen(path, "rb");
  CHECK(file != NULL);
  if (file != NULL) {
    long size;
    fseek(file, 0, SEEK_END);
    size = ftell(file);
    fclose(file);
    CHECK(size > 0);
  }
  remove(path);
}

int main(void) {
  test_globals();
  test_bad_arguments();
  test_simulator_session();
  test_hands_only_tracker_pose();
  test_destroy_with_pending_work();
  if (failures != 0) {
    fprintf(stderr, "%d check(s) failed\n", failures);
    return 1;
  }
  fprintf(stderr, "all checks passed\n");
  return 0;
}
