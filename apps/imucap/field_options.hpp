#pragma once
// --magnet and --field-gradient, on `imucap sim` and `imucap eval sim`: a disturbed magnetic field around the
// simulated performer (docs/sim.md, "Magnetic disturbances").

#include "options.hpp"

#include "imucap/sim/magnetic_field.hpp"

#include <CLI/CLI.hpp>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <string>
#include <string_view>
#include <vector>

namespace imucap::app {

/// Each number of a --magnet is finite and at most this in size (a kilometre, a moment far beyond any object near a
/// suit).
inline constexpr double kMagnetLimit = 1000.0;
/// The largest --field-gradient, % of the Earth's field per metre (at 100 the field doubles or vanishes a metre
/// away: far beyond any room).
inline constexpr double kFieldGradientLimit = 100.0;

/// "X,Y,Z" (metres) or "X,Y,Z,MX,MY,MZ" (moment in A m^2; default 0,0,1): a ferrous object as a dipole. An empty
/// string when it parses, else what is wrong.
inline std::string parseMagnet(const std::string& text, sim::MagneticDipole& out) {
  std::vector<double> v;
  std::string_view rest = text;
  while (true) {
    const auto comma = rest.find(',');
    const std::size_t length = std::min(comma, rest.size());
    double x = 0.0;
    const auto [end, ec] = std::from_chars(rest.data(), rest.data() + length, x);
    if (ec != std::errc{} || end != rest.data() + length || !(std::abs(x) <= kMagnetLimit)) {
      return "expected X,Y,Z or X,Y,Z,MX,MY,MZ (numbers in [-1000, 1000]: metres, A m^2)";
    }
    v.push_back(x);
    if (comma == std::string_view::npos) break;
    rest.remove_prefix(comma + 1);
  }
  if (v.size() != 3 && v.size() != 6) return "expected 3 numbers (position, m) or 6 (position, moment A m^2)";
  out.position_m = Vec3(v[0], v[1], v[2]);
  out.moment_A_m2 = v.size() == 6 ? Vec3(v[3], v[4], v[5]) : Vec3(0.0, 0.0, 1.0);
  return {};
}

struct FieldOptions {
  std::vector<std::string> magnets;  ///< X,Y,Z[,MX,MY,MZ], each checked by the option's validator
  double gradient_percent_per_m = 0.0;
};

inline void addFieldOptions(CLI::App* cmd, FieldOptions& options) {
  cmd->add_option("--magnet", options.magnets,
                  "A ferrous object near the performer: X,Y,Z in metres (world ENU), optionally ,MX,MY,MZ its "
                  "dipole moment in A m^2 (default 0,0,1); repeatable")
      ->check(CLI::Validator(
          [](std::string& text) {
            sim::MagneticDipole d;
            return parseMagnet(text, d);
          },
          "X,Y,Z[,MX,MY,MZ]"));
  cmd->add_option("--field-gradient", options.gradient_percent_per_m,
                  "A field that changes across the room: the horizontal field changes by PCT % of the Earth's "
                  "field per metre in every direction (about the world's origin, where the performer starts; "
                  "0: uniform)")
      ->capture_default_str()
      ->check(numberIn(0.0, kFieldGradientLimit));
}

inline bool disturbsField(const FieldOptions& options) {
  return !options.magnets.empty() || options.gradient_percent_per_m != 0.0;
}

/// Lays the options over `environment` (its Earth field kept).
inline void applyFieldOptions(const FieldOptions& options, sim::MagneticEnvironment& environment) {
  for (const auto& text : options.magnets) {
    sim::MagneticDipole d;
    parseMagnet(text, d);  // checked by the option's validator
    environment.dipoles.push_back(d);
  }
  environment.gradient_uT_per_m = sim::horizontalGradient(options.gradient_percent_per_m, environment.earth);
}

}  // namespace imucap::app
