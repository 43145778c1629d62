// JSON forms of SolverParams and SolverCommand (recordings, the C ABI). Every struct is listed once, as (name, field)
// pairs in its own `fields` overload, and the same list writes and reads it; a field that is a listed struct is
// written as a nested object. Numbers are written with round-trip precision, so a recording's settings and commands
// read back to the very same bits.

#include "imucap/runtime/solver.hpp"

#include <nlohmann/json.hpp>

#include <fmt/format.h>

#include <cmath>
#include <limits>
#include <span>
#include <stdexcept>
#include <type_traits>
#include <utility>
#include <variant>

namespace imucap::runtime {

namespace {

using Json = nlohmann::json;

/// Thrown inside this file only: a field that does not fit; caught at the public functions.
struct FieldError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// ------------------------------------------------------------------------------------------- enum names
struct EnumName {
  int value;
  const char* name;
};
constexpr EnumName kSteps[] = {{static_cast<int>(CalibrationStep::Gyro), "gyro"},
                               {static_cast<int>(CalibrationStep::Mag), "mag"},
                               {static_cast<int>(CalibrationStep::TPose), "tpose"},
                               {static_cast<int>(CalibrationStep::NPose), "npose"}};
constexpr EnumName kSides[] = {{static_cast<int>(body::Side::Left), "left"},
                               {static_cast<int>(body::Side::Right), "right"}};
constexpr EnumName kPoses[] = {{static_cast<int>(body::RestPose::TPose), "tpose"},
                               {static_cast<int>(body::RestPose::NPose), "npose"}};
constexpr EnumName kContacts[] = {{static_cast<int>(body::ContactPoint::LeftHeel), "left_heel"},
                                  {static_cast<int>(body::ContactPoint::LeftToe), "left_toe"},
                                  {static_cast<int>(body::ContactPoint::RightHeel), "right_heel"},
                                  {static_cast<int>(body::ContactPoint::RightToe), "right_toe"}};
constexpr EnumName kHeadings[] = {{static_cast<int>(body::HeadingSource::AllSensors), "all_sensors"},
                                  {static_cast<int>(body::HeadingSource::PelvisAndChest), "pelvis_and_chest"},
                                  {static_cast<int>(body::HeadingSource::Given), "given"}};

std::span<const EnumName> namesOf(CalibrationStep) { return kSteps; }
std::span<const EnumName> namesOf(body::Side) { return kSides; }
std::span<const EnumName> namesOf(body::RestPose) { return kPoses; }
std::span<const EnumName> namesOf(body::ContactPoint) { return kContacts; }
std::span<const EnumName> namesOf(body::HeadingSource) { return kHeadings; }

/// The index of command C among SolverCommand's alternatives.
template <typename C, std::size_t I = 0>
constexpr std::size_t commandIndex() {
  if constexpr (std::is_same_v<C, std::variant_alternative_t<I, SolverCommand>>) {
    return I;
  } else {
    return commandIndex<C, I + 1>();
  }
}

/// A command's "kind", by its index in SolverCommand.
constexpr EnumName kCommands[] = {{commandIndex<Calibrate>(), "calibrate"},
                                  {commandIndex<CancelCalibration>(), "cancel_calibration"},
                                  {commandIndex<LoadScene>(), "load_scene"},
                                  {commandIndex<SetCalibration>(), "set_calibration"},
                                  {commandIndex<ResetAlignment>(), "reset_alignment"},
                                  {commandIndex<SetAlignment>(), "set_alignment"},
                                  {commandIndex<SetFilterState>(), "set_filter_state"},
                                  {commandIndex<SetHandPose>(), "set_hand_pose"}};
static_assert(std::size(kCommands) == std::variant_size_v<SolverCommand>);

/// The name of `value` in `names` (the number itself when it has none).
Json nameOf(std::span<const EnumName> names, int value) {
  for (const EnumName& e : names) {
    if (e.value == value) return e.name;
  }
  return value;
}

/// The value named by `j` in `names`; throws with the allowed names otherwise.
int valueNamed(std::span<const EnumName> names, const Json& j, const std::string& where) {
  if (!j.is_string()) throw FieldError(where + " must be a string");
  const auto text = j.get<std::string>();
  std::string allowed;
  for (const EnumName& e : names) {
    if (text == e.name) return e.value;
    allowed += (allowed.empty() ? "" : ", ") + std::string(e.name);
  }
  throw FieldError(fmt::format("{}: unknown value '{}' (allowed: {})", where, text, allowed));
}

// ------------------------------------------------------------------------------------------- the field lists
// One overload per struct: fields(p, v) calls v(name, field) for each field, with p const when writing.

template <typename P, typename T>
concept FieldsOf = std::is_same_v<std::remove_const_t<P>, T>;

// The orientation filter's tuning (its rates are SolverParams' own).
template <FieldsOf<fusion::OrientationFilterParams> P, typename V>
void fields(P& p, V&& v) {
  v("tau_acc_s", p.tau_acc_s);
  v("tau_mag_s", p.tau_mag_s);
  v("correction_rate_hz", p.correction_rate_hz);
  v("motion_bias_estimation", p.motion_bias_estimation);
  v("mag_bias_estimation", p.mag_bias_estimation);
  v("bias_tau_motion_s", p.bias_tau_motion_s);
  v("bias_tau_rest_s", p.bias_tau_rest_s);
  v("bias_max_rad_s", p.bias_max_rad_s);
  v("rest_filter_tau_s", p.rest_filter_tau_s);
  v("rest_gyr_threshold_rad_s", p.rest_gyr_threshold_rad_s);
  v("rest_acc_threshold_m_s2", p.rest_acc_threshold_m_s2);
  v("rest_min_time_s", p.rest_min_time_s);
  v("mag_norm_threshold", p.mag_norm_threshold);
  v("mag_dip_threshold_rad", p.mag_dip_threshold_rad);
  v("mag_min_undisturbed_time_s", p.mag_min_undisturbed_time_s);
  v("mag_max_rejection_time_s", p.mag_max_rejection_time_s);
  v("mag_rejection_factor", p.mag_rejection_factor);
  v("mag_new_time_s", p.mag_new_time_s);
  v("mag_new_heading_threshold_rad", p.mag_new_heading_threshold_rad);
  v("mag_new_first_time_s", p.mag_new_first_time_s);
  v("mag_ref_tau_s", p.mag_ref_tau_s);
}

template <FieldsOf<SolverParams> P, typename V>
void fields(P& p, V&& v) {
  v("sample_rate_hz", p.sample_rate_hz);
  v("mag_rate_hz", p.mag_rate_hz);
  v("ranges", p.ranges);
  v("filter", p.filter);
  v("profile", p.profile);
  v("sensor_map", p.sensor_map);
  v("alignment", p.alignment);
  v("floor", p.floor);
  v("interaction", p.interaction);
  v("gyro_calibration_s", p.gyro_calibration_s);
  v("mag_calibration_s", p.mag_calibration_s);
  v("pose_calibration_s", p.pose_calibration_s);
  v("undriven", p.undriven);
  v("gaps", p.gaps);
  v("hand_placement", p.hand_placement);
  v("gyro_bias", p.gyro_bias);
  v("mag_fit", p.mag_fit);
  v("fit_gyro_sensitivity", p.fit_gyro_sensitivity);
  v("gyro_sensitivity", p.gyro_sensitivity);
  v("fit_hinge_axes", p.fit_hinge_axes);
  v("hinge_axes", p.hinge_axes);
  v("joints", p.joints);
  v("stillness", p.stillness);
  v("use_uncalibrated_mag", p.use_uncalibrated_mag);
}

template <FieldsOf<protocol::SensorRanges> P, typename V>
void fields(P& p, V&& v) {
  v("acc_fsr_g", p.acc_fsr_g);
  v("gyr_fsr_dps", p.gyr_fsr_dps);
}

/// A wrist without a fixed place has no key (and a null reads as none).
template <FieldsOf<body::HandPlacementParams> P, typename V>
void fields(P& p, V&& v) {
  v("left_wrist_m", p.wrist_m[0]);
  v("right_wrist_m", p.wrist_m[1]);
  v("default_offset_m", p.default_offset_m);
}

template <FieldsOf<body::FloorContactParams> P, typename V>
void fields(P& p, V&& v) {
  v("hysteresis_m", p.hysteresis_m);
  v("floor_height_m", p.floor_height_m);
  v("start_xy_m", p.start_xy_m);
}

template <FieldsOf<JointConstraintParams> P, typename V>
void fields(P& p, V&& v) {
  v("hinges", p.hinges);
  v("hinge_heading_tau_s", p.hinge_heading_tau_s);
  v("max_hinge_turn_rad", p.max_hinge_turn_rad);
}

template <FieldsOf<DataGapParams> P, typename V>
void fields(P& p, V&& v) {
  v("reacquire_after_s", p.reacquire_after_s);
  v("return_blend_s", p.return_blend_s);
  v("lost_after_s", p.lost_after_s);
}

template <FieldsOf<body::UndrivenParams> P, typename V>
void fields(P& p, V&& v) {
  v("neutral_pose", p.neutral_pose);
  v("pelvis_heading_rad", p.pelvis_heading_rad);
}

template <FieldsOf<body::StillnessParams> P, typename V>
void fields(P& p, V&& v) {
  v("max_gyro_rad_s", p.max_gyro_rad_s);
  v("max_spread_rad", p.max_spread_rad);
  v("min_samples", p.min_samples);
}

template <FieldsOf<fusion::GyroBiasParams> P, typename V>
void fields(P& p, V&& v) {
  v("window_s", p.window_s);
  v("max_gyr_std_rad_s", p.max_gyr_std_rad_s);
  v("max_gyr_mean_rad_s", p.max_gyr_mean_rad_s);
  v("max_acc_std_m_s2", p.max_acc_std_m_s2);
  v("min_rest_s", p.min_rest_s);
}

template <FieldsOf<fusion::MagFitParams> P, typename V>
void fields(P& p, V&& v) {
  v("field_norm_uT", p.field_norm_uT);
  v("min_coverage", p.min_coverage);
  v("max_residual", p.max_residual);
  v("min_samples", p.min_samples);
}

template <FieldsOf<fusion::GyroSensitivityParams> P, typename V>
void fields(P& p, V&& v) {
  v("window_s", p.window_s);
  v("stride_s", p.stride_s);
  v("min_turn_rad", p.min_turn_rad);
  v("max_gap_s", p.max_gap_s);
  v("min_windows", p.min_windows);
  v("max_correction", p.max_correction);
  v("iterations", p.iterations);
}

template <FieldsOf<fusion::HingeAxisParams> P, typename V>
void fields(P& p, V&& v) {
  v("min_rate_rad_s", p.min_rate_rad_s);
  v("min_flexion_rate_rad_s", p.min_flexion_rate_rad_s);
  v("max_relative_residual", p.max_relative_residual);
  v("min_samples", p.min_samples);
  v("max_iterations", p.max_iterations);
}

template <FieldsOf<interact::GestureFilterParams> P, typename V>
void fields(P& p, V&& v) {
  v("hold_s", p.hold_s);
  v("enter_ratio", p.enter_ratio);
  v("release_ratio", p.release_ratio);
}

template <FieldsOf<interact::HandColliderParams> P, typename V>
void fields(P& p, V&& v) {
  v("finger_radius_ratio", p.finger_radius_ratio);
  v("palm_radius_ratio", p.palm_radius_ratio);
}

template <FieldsOf<interact::InteractionParams> P, typename V>
void fields(P& p, V&& v) {
  v("grid_cell_m", p.grid_cell_m);
  v("velocity_smoothing_s", p.velocity_smoothing_s);
  v("fall_step_s", p.fall_step_s);
  v("filter", p.filter);
  v("colliders", p.colliders);
}

template <FieldsOf<body::AlignmentParams> P, typename V>
void fields(P& p, V&& v) {
  v("pose", p.pose);
  v("heading_source", p.heading_source);
  v("forward_heading_rad", p.forward_heading_rad);
  v("max_tilt_error_rad", p.max_tilt_error_rad);
  v("max_heading_error_rad", p.max_heading_error_rad);
  v("heading_outlier_rad", p.heading_outlier_rad);
  v("q_segment_sensor_nominal", p.q_segment_sensor_nominal);
}

template <FieldsOf<fusion::SensorCalibration> P, typename V>
void fields(P& p, V&& v) {
  v("flags", p.flags);
  v("gyro_bias_rad_s", p.gyro_bias_rad_s);
  v("gyro_matrix", p.gyro_matrix);
  v("acc_bias_m_s2", p.acc_bias_m_s2);
  v("acc_scale", p.acc_scale);
  v("mag_offset_uT", p.mag_offset_uT);
  v("mag_matrix", p.mag_matrix);
  v("mag_field_norm_uT", p.mag_field_norm_uT);
  v("mag_dip_rad", p.mag_dip_rad);
  v("mag_fit_residual", p.mag_fit_residual);
  v("mag_fit_coverage", p.mag_fit_coverage);
}

template <FieldsOf<fusion::OrientationFilterState> P, typename V>
void fields(P& p, V&& v) {
  v("q_gyr", p.q_gyr);
  v("q_inc", p.q_inc);
  v("q_head", p.q_head);
  v("q_world_sensor", p.q_world_sensor);
  v("q_world_I", p.q_world_I);
  v("acc_sum_I", p.acc_sum_I);
  v("acc_count", p.acc_count);
  v("corrections", p.corrections);
  v("acc_lp_I", p.acc_lp_I);
  v("acc_s1", p.acc_s1);
  v("acc_s2", p.acc_s2);
  v("bias_rad_s", p.bias_rad_s);
  v("gyr_last", p.gyr_last);
  v("rest_gyr_lp", p.rest_gyr_lp);
  v("rest_acc_lp", p.rest_acc_lp);
  v("rest_time_s", p.rest_time_s);
  v("rest", p.rest);
  v("mag_initialised", p.mag_initialised);
  v("mag_disturbed", p.mag_disturbed);
  v("mag_ref_norm", p.mag_ref_norm);
  v("mag_ref_dip_rad", p.mag_ref_dip_rad);
  v("mag_undisturbed_time_s", p.mag_undisturbed_time_s);
  v("mag_rejection_time_s", p.mag_rejection_time_s);
  v("mag_candidate_norm", p.mag_candidate_norm);
  v("mag_candidate_dip_rad", p.mag_candidate_dip_rad);
  v("mag_candidate_time_s", p.mag_candidate_time_s);
  v("mag_start_time_s", p.mag_start_time_s);
  v("heading_step_sum_rad", p.heading_step_sum_rad);
  v("mag_gain_per_s", p.mag_gain_per_s);
  v("mag_since_match_s", p.mag_since_match_s);
  v("mag_since_step_s", p.mag_since_step_s);
  v("mag_since_check_s", p.mag_since_check_s);
  v("mag_match_norm2_lo", p.mag_match_norm2_lo);
  v("mag_match_norm2_hi", p.mag_match_norm2_hi);
  v("mag_match_sin_lo", p.mag_match_sin_lo);
  v("mag_match_sin_hi", p.mag_match_sin_hi);
  v("mag_coast_time_s", p.mag_coast_time_s);
  v("last_heading_correction_rad", p.last_heading_correction_rad);
  v("heading_reacquire", p.heading_reacquire);
  v("reacquire_left_s", p.reacquire_left_s);
  v("samples", p.samples);
}

template <FieldsOf<body::FloorContactState> P, typename V>
void fields(P& p, V&& v) {
  v("started", p.started);
  v("contact", p.contact);
  v("anchor_m", p.anchor_m);
  v("contact_changes", p.contact_changes);
}

template <FieldsOf<body::Alignment> P, typename V>
void fields(P& p, V&& v) {
  v("pose", p.pose);
  v("forward_heading_rad", p.forward_heading_rad);
  v("heading_from_hinges", p.heading_from_hinges);
}

/// Does nothing with each field: for Listed.
struct FieldProbe {
  template <typename T>
  void operator()(const char*, T&) const {}
};

/// T has a field list above: it is written as a nested object.
template <typename T>
concept Listed = requires(T& t) { fields(t, FieldProbe{}); };

template <typename T>
inline constexpr bool kIsOptional = false;
template <typename T>
inline constexpr bool kIsOptional<std::optional<T>> = true;

/// A per-node table, written as {"node_name": value, ...} (an empty optional entry has no key).
template <typename T>
inline constexpr bool kIsNodeTable = std::is_same_v<T, std::array<Quat, kNodeCount>> ||
                                     std::is_same_v<T, std::array<std::optional<Quat>, kNodeCount>>;

template <typename P>
Json toObject(const P& p);
template <typename P>
void fromObject(const Json& j, P& p, const std::string& where);

// ------------------------------------------------------------------------------------------- values
template <typename T>
Json write(const T& v) {
  if constexpr (std::is_enum_v<T>) {
    return nameOf(namesOf(v), static_cast<int>(v));
  } else if constexpr (std::is_same_v<T, Vec3>) {
    return Json::array({v.x(), v.y(), v.z()});
  } else if constexpr (std::is_same_v<T, Quat>) {
    return Json::array({v.w(), v.x(), v.y(), v.z()});
  } else if constexpr (std::is_same_v<T, fusion::Quat4>) {
    return Json::array({v.w, v.x, v.y, v.z});
  } else if constexpr (std::is_same_v<T, Mat3>) {
    Json a = Json::array();
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c) a.push_back(v(r, c));
    }
    return a;
  } else if constexpr (kIsNodeTable<T>) {
    Json j = Json::object();
    for (std::size_t n = 0; n < kNodeCount; ++n) {
      if constexpr (kIsOptional<typename T::value_type>) {
        if (v[n]) j[std::string(body::nodeName(body::nodeAt(n)))] = write(*v[n]);
      } else {
        j[std::string(body::nodeName(body::nodeAt(n)))] = write(v[n]);
      }
    }
    return j;
  } else if constexpr (std::is_same_v<T, body::BodyProfile> || std::is_same_v<T, body::SensorMap>) {
    return Json::parse(v.toJson());  // their own JSON forms
  } else if constexpr (Listed<T>) {
    return toObject(v);
  } else {
    return v;
  }
}

double readNumber(const Json& j, const std::string& where) {
  if (!j.is_number()) throw FieldError(where + " must be a number");
  const double v = j.get<double>();
  if (!std::isfinite(v)) throw FieldError(where + " must be finite");
  return v;
}

template <std::size_t N>
std::array<double, N> readNumbers(const Json& j, const std::string& where) {
  if (!j.is_array() || j.size() != N) throw FieldError(fmt::format("{} must be an array of {} numbers", where, N));
  std::array<double, N> out{};
  for (std::size_t i = 0; i < N; ++i) out[i] = readNumber(j[i], fmt::format("{}[{}]", where, i));
  return out;
}

template <typename T>
void read(const Json& j, T& out, const std::string& where) {
  if constexpr (std::is_enum_v<T>) {
    out = static_cast<T>(valueNamed(namesOf(out), j, where));
  } else if constexpr (std::is_same_v<T, bool>) {
    if (!j.is_boolean()) throw FieldError(where + " must be true or false");
    out = j.get<bool>();
  } else if constexpr (std::is_integral_v<T>) {
    if (!j.is_number_integer()) throw FieldError(where + " must be an integer");
    const auto v = j.get<std::int64_t>();
    if (v < 0 || static_cast<std::uint64_t>(v) > std::numeric_limits<T>::max()) {
      throw FieldError(fmt::format("{} is out of range (0..{})", where, std::numeric_limits<T>::max()));
    }
    out = static_cast<T>(v);
  } else if constexpr (std::is_same_v<T, double>) {
    out = readNumber(j, where);
  } else if constexpr (std::is_same_v<T, Vec3>) {
    const auto a = readNumbers<3>(j, where);
    out = Vec3(a[0], a[1], a[2]);
  } else if constexpr (std::is_same_v<T, Quat>) {
    const auto a = readNumbers<4>(j, where);
    out = Quat(a[0], a[1], a[2], a[3]);
  } else if constexpr (std::is_same_v<T, fusion::Quat4>) {
    const auto a = readNumbers<4>(j, where);
    out = fusion::Quat4{a[0], a[1], a[2], a[3]};  // stored as is: the filter's own bits
  } else if constexpr (std::is_same_v<T, Mat3>) {
    const auto a = readNumbers<9>(j, where);
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c) out(r, c) = a[static_cast<std::size_t>(3 * r + c)];
    }
  } else if constexpr (std::is_same_v<T, std::string>) {
    if (!j.is_string()) throw FieldError(where + " must be a string");
    out = j.get<std::string>();
  } else if constexpr (kIsNodeTable<T>) {
    if (!j.is_object()) throw FieldError(where + " must be an object of node names");
    for (const auto& [key, value] : j.items()) {
      auto node = body::nodeFromName(key);
      if (!node) throw FieldError(where + ": " + node.error().message);
      Quat q;
      read(value, q, where + "." + key);
      out[body::index(*node)] = q;
    }
  } else if constexpr (std::is_same_v<T, body::BodyProfile> || std::is_same_v<T, body::SensorMap>) {
    auto parsed = T::fromJson(j.dump());
    if (!parsed) throw FieldError(where + ": " + parsed.error().message);
    out = std::move(*parsed);
  } else if constexpr (Listed<T>) {
    fromObject(j, out, where);
  } else {
    static_assert(sizeof(T) == 0, "no JSON reader for this type");
  }
}

/// Writes (name, field) pairs into an object; an empty optional is left out.
class Writer {
 public:
  template <typename T>
  void operator()(const char* name, const T& field) {
    if constexpr (kIsOptional<T>) {
      if (field) j_[name] = write(*field);
    } else {
      j_[name] = write(field);
    }
  }
  Json& json() { return j_; }

 private:
  Json j_ = Json::object();
};

/// Reads (name, field) pairs from an object; absent names (and nulls, for an optional) keep the field's value.
class Reader {
 public:
  Reader(const Json& j, std::string where) : j_(j), where_(std::move(where)) {
    if (!j_.is_object()) throw FieldError(where_ + " must be an object");
  }
  template <typename T>
  void operator()(const char* name, T& field) {
    const auto it = j_.find(name);
    if (it == j_.end()) return;
    if constexpr (kIsOptional<T>) {
      if (it->is_null()) return;
      typename T::value_type value{};
      read(*it, value, where_ + "." + name);
      field = value;
    } else {
      read(*it, field, where_ + "." + name);
    }
  }

 private:
  const Json& j_;
  std::string where_;
};

template <typename P>
Json toObject(const P& p) {
  Writer w;
  fields(p, w);
  return std::move(w.json());
}

template <typename P>
void fromObject(const Json& j, P& p, const std::string& where) {
  Reader r(j, where);
  fields(p, r);
}

Json alignmentToJson(const body::Alignment& a) {
  Json j = toObject(a);
  j["q_segment_sensor"] = write(a.q_segment_sensor);
  Json tilt = Json::object();
  Json heading = Json::object();
  for (std::size_t n = 0; n < kNodeCount; ++n) {
    if (!a.q_segment_sensor[n]) continue;
    const std::string name(body::nodeName(body::nodeAt(n)));
    tilt[name] = a.tilt_error_rad[n];
    heading[name] = a.heading_error_rad[n];
  }
  j["tilt_error_rad"] = tilt;
  j["heading_error_rad"] = heading;
  return j;
}

void alignmentFromJson(const Json& j, body::Alignment& a, const std::string& where) {
  fromObject(j, a, where);
  if (j.contains("q_segment_sensor")) read(j.at("q_segment_sensor"), a.q_segment_sensor, where + ".q_segment_sensor");
  for (const char* key : {"tilt_error_rad", "heading_error_rad"}) {
    if (!j.contains(key)) continue;
    auto& target = std::string_view(key) == "tilt_error_rad" ? a.tilt_error_rad : a.heading_error_rad;
    const Json& obj = j.at(key);
    if (!obj.is_object()) throw FieldError(where + "." + key + " must be an object of node names");
    for (const auto& [name, value] : obj.items()) {
      auto node = body::nodeFromName(name);
      if (!node) throw FieldError(where + "." + key + ": " + node.error().message);
      target[body::index(*node)] = readNumber(value, where + "." + key + "." + name);
    }
  }
}

/// A quaternion given by a caller (not a stored state): four finite numbers that are not all zero, normalised.
Quat readRotation(const Json& j, const std::string& where) {
  const auto a = readNumbers<4>(j, where);
  const double norm = std::sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2] + a[3] * a[3]);
  if (!(norm > 1e-6)) throw FieldError(where + " is not a rotation (its norm is 0)");
  return Quat(a[0], a[1], a[2], a[3]);
}

Json parseOrThrow(std::string_view text, const std::string& what) {
  try {
    return Json::parse(text.begin(), text.end());
  } catch (const Json::exception& e) {
    throw FieldError(what + " is not valid JSON: " + e.what());
  }
}

// ------------------------------------------------------------------------------------------- commands
// One pair per command: what it adds to its {"kind": ...} object, and how it is read back from it.

void writeCommand(const Calibrate& c, Json& j) { j["step"] = write(c.step); }
void writeCommand(const CancelCalibration&, Json&) {}
void writeCommand(const LoadScene& c, Json& j) { j["scene"] = c.scene_json; }
void writeCommand(const SetCalibration& c, Json& j) {
  j["channel"] = c.channel.number();
  j["calibration"] = toObject(c.calibration);
}
void writeCommand(const ResetAlignment&, Json&) {}
void writeCommand(const SetAlignment& c, Json& j) { j["alignment"] = alignmentToJson(c.alignment); }
void writeCommand(const SetFilterState& c, Json& j) {
  Json filters = Json::object();
  for (const auto& [node, state] : c.filters) filters[std::string(body::nodeName(node))] = toObject(state);
  j["filters"] = filters;
  if (c.floor) j["floor"] = toObject(*c.floor);
}
void writeCommand(const SetHandPose& c, Json& j) {
  j["side"] = write(c.side);
  if (!c.pose) {
    j["release"] = true;
    return;
  }
  j["wrist_m"] = write(c.pose->wrist_m);
  if (c.pose->q_world_hand) j["q_world_hand"] = write(*c.pose->q_world_hand);
}

/// Throws "command: <what>" unless the command has `key`.
void require(const Json& j, const char* key, const char* what) {
  if (!j.contains(key)) throw FieldError(std::string("command: ") + what);
}

void readCommand(const Json& j, Calibrate& c) {
  require(j, "step", "a calibrate command needs a 'step'");
  Reader r(j, "command");
  r("step", c.step);
}
void readCommand(const Json&, CancelCalibration&) {}
void readCommand(const Json& j, LoadScene& c) {
  Reader r(j, "command");
  r("scene", c.scene_json);
}
void readCommand(const Json& j, SetCalibration& c) {
  require(j, "channel", "a set_calibration command needs a 'channel'");
  Reader r(j, "command");
  std::size_t channel = 0;
  r("channel", channel);
  c.channel = body::Channel(channel);
  r("calibration", c.calibration);
}
void readCommand(const Json&, ResetAlignment&) {}
void readCommand(const Json& j, SetAlignment& c) {
  require(j, "alignment", "a set_alignment command needs an 'alignment'");
  alignmentFromJson(j.at("alignment"), c.alignment, "command.alignment");
}
void readCommand(const Json& j, SetFilterState& c) {
  if (j.contains("filters")) {
    const Json& filters = j.at("filters");
    if (!filters.is_object()) throw FieldError("command.filters must be an object of node names");
    for (const auto& [name, value] : filters.items()) {
      auto node = body::nodeFromName(name);
      if (!node) throw FieldError("command.filters: " + node.error().message);
      fusion::OrientationFilterState state;
      fromObject(value, state, "command.filters." + name);
      c.filters.emplace_back(*node, state);
    }
  }
  if (j.contains("floor")) {
    body::FloorContactState floor;
    fromObject(j.at("floor"), floor, "command.floor");
    c.floor = floor;
  }
}
void readCommand(const Json& j, SetHandPose& c) {
  require(j, "side", "a set_hand_pose command needs a 'side' (left, right)");
  Reader r(j, "command");
  r("side", c.side);
  bool release = false;
  r("release", release);
  if (release) {
    if (j.contains("wrist_m") || j.contains("q_world_hand")) {
      throw FieldError("command: a set_hand_pose command that releases the hand has no pose");
    }
    return;
  }
  require(j, "wrist_m", "a set_hand_pose command needs a 'wrist_m' (or \"release\": true)");
  body::HandPose pose;
  r("wrist_m", pose.wrist_m);
  if (j.contains("q_world_hand")) pose.q_world_hand = readRotation(j.at("q_world_hand"), "command.q_world_hand");
  c.pose = pose;
}

/// The command at `index` of SolverCommand's alternatives, default-constructed.
template <std::size_t I = 0>
SolverCommand commandAt(std::size_t index) {
  if constexpr (I + 1 < std::variant_size_v<SolverCommand>) {
    if (index != I) return commandAt<I + 1>(index);
  }
  return SolverCommand(std::in_place_index<I>);
}

}  // namespace

std::string toJson(const SolverParams& p) { return toObject(p).dump(); }

Result<SolverParams> solverParamsFromJson(std::string_view text) {
  SolverParams p;
  try {
    fromObject(parseOrThrow(text, "solver settings"), p, "solver");
  } catch (const FieldError& e) {
    return makeError(ErrorCode::InvalidArgument, e.what());
  } catch (const Json::exception& e) {
    return makeError(ErrorCode::InvalidArgument, std::string("solver settings: ") + e.what());
  }
  return p;
}

std::string toJson(const SolverCommand& command) {
  Json j = Json::object();
  j["kind"] = nameOf(kCommands, static_cast<int>(command.index()));
  std::visit([&j](const auto& c) { writeCommand(c, j); }, command);
  return j.dump();
}

Result<SolverCommand> solverCommandFromJson(std::string_view text) {
  SolverCommand command;
  try {
    const Json j = parseOrThrow(text, "solver command");
    if (!j.is_object() || !j.contains("kind")) throw FieldError("solver command: missing field 'kind'");
    command = commandAt(static_cast<std::size_t>(valueNamed(kCommands, j.at("kind"), "command.kind")));
    std::visit([&j](auto& c) { readCommand(j, c); }, command);
  } catch (const FieldError& e) {
    return makeError(ErrorCode::InvalidArgument, e.what());
  } catch (const Json::exception& e) {
    return makeError(ErrorCode::InvalidArgument, std::string("solver command: ") + e.what());
  }
  return command;
}

}  // namespace imucap::runtime
