#include "imucap/body/profile.hpp"

#include "json_util.hpp"

#include <cmath>

namespace imucap::body {
namespace {

// Fractions of the standing height (Drillis, Contini & Bluestein 1964, via Winter 2009, Fig. 4.1).
constexpr double kHipHeight = 0.530;       // greater trochanter ~ hip-joint centre
constexpr double kChestJointHeight = 0.630;  // thoracolumbar joint, taken at elbow height (standing, arms down)
constexpr double kNeckBaseHeight = 0.818;  // shoulder (acromion) height, taken as the neck base
constexpr double kShoulderWidth = 0.259;
constexpr double kHipWidth = 0.191;
constexpr double kHipJointsPerHipWidth = 0.5;  // hip-joint centres sit about half the hip breadth apart
constexpr double kUpperArm = 0.186;
constexpr double kForearm = 0.146;
constexpr double kHand = 0.108;
constexpr double kThigh = 0.245;
constexpr double kShank = 0.246;
constexpr double kAnkleHeight = 0.039;
constexpr double kFoot = 0.152;
constexpr double kHandWidthPerLength = 0.45;  // hand breadth index (breadth / length) of a typical adult hand

// Joint-to-joint phalanx lengths as fractions of hand length (distal: joint to fingertip). Rounded adult means in
// the proportions reported by Buryanov & Kotiuk (2010), "Proportions of hand segments", Int. J. Morphol. 28(3);
// the middle finger's three add up to 0.50, the rest of the hand length being the palm.
constexpr std::array<std::array<double, kPhalanxCount>, kFingerCount> kPhalanxPerHandLength{{
    {0.25, 0.17, 0.14},   // thumb: metacarpal, proximal, distal
    {0.21, 0.12, 0.11},   // index
    {0.24, 0.14, 0.12},   // middle
    {0.22, 0.135, 0.115}, // ring
    {0.17, 0.10, 0.10},   // little
}};

constexpr std::array<std::string_view, kFingerCount> kFingerKeys{"thumb", "index", "middle", "ring", "little"};

struct SegmentField {
  std::string_view key;
  double BodyProfile::*field;
};
constexpr std::array<SegmentField, 11> kSegmentFields{{
    {"pelvis", &BodyProfile::pelvis_length_m},
    {"chest", &BodyProfile::chest_length_m},
    {"head", &BodyProfile::head_length_m},
    {"shoulder_width", &BodyProfile::shoulder_width_m},
    {"upper_arm", &BodyProfile::upper_arm_length_m},
    {"forearm", &BodyProfile::forearm_length_m},
    {"hip_width", &BodyProfile::hip_width_m},
    {"thigh", &BodyProfile::thigh_length_m},
    {"shank", &BodyProfile::shank_length_m},
    {"ankle_height", &BodyProfile::ankle_height_m},
    {"foot", &BodyProfile::foot_length_m},
}};

Status checkLength(double v, double max_m, std::string_view what) {
  if (!std::isfinite(v) || v <= 0.0 || v > max_m) {
    return makeError(ErrorCode::InvalidArgument,
                     "body profile: " + std::string(what) + " = " + std::to_string(v) +
                         " m is not plausible (must be > 0 and <= " + std::to_string(max_m) + " m)");
  }
  return ok();
}

Status validateHand(const HandProfile& h, double height_m, std::string_view side) {
  const std::string pre = std::string(side) + " hand ";
  if (auto s = checkLength(h.length_m, 0.25 * height_m, pre + "length"); !s) return s;
  if (auto s = checkLength(h.width_m, h.length_m, pre + "width"); !s) return s;
  for (std::size_t f = 0; f < kFingerCount; ++f) {
    for (std::size_t p = 0; p < kPhalanxCount; ++p) {
      const std::string what = pre + std::string(kFingerKeys[f]) + " phalanx " + std::to_string(p);
      if (auto s = checkLength(h.phalanx_m[f][p], 0.5 * h.length_m, what); !s) return s;
    }
  }
  return ok();
}

Result<HandProfile> handFromJson(const detail::Json& j, const HandProfile& fallback, std::string_view side) {
  const std::string where = "body profile: hands." + std::string(side);
  if (!j.is_object()) return makeError(ErrorCode::InvalidArgument, where + " must be an object");
  HandProfile h = fallback;
  if (j.contains("length_m")) {
    auto v = detail::requireNumber(j, "length_m", where);
    if (!v) return std::move(v).error();
    h.length_m = *v;
    h.phalanx_m = HandProfile::defaultPhalanges(h.length_m);
    h.width_m = kHandWidthPerLength * h.length_m;
  }
  if (j.contains("width_m")) {
    auto v = detail::requireNumber(j, "width_m", where);
    if (!v) return std::move(v).error();
    h.width_m = *v;
  }
  if (const auto ph = j.find("phalanges_m"); ph != j.end()) {
    if (!ph->is_object()) return makeError(ErrorCode::InvalidArgument, where + ".phalanges_m must be an object");
    for (const auto& [key, value] : ph->items()) {
      std::size_t f = kFingerCount;
      for (std::size_t i = 0; i < kFingerCount; ++i) {
        if (kFingerKeys[i] == key) f = i;
      }
      if (f == kFingerCount) {
        return makeError(ErrorCode::InvalidArgument,
                         where + ".phalanges_m: unknown finger '" + key + "' (thumb, index, middle, ring, little)");
      }
      if (!value.is_array() || value.size() != kPhalanxCount) {
        return makeError(ErrorCode::InvalidArgument,
                         where + ".phalanges_m." + key + " must be an array of 3 lengths in metres");
      }
      for (std::size_t p = 0; p < kPhalanxCount; ++p) {
        if (!value[p].is_number()) {
          return makeError(ErrorCode::InvalidArgument, where + ".phalanges_m." + key + " must hold numbers");
        }
        h.phalanx_m[f][p] = value[p].get<double>();
      }
    }
  }
  return h;
}

detail::Json handToJson(const HandProfile& h) {
  detail::Json ph = detail::Json::object();
  for (std::size_t f = 0; f < kFingerCount; ++f) {
    ph[std::string(kFingerKeys[f])] = {h.phalanx_m[f][0], h.phalanx_m[f][1], h.phalanx_m[f][2]};
  }
  return {{"length_m", h.length_m}, {"width_m", h.width_m}, {"phalanges_m", ph}};
}

}  // namespace

std::array<std::array<double, kPhalanxCount>, kFingerCount> HandProfile::defaultPhalanges(double length_m) {
  auto out = kPhalanxPerHandLength;
  for (auto& finger : out) {
    for (auto& v : finger) v *= length_m;
  }
  return out;
}

HandProfile HandProfile::fromSize(double length_m, double width_m) {
  HandProfile h;
  h.length_m = length_m;
  h.width_m = width_m;
  h.phalanx_m = defaultPhalanges(length_m);
  return h;
}

Result<BodyProfile> BodyProfile::fromHeight(double height_m) {
  if (!std::isfinite(height_m) || height_m < 0.5 || height_m > 2.5) {
    return makeError(ErrorCode::InvalidArgument,
                     "body profile: height " + std::to_string(height_m) + " m is outside 0.5..2.5 m");
  }
  const double h = height_m;
  BodyProfile p;
  p.height_m = h;
  p.pelvis_length_m = (kChestJointHeight - kHipHeight) * h;
  p.chest_length_m = (kNeckBaseHeight - kChestJointHeight) * h;
  p.head_length_m = (1.0 - kNeckBaseHeight) * h;
  p.shoulder_width_m = kShoulderWidth * h;
  p.upper_arm_length_m = kUpperArm * h;
  p.forearm_length_m = kForearm * h;
  p.hip_width_m = kHipJointsPerHipWidth * kHipWidth * h;
  p.thigh_length_m = kThigh * h;
  p.shank_length_m = kShank * h;
  p.ankle_height_m = kAnkleHeight * h;
  p.foot_length_m = kFoot * h;
  p.left_hand = HandProfile::fromSize(kHand * h, kHandWidthPerLength * kHand * h);
  p.right_hand = p.left_hand;
  return p;
}

Status BodyProfile::validate() const {
  if (!std::isfinite(height_m) || height_m < 0.5 || height_m > 2.5) {
    return makeError(ErrorCode::InvalidArgument,
                     "body profile: height " + std::to_string(height_m) + " m is outside 0.5..2.5 m");
  }
  for (const auto& f : kSegmentFields) {
    if (auto s = checkLength(this->*f.field, 0.6 * height_m, f.key); !s) return s;
  }
  const double stature = hipHeight_m() + pelvis_length_m + chest_length_m + head_length_m;
  if (std::abs(stature - height_m) > 0.2 * height_m) {
    return makeError(ErrorCode::InvalidArgument,
                     "body profile: legs + trunk + head add up to " + std::to_string(stature) +
                         " m, more than 20% away from the height " + std::to_string(height_m) + " m");
  }
  if (auto s = validateHand(left_hand, height_m, "left"); !s) return s;
  return validateHand(right_hand, height_m, "right");
}

Result<BodyProfile> BodyProfile::fromJson(std::string_view text) {
  auto parsed = detail::parseJson(text, "body profile");
  if (!parsed) return std::move(parsed).error();
  const detail::Json& j = *parsed;
  if (!j.is_object()) return makeError(ErrorCode::InvalidArgument, "body profile: the top level must be an object");
  auto height = detail::requireNumber(j, "height_m", "body profile");
  if (!height) return std::move(height).error();
  auto base = fromHeight(*height);
  if (!base) return base;
  BodyProfile p = *base;

  if (const auto seg = j.find("segments_m"); seg != j.end()) {
    if (!seg->is_object()) return makeError(ErrorCode::InvalidArgument, "body profile: segments_m must be an object");
    for (const auto& [key, value] : seg->items()) {
      const SegmentField* field = nullptr;
      for (const auto& f : kSegmentFields) {
        if (f.key == key) field = &f;
      }
      if (field == nullptr) {
        return makeError(ErrorCode::InvalidArgument, "body profile: unknown segment '" + key + "' in segments_m");
      }
      if (!value.is_number()) {
        return makeError(ErrorCode::InvalidArgument, "body profile: segments_m." + key + " must be a number");
      }
      p.*(field->field) = value.get<double>();
    }
  }
  if (const auto hands = j.find("hands"); hands != j.end()) {
    if (!hands->is_object()) return makeError(ErrorCode::InvalidArgument, "body profile: hands must be an object");
    for (const auto& [key, value] : hands->items()) {
      if (key != "left" && key != "right") {
        return makeError(ErrorCode::InvalidArgument, "body profile: hands." + key + ": expected 'left' or 'right'");
      }
      HandProfile& target = key == "left" ? p.left_hand : p.right_hand;
      auto h = handFromJson(value, target, key);
      if (!h) return std::move(h).error();
      target = *h;
    }
  }
  if (auto s = p.validate(); !s) return std::move(s).error();
  return p;
}

std::string BodyProfile::toJson() const {
  detail::Json seg = detail::Json::object();
  for (const auto& f : kSegmentFields) seg[std::string(f.key)] = this->*f.field;
  detail::Json j = {{"height_m", height_m},
                    {"segments_m", seg},
                    {"hands", {{"left", handToJson(left_hand)}, {"right", handToJson(right_hand)}}}};
  return j.dump(2);
}

}  // namespace imucap::body
