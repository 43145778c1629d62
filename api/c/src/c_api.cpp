// The C ABI entry points: argument checks, a catch-all around every call, and the mapping of results to
// IMUCAP_* codes. The work is in SessionHandle (session_handle.cpp).

#include "imucap/imucap.h"

#include "frame_convert.hpp"
#include "outcome.hpp"
#include "replay_handle.hpp"
#include "session_handle.hpp"

#include "imucap/body/topology.hpp"
#include "imucap/interact/real_hands.hpp"
#include "imucap/runtime/replay.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <exception>
#include <fstream>
#include <memory>
#include <new>
#include <optional>
#include <sstream>
#include <string>

using imucap::capi::failure;
using imucap::capi::Outcome;
using imucap::capi::success;

namespace imucap::capi {

std::int32_t toCode(ErrorCode code) noexcept {
  switch (code) {
    case ErrorCode::InvalidArgument: return IMUCAP_ERROR_INVALID_ARGUMENT;
    case ErrorCode::NotFound: return IMUCAP_ERROR_NOT_FOUND;
    case ErrorCode::Timeout: return IMUCAP_ERROR_TIMEOUT;
    case ErrorCode::Io: return IMUCAP_ERROR_IO;
    case ErrorCode::Protocol: return IMUCAP_ERROR_PROTOCOL;
    case ErrorCode::Corrupt: return IMUCAP_ERROR_CORRUPT;
    case ErrorCode::Unsupported: return IMUCAP_ERROR_UNSUPPORTED;
    case ErrorCode::Busy: return IMUCAP_ERROR_BUSY;
    case ErrorCode::Ambiguous: return IMUCAP_ERROR_AMBIGUOUS;
    case ErrorCode::Cancelled: return IMUCAP_ERROR_CANCELLED;
    case ErrorCode::Internal: return IMUCAP_ERROR_INTERNAL;
  }
  return IMUCAP_ERROR_INTERNAL;
}

namespace {

/// Runs `work` (returning an Outcome), turns any exception into a code, and keeps the failure's text as the
/// calling thread's last error on the session.
template <typename Work>
std::int32_t guarded(imucap_session* session, Work&& work) noexcept {
  Outcome outcome;
  try {
    outcome = work();
  } catch (const std::bad_alloc&) {
    outcome = failure(IMUCAP_ERROR_NO_MEMORY, "out of memory");
  } catch (const std::exception& e) {
    outcome = failure(IMUCAP_ERROR_INTERNAL, std::string("unexpected exception: ") + e.what());
  } catch (...) {
    outcome = failure(IMUCAP_ERROR_INTERNAL, "unexpected exception");
  }
  if (!outcome.ok() && session != nullptr) {
    try {
      session->setError(std::move(outcome.message));
    } catch (...) {
      // Out of memory while keeping the text: the code still tells what happened.
    }
  }
  return outcome.code;
}

Outcome nullArgument(const char* what) {
  return failure(IMUCAP_ERROR_INVALID_ARGUMENT, std::string(what) + " is NULL");
}

Outcome checkSize(std::uint32_t given, std::size_t expected, const char* type) {
  if (given == expected) return success();
  return failure(IMUCAP_ERROR_ABI_MISMATCH, std::string(type) + ".struct_size is " + std::to_string(given) +
                                                ", this library's " + type + " has " + std::to_string(expected) +
                                                " bytes (set it to sizeof, or rebuild against this imucap.h)");
}

bool validNode(std::int32_t node) { return node >= 0 && node < IMUCAP_NODE_COUNT; }

Outcome checkHand(std::int32_t hand) {
  if (hand == IMUCAP_HAND_LEFT || hand == IMUCAP_HAND_RIGHT) return success();
  return failure(IMUCAP_ERROR_INVALID_ARGUMENT,
                 "hand must be IMUCAP_HAND_LEFT (0) or IMUCAP_HAND_RIGHT (1), not " + std::to_string(hand));
}

body::Side sideOf(std::int32_t hand) { return hand == IMUCAP_HAND_LEFT ? body::Side::Left : body::Side::Right; }

Outcome readFile(const char* path, std::string& out) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return failure(IMUCAP_ERROR_NOT_FOUND, std::string("cannot open '") + path + "'");
  std::ostringstream text;
  text << in.rdbuf();
  if (in.bad()) return failure(IMUCAP_ERROR_IO, std::string("cannot read '") + path + "'");
  out = text.str();
  return success();
}

}  // namespace
}  // namespace imucap::capi

using imucap::capi::checkSize;
using imucap::capi::guarded;
using imucap::capi::nullArgument;

extern "C" {

uint32_t imucap_version(void) { return IMUCAP_VERSION; }

const char* imucap_version_string(void) {
#define IMUCAP_STRINGIFY2(x) #x
#define IMUCAP_STRINGIFY(x) IMUCAP_STRINGIFY2(x)
  return IMUCAP_STRINGIFY(IMUCAP_VERSION_MAJOR) "." IMUCAP_STRINGIFY(IMUCAP_VERSION_MINOR) "." IMUCAP_STRINGIFY(
      IMUCAP_VERSION_PATCH);
#undef IMUCAP_STRINGIFY
#undef IMUCAP_STRINGIFY2
}

const char* imucap_error_string(int32_t code) {
  switch (code) {
    case IMUCAP_OK: return "ok";
    case IMUCAP_ERROR_INVALID_ARGUMENT: return "invalid argument";
    case IMUCAP_ERROR_NOT_FOUND: return "not found";
    case IMUCAP_ERROR_TIMEOUT: return "timeout";
    case IMUCAP_ERROR_IO: return "input/output error";
    case IMUCAP_ERROR_PROTOCOL: return "protocol error";
    case IMUCAP_ERROR_CORRUPT: return "corrupt data";
    case IMUCAP_ERROR_UNSUPPORTED: return "unsupported";
    case IMUCAP_ERROR_BUSY: return "busy";
    case IMUCAP_ERROR_AMBIGUOUS: return "ambiguous";
    case IMUCAP_ERROR_CANCELLED: return "cancelled";
    case IMUCAP_ERROR_STATE: return "not allowed in this state";
    case IMUCAP_ERROR_ABI_MISMATCH: return "struct size mismatch (ABI)";
    case IMUCAP_ERROR_NO_MEMORY: return "out of memory";
    case IMUCAP_ERROR_INTERNAL: return "internal error";
    default: return code > 0 ? "success" : "unknown error";
  }
}

int32_t imucap_node_count(void) { return IMUCAP_NODE_COUNT; }

const char* imucap_node_name(int32_t node) {
  if (!imucap::capi::validNode(node)) return nullptr;
  // The names are string literals (topology.cpp), so data() is NUL-terminated.
  return imucap::body::nodeName(imucap::body::nodeAt(static_cast<std::size_t>(node))).data();
}

int32_t imucap_node_parent(int32_t node) {
  if (!imucap::capi::validNode(node)) return IMUCAP_ERROR_INVALID_ARGUMENT;
  const auto parent = imucap::body::parentOf(imucap::body::nodeAt(static_cast<std::size_t>(node)));
  return parent ? static_cast<int32_t>(imucap::body::index(*parent)) : -1;
}

int32_t imucap_node_find(const char* name) {
  if (name == nullptr) return IMUCAP_ERROR_INVALID_ARGUMENT;
  for (int32_t i = 0; i < IMUCAP_NODE_COUNT; ++i) {
    if (std::strcmp(imucap_node_name(i), name) == 0) return i;
  }
  return IMUCAP_ERROR_NOT_FOUND;
}

void imucap_frame_init(imucap_frame* frame) {
  if (frame == nullptr) return;
  std::memset(frame, 0, sizeof(*frame));
  frame->struct_size = sizeof(*frame);
}

uint32_t imucap_struct_size(int32_t which) {
  switch (which) {
    case IMUCAP_STRUCT_VEC3: return sizeof(imucap_vec3);
    case IMUCAP_STRUCT_QUAT: return sizeof(imucap_quat);
    case IMUCAP_STRUCT_SEGMENT: return sizeof(imucap_segment);
    case IMUCAP_STRUCT_HAND: return sizeof(imucap_hand);
    case IMUCAP_STRUCT_OBJECT: return sizeof(imucap_object);
    case IMUCAP_STRUCT_HARDWARE: return sizeof(imucap_hardware);
    case IMUCAP_STRUCT_CALIBRATION: return sizeof(imucap_calibration);
    case IMUCAP_STRUCT_RECORDING: return sizeof(imucap_recording);
    case IMUCAP_STRUCT_FRAME: return sizeof(imucap_frame);
    case IMUCAP_STRUCT_SESSION_CONFIG: return sizeof(imucap_session_config);
    case IMUCAP_STRUCT_SIMULATOR_CONFIG: return sizeof(imucap_simulator_config);
    case IMUCAP_STRUCT_STATS: return sizeof(imucap_stats);
    case IMUCAP_STRUCT_LOG_MESSAGE: return sizeof(imucap_log_message);
    default: return 0;
  }
}

void imucap_session_config_init(imucap_session_config* config) {
  if (config == nullptr) return;
  std::memset(config, 0, sizeof(*config));
  config->struct_size = sizeof(*config);
  config->sample_rate_hz = 0;
  config->discovery_port = 47800;
  config->find_timeout_ms = 5000;
  config->discovery_window_ms = 1500;
  config->gyro_calibration_s = 3.0f;
  config->mag_calibration_s = 20.0f;
  config->pose_calibration_s = 3.0f;
  config->reconnect = 1;
  config->load_calibration_from_suit = 1;
  config->store_calibration_on_suit = 1;
  config->log_level = IMUCAP_LOG_INFO;
  config->log_to_stderr = 0;
  std::strcpy(config->bind_address, "0.0.0.0");
}

void imucap_simulator_config_init(imucap_simulator_config* config) {
  if (config == nullptr) return;
  std::memset(config, 0, sizeof(*config));
  config->struct_size = sizeof(*config);
  config->sample_rate_hz = 200;
  config->seed = 1;
  config->height_m = 1.75f;
  config->hold_tpose_s = 0.0f;
  std::strcpy(config->motion, "builtin:idle");
}

int32_t imucap_session_create(const imucap_session_config* config, imucap_session** out) {
  if (out == nullptr) return IMUCAP_ERROR_INVALID_ARGUMENT;
  *out = nullptr;
  return guarded(nullptr, [&]() -> Outcome {
    imucap_session_config c;
    if (config != nullptr) {
      if (Outcome o = checkSize(config->struct_size, sizeof(*config), "imucap_session_config"); !o.ok()) return o;
      c = *config;
    } else {
      imucap_session_config_init(&c);
    }
    if (Outcome o = imucap::capi::validateConfig(c); !o.ok()) return o;
    *out = new imucap_session(c);
    return success();
  });
}

void imucap_session_destroy(imucap_session* session) {
  try {
    delete session;
  } catch (...) {
    // Destructors do not throw; nothing can be reported from here anyway.
  }
}

int32_t imucap_session_connect(imucap_session* session, const char* device) {
  if (session == nullptr) return IMUCAP_ERROR_INVALID_ARGUMENT;
  return guarded(session, [&]() -> Outcome {
    if (device == nullptr) return nullArgument("device");
    return session->connect(device);
  });
}

int32_t imucap_session_connect_simulator(imucap_session* session, const imucap_simulator_config* config) {
  if (session == nullptr) return IMUCAP_ERROR_INVALID_ARGUMENT;
  return guarded(session, [&]() -> Outcome {
    imucap_simulator_config c;
    if (config != nullptr) {
      if (Outcome o = checkSize(config->struct_size, sizeof(*config), "imucap_simulator_config"); !o.ok()) return o;
      c = *config;
    } else {
      imucap_simulator_config_init(&c);
    }
    return session->connectSimulator(c);
  });
}

int32_t imucap_session_disconnect(imucap_session* session) {
  if (session == nullptr) return IMUCAP_ERROR_INVALID_ARGUMENT;
  return guarded(session, [&]() -> Outcome {
    session->disconnect();
    return success();
  });
}

int32_t imucap_session_poll(imucap_session* session, imucap_frame* out) {
  if (session == nullptr) return IMUCAP_ERROR_INVALID_ARGUMENT;
  int32_t polled = 0;
  const int32_t code = guarded(session, [&]() -> Outcome {
    if (out == nullptr) return nullArgument("out");
    if (Outcome o = checkSize(out->struct_size, sizeof(*out), "imucap_frame"); !o.ok()) return o;
    polled = session->poll(*out);
    if (polled < 0) return failure(polled, "another imucap_session_poll on this session is running");
    return success();
  });
  return code == IMUCAP_OK ? polled : code;
}

int32_t imucap_session_calibrate(imucap_session* session, int32_t step) {
  if (session == nullptr) return IMUCAP_ERROR_INVALID_ARGUMENT;
  return guarded(session, [&]() -> Outcome {
    if (step < IMUCAP_CALIBRATION_GYRO || step > IMUCAP_CALIBRATION_NPOSE) {
      return failure(IMUCAP_ERROR_INVALID_ARGUMENT, "unknown calibration step " + std::to_string(step) +
                                                        " (IMUCAP_CALIBRATION_GYRO, _MAG, _TPOSE or _NPOSE)");
    }
    return session->calibrate(static_cast<imucap::runtime::CalibrationStep>(step));
  });
}

int32_t imucap_session_cancel_calibration(imucap_session* session) {
  if (session == nullptr) return IMUCAP_ERROR_INVALID_ARGUMENT;
  return guarded(session, [&]() -> Outcome { return session->cancelCalibration(); });
}

int32_t imucap_session_set_hand_pose(imucap_session* session, int32_t hand, const float position_m[3],
                                     const float q_world_hand[4]) {
  if (session == nullptr) return IMUCAP_ERROR_INVALID_ARGUMENT;
  return guarded(session, [&]() -> Outcome {
    if (Outcome o = imucap::capi::checkHand(hand); !o.ok()) return o;
    if (position_m == nullptr) return nullArgument("position_m");
    for (int i = 0; i < 3; ++i) {
      if (!std::isfinite(position_m[i])) {
        return failure(IMUCAP_ERROR_INVALID_ARGUMENT, "position_m[" + std::to_string(i) + "] is not finite");
      }
    }
    imucap::body::HandPose pose;
    pose.wrist_m = imucap::Vec3(position_m[0], position_m[1], position_m[2]);
    if (q_world_hand != nullptr) {
      double norm2 = 0.0;
      for (int i = 0; i < 4; ++i) {
        if (!std::isfinite(q_world_hand[i])) {
          return failure(IMUCAP_ERROR_INVALID_ARGUMENT, "q_world_hand[" + std::to_string(i) + "] is not finite");
        }
        norm2 += static_cast<double>(q_world_hand[i]) * static_cast<double>(q_world_hand[i]);
      }
      if (!(norm2 > 1e-12)) {
        return failure(IMUCAP_ERROR_INVALID_ARGUMENT, "q_world_hand is not a rotation (its length is 0)");
      }
      pose.q_world_hand = imucap::Quat(q_world_hand[0], q_world_hand[1], q_world_hand[2], q_world_hand[3]);
    }
    return session->setHandPose(imucap::capi::sideOf(hand), pose);
  });
}

int32_t imucap_session_clear_hand_pose(imucap_session* session, int32_t hand) {
  if (session == nullptr) return IMUCAP_ERROR_INVALID_ARGUMENT;
  return guarded(session, [&]() -> Outcome {
    if (Outcome o = imucap::capi::checkHand(hand); !o.ok()) return o;
    return session->setHandPose(imucap::capi::sideOf(hand), std::nullopt);
  });
}

int32_t imucap_session_load_scene(imucap_session* session, const char* scene_json) {
  if (session == nullptr) return IMUCAP_ERROR_INVALID_ARGUMENT;
  return guarded(session, [&]() -> Outcome {
    if (scene_json == nullptr) return nullArgument("scene_json");
    return session->loadScene(scene_json);
  });
}

int32_t imucap_session_load_scene_file(imucap_session* session, const char* path) {
  if (session == nullptr) return IMUCAP_ERROR_INVALID_ARGUMENT;
  return guarded(session, [&]() -> Outcome {
    if (path == nullptr) return nullArgument("path");
    std::string text;
    if (Outcome o = imucap::capi::readFile(path, text); !o.ok()) return o;
    Outcome loaded = session->loadScene(std::move(text));
    if (!loaded.ok()) loaded.message = std::string("scene file '") + path + "': " + loaded.message;
    return loaded;
  });
}

int32_t imucap_session_start_recording(imucap_session* session, const char* path) {
  if (session == nullptr) return IMUCAP_ERROR_INVALID_ARGUMENT;
  return guarded(session, [&]() -> Outcome {
    if (path == nullptr) return nullArgument("path");
    if (path[0] == '\0') return failure(IMUCAP_ERROR_INVALID_ARGUMENT, "the recording path is empty");
    return session->startRecording(path);
  });
}

int32_t imucap_session_stop_recording(imucap_session* session) {
  if (session == nullptr) return IMUCAP_ERROR_INVALID_ARGUMENT;
  return guarded(session, [&]() -> Outcome { return session->stopRecording(); });
}

int32_t imucap_session_stats(imucap_session* session, imucap_stats* out) {
  if (session == nullptr) return IMUCAP_ERROR_INVALID_ARGUMENT;
  return guarded(session, [&]() -> Outcome {
    if (out == nullptr) return nullArgument("out");
    if (Outcome o = checkSize(out->struct_size, sizeof(*out), "imucap_stats"); !o.ok()) return o;
    session->stats(*out);
    return success();
  });
}

int32_t imucap_session_next_log(imucap_session* session, imucap_log_message* out) {
  if (session == nullptr) return IMUCAP_ERROR_INVALID_ARGUMENT;
  int32_t taken = 0;
  const int32_t code = guarded(session, [&]() -> Outcome {
    if (out == nullptr) return nullArgument("out");
    if (Outcome o = checkSize(out->struct_size, sizeof(*out), "imucap_log_message"); !o.ok()) return o;
    taken = session->nextLog(*out) ? 1 : 0;
    return success();
  });
  return code == IMUCAP_OK ? taken : code;
}

const char* imucap_last_error_message(imucap_session* session) {
  if (session == nullptr) return "";
  try {
    return session->lastError();
  } catch (...) {
    return "";
  }
}

namespace imucap::capi {
namespace {

/// Copies `text` into message[IMUCAP_MESSAGE_SIZE] (when given), truncated and terminated.
void copyMessage(const std::string& text, char* message) {
  if (message == nullptr) return;
  const std::size_t n = std::min<std::size_t>(text.size(), IMUCAP_MESSAGE_SIZE - 1);
  std::memcpy(message, text.data(), n);
  message[n] = '\0';
}

}  // namespace
}  // namespace imucap::capi

int32_t imucap_replay_open(const char* path, imucap_replay** out, char* message) {
  if (message != nullptr) message[0] = '\0';
  if (out != nullptr) *out = nullptr;
  std::string detail;
  const std::int32_t code = guarded(nullptr, [&]() -> Outcome {
    Outcome o = [&]() -> Outcome {
      if (path == nullptr) return nullArgument("path");
      if (out == nullptr) return nullArgument("out");
      auto replay = imucap::runtime::Replay::open(path);
      if (!replay) return imucap::capi::fromError(replay.error());
      *out = new imucap_replay(std::move(*replay));
      return success();
    }();
    if (!o.ok()) detail = o.message;
    return o;
  });
  if (code != IMUCAP_OK) imucap::capi::copyMessage(detail, message);
  return code;
}

int32_t imucap_replay_next(imucap_replay* replay, imucap_frame* out) {
  if (replay == nullptr) return IMUCAP_ERROR_INVALID_ARGUMENT;
  int32_t result = 0;
  std::string detail;
  const int32_t code = guarded(nullptr, [&]() -> Outcome {
    Outcome o = [&]() -> Outcome {
      if (out == nullptr) return nullArgument("out");
      if (Outcome c = checkSize(out->struct_size, sizeof(*out), "imucap_frame"); !c.ok()) return c;
      result = replay->next(*out);
      return success();
    }();
    if (!o.ok()) detail = o.message;
    return o;
  });
  if (code == IMUCAP_OK) return result;
  try {
    replay->setError(detail.empty() ? std::string(imucap_error_string(code)) : detail);
  } catch (...) {
    // Out of memory while keeping the text: the code still tells what happened.
  }
  return code;
}

const char* imucap_replay_error(imucap_replay* replay) { return replay == nullptr ? "" : replay->error(); }

void imucap_replay_close(imucap_replay* replay) {
  try {
    delete replay;
  } catch (...) {
    // Destructors do not throw; nothing can be reported from here anyway.
  }
}

int32_t imucap_gesture_calibrate(const char* samples_json, const char* base_templates_json, char* templates_out,
                                 uint32_t capacity, uint32_t* length, char* message) {
  if (message != nullptr) message[0] = '\0';
  std::string detail;
  const std::int32_t code = guarded(nullptr, [&]() -> Outcome {
    Outcome o = [&]() -> Outcome {
      if (samples_json == nullptr) return nullArgument("samples_json");
      if (templates_out == nullptr && capacity > 0) return nullArgument("templates_out");
      auto base = base_templates_json == nullptr ? imucap::interact::defaultGestureModel()
                                                 : imucap::interact::GestureModel::fromJson(base_templates_json);
      if (!base) return imucap::capi::fromError(base.error());
      auto poses = imucap::interact::parseRealPoses(samples_json);
      if (!poses) return imucap::capi::fromError(poses.error());
      auto model = imucap::interact::calibrateModel(*base, imucap::interact::labelledFeatures(*poses));
      if (!model) return imucap::capi::fromError(model.error());
      const std::string text = model->toJson();
      if (length != nullptr) *length = static_cast<uint32_t>(text.size());
      if (text.size() >= capacity)
        return failure(IMUCAP_ERROR_INVALID_ARGUMENT, "templates_out holds " + std::to_string(capacity) +
                                                          " bytes; the templates need " + std::to_string(text.size() + 1));
      std::memcpy(templates_out, text.c_str(), text.size() + 1);
      return success();
    }();
    if (!o.ok()) detail = o.message;
    return o;
  });
  if (code != IMUCAP_OK && message != nullptr) {
    const std::size_t n = std::min<std::size_t>(detail.size(), IMUCAP_MESSAGE_SIZE - 1);
    std::memcpy(message, detail.data(), n);
    message[n] = '\0';
  }
  return code;
}

void imucap_unity_position(const imucap_vec3* enu, imucap_vec3* unity) {
  if (enu == nullptr || unity == nullptr) return;
  const imucap_vec3 v = *enu;
  *unity = imucap_vec3{v.x, v.z, v.y};
}

void imucap_unity_rotation(const imucap_quat* enu, imucap_quat* unity) {
  if (enu == nullptr || unity == nullptr) return;
  const imucap_quat q = *enu;
  *unity = imucap_quat{q.w, -q.x, -q.z, -q.y};
}

void imucap_unity_segment_rotation(const imucap_quat* q_world_segment, imucap_quat* unity) {
  if (q_world_segment == nullptr || unity == nullptr) return;
  imucap_quat a;
  imucap_unity_rotation(q_world_segment, &a);
  // a * (cos 45, 0, sin 45, 0): the T-pose body frame (x forward, y left, z up) onto Unity's avatar axes
  // (forward +z, left -x, up +y), a turn of +90 degrees about Unity's y.
  const float c = 0.70710678118654752f;
  *unity = imucap_quat{c * (a.w - a.y), c * (a.x - a.z), c * (a.y + a.w), c * (a.z + a.x)};
}

}  // extern "C"
