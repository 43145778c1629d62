#pragma once
// Internal helpers around nlohmann::json: parse without exceptions escaping, typed field access with clear errors.

#include "imucap/core/result.hpp"

#include <nlohmann/json.hpp>

#include <cmath>
#include <string>
#include <string_view>

namespace imucap::body::detail {

using Json = nlohmann::json;

inline Result<Json> parseJson(std::string_view text, std::string_view what) {
  try {
    return Json::parse(text.begin(), text.end());
  } catch (const Json::exception& e) {
    return makeError(ErrorCode::InvalidArgument, std::string(what) + ": not valid JSON (" + e.what() + ")");
  }
}

/// A finite number at obj[key]; `where` names the object in messages.
inline Result<double> requireNumber(const Json& obj, std::string_view key, std::string_view where) {
  const auto it = obj.find(std::string(key));
  if (it == obj.end()) {
    return makeError(ErrorCode::InvalidArgument, std::string(where) + ": missing field '" + std::string(key) + "'");
  }
  if (!it->is_number()) {
    return makeError(ErrorCode::InvalidArgument,
                     std::string(where) + ": field '" + std::string(key) + "' must be a number");
  }
  const double v = it->get<double>();
  if (!std::isfinite(v)) {
    return makeError(ErrorCode::InvalidArgument,
                     std::string(where) + ": field '" + std::string(key) + "' is not finite");
  }
  return v;
}

}  // namespace imucap::body::detail
