#include "imucap/sim/truth_file.hpp"

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include <iterator>

namespace imucap::sim {
namespace {

void appendVec(std::string& out, const Vec3& v) {
  fmt::format_to(std::back_inserter(out), "[{:.5f},{:.5f},{:.5f}]", v.x(), v.y(), v.z());
}

}  // namespace

std::string truthHeaderLine(const TruthHeader& header, const BodyMotion& motion) {
  nlohmann::ordered_json j;
  j["format"] = "imucap-truth";
  j["version"] = 1;
  j["motion"] = header.motion;
  j["seed"] = header.seed;
  j["height_m"] = header.height_m;
  j["sample_rate_hz"] = header.sample_rate_hz;
  j["error_model"] = header.error_model;
  j["frames"] = "world ENU (x east, y north, z up), metres; q: q_world_segment [w, x, y, z]";
  nlohmann::ordered_json nodes = nlohmann::ordered_json::array();
  nlohmann::ordered_json ends = nlohmann::ordered_json::array();
  for (std::size_t n = 0; n < body::kNodeCount; ++n) {
    nodes.push_back(std::string(body::nodeName(body::nodeAt(n))));
    if (motion.skeleton().endOffset(body::nodeAt(n))) ends.push_back(std::string(body::nodeName(body::nodeAt(n))));
  }
  j["nodes"] = nodes;
  j["end_sites"] = ends;
  if (const auto& r = motion.calibrationRoutine()) {
    j["calibration_routine"] = {{"still_s", r->still_s},
                                {"moves_s", r->moves_s},
                                {"final_pose_s", r->final_pose_s},
                                {"motion_start_s", r->motionStart_s()}};
  }
  return j.dump() + "\n";
}

void appendTruthLine(std::string& out, const FrameEvent& frame, const BodyTruth& truth) {
  auto it = std::back_inserter(out);
  fmt::format_to(it, "{{\"seq\":{},\"session\":{},\"t_us\":{},\"t_s\":{:.6f},\"root_m\":", frame.sequence,
                 frame.session_id, frame.device_time_us, truth.t_s);
  appendVec(out, truth.joints.joint_m[0]);
  out += ",\"q\":[";
  for (std::size_t n = 0; n < body::kNodeCount; ++n) {
    const Quat& q = truth.q_world_segment[n];
    fmt::format_to(it, "{}[{:.6f},{:.6f},{:.6f},{:.6f}]", n == 0 ? "" : ",", q.w(), q.x(), q.y(), q.z());
  }
  out += "],\"joint_m\":[";
  for (std::size_t n = 0; n < body::kNodeCount; ++n) {
    if (n != 0) out += ',';
    appendVec(out, truth.joints.joint_m[n]);
  }
  out += "],\"end_m\":{";
  bool first = true;
  for (std::size_t n = 0; n < body::kNodeCount; ++n) {
    if (!truth.joints.end_m[n]) continue;
    fmt::format_to(it, "{}\"{}\":", first ? "" : ",", body::nodeName(body::nodeAt(n)));
    appendVec(out, *truth.joints.end_m[n]);
    first = false;
  }
  out += "},\"gesture\":{";
  for (std::size_t h = 0; h < 2; ++h) {
    fmt::format_to(it, "{}\"{}\":", h == 0 ? "" : ",", h == 0 ? "left" : "right");
    if (const auto& g = truth.gestures[h]) {
      fmt::format_to(it, "{{\"name\":\"{}\",\"weight\":{:.3f}}}", nameOf(g->gesture), g->reached());
    } else {
      out += "null";
    }
  }
  out += "}}\n";
}

}  // namespace imucap::sim
