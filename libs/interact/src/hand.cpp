#include "imucap/interact/hand.hpp"

#include <nlohmann/json.hpp>

#include <cmath>
#include <string>

namespace imucap::interact {
namespace {

constexpr std::size_t kXrPalm = 0;
constexpr std::size_t kXrWrist = 1;
/// First OpenXR joint of each finger's four used points (thumb: metacarpal = CMC; others: proximal = MCP).
constexpr std::array<std::size_t, body::kFingerCount> kXrFirst{2, 7, 12, 17, 22};

std::string poseName(std::size_t i) { return "pose " + std::to_string(i); }

}  // namespace

Vec3 HandJoints::palmCentre() const {
  Vec3 knuckles = Vec3::Zero();
  for (std::size_t f = 1; f < body::kFingerCount; ++f) knuckles += point_m[f][0];
  return 0.5 * (wrist_m + 0.25 * knuckles);
}

double HandJoints::size_m() const {
  const auto& m = point_m[static_cast<std::size_t>(Finger::Middle)];
  return (m[0] - wrist_m).norm() + (m[1] - m[0]).norm() + (m[2] - m[1]).norm() + (m[3] - m[2]).norm();
}

bool HandJoints::isFinite() const {
  if (!wrist_m.allFinite()) return false;
  for (const auto& finger : point_m)
    for (const auto& p : finger)
      if (!p.allFinite()) return false;
  return true;
}

HandFrame handFrame(const HandJoints& hand) {
  const Vec3 x = (hand.root(Finger::Middle) - hand.wrist_m).normalized();
  // Across the knuckles towards the thumb side; the back of the hand is that cross x for a left hand.
  const Vec3 across = hand.root(Finger::Index) - hand.root(Finger::Little);
  Vec3 z = hand.side == Side::Left ? across.cross(x) : x.cross(across);
  z = (z - z.dot(x) * x).normalized();
  const Vec3 y = z.cross(x);
  Mat3 r;
  r.col(0) = x;
  r.col(1) = y;
  r.col(2) = z;
  if (!r.allFinite()) return {hand.wrist_m, Quat::identity()};
  return {hand.wrist_m, Quat(r)};
}

HandJoints handFromBody(const body::JointPositions& joints, Side side) {
  HandJoints h;
  h.side = side;
  h.wrist_m = joints.joint_m[body::index(body::handOf(side))];
  for (std::size_t f = 0; f < body::kFingerCount; ++f) {
    const auto finger = static_cast<Finger>(f);
    for (std::size_t p = 0; p < 3; ++p) h.point_m[f][p] = joints.joint_m[body::index(body::fingerNode(side, finger, p))];
    h.point_m[f][3] = joints.fingertip(side, finger);
  }
  return h;
}

HandJoints handFromOpenXr(const std::array<Vec3, kOpenXrJointCount>& joints, Side side) {
  HandJoints h;
  h.side = side;
  h.wrist_m = joints[kXrWrist];
  for (std::size_t f = 0; f < body::kFingerCount; ++f)
    for (std::size_t p = 0; p < 4; ++p) h.point_m[f][p] = joints[kXrFirst[f] + p];
  return h;
}

std::array<Vec3, kOpenXrJointCount> toOpenXr(const HandJoints& hand) {
  std::array<Vec3, kOpenXrJointCount> j{};
  j[kXrPalm] = hand.palmCentre();
  j[kXrWrist] = hand.wrist_m;
  for (std::size_t f = 0; f < body::kFingerCount; ++f) {
    for (std::size_t p = 0; p < 4; ++p) j[kXrFirst[f] + p] = hand.point_m[f][p];
    if (f > 0) j[kXrFirst[f] - 1] = hand.wrist_m + 0.2 * (hand.point_m[f][0] - hand.wrist_m);
  }
  return j;
}

Result<OpenXrPoses> parseOpenXrPoses(std::string_view text) {
  const nlohmann::json doc = nlohmann::json::parse(text.begin(), text.end(), nullptr, false);
  if (doc.is_discarded()) return makeError(ErrorCode::InvalidArgument, "hand poses: not valid JSON");
  if (!doc.is_array())
    return makeError(ErrorCode::InvalidArgument,
                     "hand poses: expected a JSON array of {\"side\": ..., \"joints\": [[x, y, z], ...]} objects");
  OpenXrPoses out;
  for (std::size_t i = 0; i < doc.size(); ++i) {
    const auto& pose = doc[i];
    if (!pose.is_object()) return makeError(ErrorCode::InvalidArgument, poseName(i) + ": not a JSON object");
    const auto side_it = pose.find("side");
    if (side_it == pose.end() || !side_it->is_string())
      return makeError(ErrorCode::InvalidArgument, poseName(i) + ": missing \"side\" (\"left\" or \"right\")");
    const auto side_text = side_it->get<std::string>();
    if (side_text != "left" && side_text != "right")
      return makeError(ErrorCode::InvalidArgument,
                       poseName(i) + ": \"side\" is '" + side_text + "'; expected \"left\" or \"right\"");
    const auto joints_it = pose.find("joints");
    if (joints_it == pose.end() || !joints_it->is_array())
      return makeError(ErrorCode::InvalidArgument, poseName(i) + ": missing \"joints\" (an array of 26 [x, y, z])");
    if (joints_it->size() != kOpenXrJointCount)
      return makeError(ErrorCode::InvalidArgument,
                       poseName(i) + ": \"joints\" has " + std::to_string(joints_it->size()) +
                           " entries; the OpenXR hand layout has 26 (palm, wrist, thumb x4, index..little x5)");
    std::array<Vec3, kOpenXrJointCount> joints{};
    for (std::size_t j = 0; j < kOpenXrJointCount; ++j) {
      const auto& p = (*joints_it)[j];
      if (!p.is_array() || p.size() != 3 || !p[0].is_number() || !p[1].is_number() || !p[2].is_number())
        return makeError(ErrorCode::InvalidArgument,
                         poseName(i) + ": joint " + std::to_string(j) + " is not [x, y, z] (three numbers, metres)");
      joints[j] = Vec3(p[0].get<double>(), p[1].get<double>(), p[2].get<double>());
      if (!joints[j].allFinite())
        return makeError(ErrorCode::InvalidArgument, poseName(i) + ": joint " + std::to_string(j) + " is not finite");
    }
    HandJoints hand = handFromOpenXr(joints, side_text == "left" ? Side::Left : Side::Right);
    if (!(hand.size_m() > 1e-3))
      return makeError(ErrorCode::InvalidArgument,
                       poseName(i) + ": the hand has no size (joints coincide); check the units are metres");
    std::string label;
    if (const auto it = pose.find("label"); it != pose.end()) {
      if (!it->is_string()) return makeError(ErrorCode::InvalidArgument, poseName(i) + ": \"label\" is not a string");
      label = it->get<std::string>();
    }
    out.hands.push_back(hand);
    out.labels.push_back(std::move(label));
  }
  return out;
}

std::string formatOpenXrPoses(const std::vector<HandJoints>& hands, const std::vector<std::string>& labels) {
  nlohmann::json doc = nlohmann::json::array();
  for (std::size_t i = 0; i < hands.size(); ++i) {
    nlohmann::json pose;
    pose["side"] = hands[i].side == Side::Left ? "left" : "right";
    nlohmann::json joints = nlohmann::json::array();
    for (const Vec3& p : toOpenXr(hands[i])) joints.push_back({p.x(), p.y(), p.z()});
    pose["joints"] = std::move(joints);
    if (i < labels.size() && !labels[i].empty()) pose["label"] = labels[i];
    doc.push_back(std::move(pose));
  }
  return doc.dump();
}

}  // namespace imucap::interact
