// imucap eval sim: the simulated suit through the solver, scored against the simulator's ground truth.

#include "app_context.hpp"
#include "field_options.hpp"
#include "retarget_option.hpp"
#include "sim_eval.hpp"

#include "imucap/body/configuration.hpp"
#include "imucap/body/topology.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <charconv>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

namespace imucap::app {
namespace {

void printText(const SimEvalReport& r, const SimEvalOptions& o) {
  std::printf("imucap eval sim: motion %s, seed %llu, %u Hz, error model %s, %.1f s scored (%zu frames)\n",
              r.motion.c_str(), static_cast<unsigned long long>(o.seed), o.rate_hz,
              std::string(sim::toString(o.sensor.error_model)).c_str(), r.scored_s, r.frames);
  std::printf("configuration %s: %zu nodes fitted, %zu segments scored (%zu joints, %zu fingertips, %zu hands, "
              "root %s); undriven segments within %.3f deg of the neutral rule\n",
              r.config.c_str(), r.driven.count(), r.scored_segments, r.scored_joints, r.scored_fingertips,
              r.scored_hands, r.root_scored ? "scored" : "not scored", r.undriven_max_deviation_deg);
  if (!o.magnetic.dipoles.empty() || !o.magnetic.gradient_uT_per_m.isZero()) {
    std::printf("field: %zu magnet(s), gradient %.3g uT/m, %s; hinge constraints %s\n", o.magnetic.dipoles.size(),
                o.magnetic.gradient_uT_per_m.norm() / std::sqrt(2.0),
                o.disturb_calibration ? "during the calibration too" : "from the end of the calibration",
                o.hinge_constraints ? "on" : "off");
  } else if (!o.hinge_constraints) {
    std::printf("hinge constraints off\n");
  }
  for (const StepReport& s : r.calibration) {
    std::printf("  calibration %-5s %s: %s\n", s.step.c_str(), s.ok ? "done" : "FAILED", s.message.c_str());
  }
  std::printf("heading offset (truth - solved) %.2f deg%s\n", r.heading_offset_deg,
              o.remove_heading ? ", removed before scoring" : ", not removed");
  std::printf("\n%-24s %14s %16s\n", "segment", "orientation", "joint angle");
  for (std::size_t n = 0; n < body::kNodeCount; ++n) {
    const std::string name(body::nodeName(body::nodeAt(n)));
    if (!r.driven.test(n)) {
      std::printf("%-24s %14s\n", name.c_str(), "not driven");
    } else if (!r.joint_scored[n]) {
      std::printf("%-24s %10.2f deg %16s\n", name.c_str(), r.segment_rms_deg[n], "-");
    } else {
      std::printf("%-24s %10.2f deg %12.2f deg\n", name.c_str(), r.segment_rms_deg[n], r.joint_rms_deg[n]);
    }
  }
  // Counts of what each line covers; a line with nothing to score says so.
  std::size_t body_segments = 0, hand_segments = 0, phalanges = 0, body_joints = 0, finger_joints = 0;
  for (std::size_t n = 0; n < body::kNodeCount; ++n) {
    const body::NodeId node = body::nodeAt(n);
    const bool phalanx = body::kindOf(node) == body::SegmentKind::Phalanx;
    if (r.driven.test(n)) ++(phalanx ? phalanges : (body::isBodyNode(node) ? body_segments : hand_segments));
    if (r.joint_scored[n]) ++(phalanx ? finger_joints : body_joints);
  }
  const auto line = [](const char* label, std::size_t count, double value, const char* unit, const char* note) {
    if (count == 0) {
      std::printf("%-15s %12s\n", label, "not scored");
    } else {
      std::printf("%-15s %8.*f %s%s\n", label, unit[0] == 'm' ? 1 : 2, value, unit, note);
    }
  };
  std::printf("\nRMS                          target\n");
  line("body segments", body_segments, r.body_segment_rms_deg, "deg", "    <= 2 deg");
  line("hands", hand_segments, r.hand_segment_rms_deg, "deg", "");
  line("phalanges", phalanges, r.finger_segment_rms_deg, "deg", "");
  line("body joints", body_joints, r.body_joint_rms_deg, "deg", "");
  line("finger joints", finger_joints, r.finger_joint_rms_deg, "deg", "    <= 3 deg");
  line("fingertips", r.scored_fingertips, r.fingertip_rms_mm, "mm", "     <= 10 mm (relative to the wrist)");
  line("hands", r.scored_hands, r.hand_rms_mm, "mm", "     (wrist relative to the pelvis joint)");
  line("root", r.root_scored ? 1 : 0, r.root_rms_mm, "mm", "     (pelvis joint in the world)");
  if (r.gesture_frames == 0) {
    std::printf("%-15s %12s\n", "gestures", "not scored");
  } else {
    std::printf("gestures        %8.1f %%     of %zu held-gesture frames labelled as the truth\n",
                100.0 * r.gesture_agreement, r.gesture_frames);
  }
}

void printJson(const SimEvalReport& r, const SimEvalOptions& o) {
  nlohmann::ordered_json j;
  j["motion"] = r.motion;
  j["seed"] = o.seed;
  j["rate_hz"] = o.rate_hz;
  j["error_model"] = std::string(sim::toString(o.sensor.error_model));
  j["config"] = r.config;
  j["magnets"] = o.magnetic.dipoles.size();
  j["field_gradient_uT_per_m"] = o.magnetic.gradient_uT_per_m.norm() / std::sqrt(2.0);
  j["disturb_calibration"] = o.disturb_calibration;
  j["hinge_constraints"] = o.hinge_constraints;
  j["nodes_fitted"] = r.driven.count();
  j["scored_segments"] = r.scored_segments;
  j["scored_joints"] = r.scored_joints;
  j["scored_fingertips"] = r.scored_fingertips;
  j["scored_hands"] = r.scored_hands;
  j["root_scored"] = r.root_scored;
  j["undriven_max_deviation_deg"] = r.undriven_max_deviation_deg;
  j["scored_s"] = r.scored_s;
  j["frames"] = r.frames;
  j["heading_offset_deg"] = r.heading_offset_deg;
  j["heading_removed"] = o.remove_heading;
  nlohmann::ordered_json cal = nlohmann::ordered_json::array();
  for (const StepReport& s : r.calibration) cal.push_back({{"step", s.step}, {"ok", s.ok}, {"message", s.message}});
  j["calibration"] = cal;
  j["body_segment_rms_deg"] = r.body_segment_rms_deg;
  j["hand_segment_rms_deg"] = r.hand_segment_rms_deg;
  j["finger_segment_rms_deg"] = r.finger_segment_rms_deg;
  j["body_joint_rms_deg"] = r.body_joint_rms_deg;
  j["finger_joint_rms_deg"] = r.finger_joint_rms_deg;
  j["fingertip_rms_mm"] = r.fingertip_rms_mm;
  j["hand_rms_mm"] = r.hand_rms_mm;
  j["root_rms_mm"] = r.root_rms_mm;
  j["gesture_agreement"] = r.gesture_agreement;
  j["gesture_frames"] = r.gesture_frames;
  nlohmann::ordered_json segments = nlohmann::ordered_json::object();
  for (std::size_t n = 0; n < body::kNodeCount; ++n) {
    // Only the driven segments; a joint angle only where the parent is driven too.
    if (!r.driven.test(n)) continue;
    nlohmann::ordered_json seg = {{"orientation_rms_deg", r.segment_rms_deg[n]}};
    seg["joint_rms_deg"] = r.joint_scored[n] ? nlohmann::ordered_json(r.joint_rms_deg[n]) : nlohmann::ordered_json();
    segments[std::string(body::nodeName(body::nodeAt(n)))] = seg;
  }
  j["segments"] = segments;
  std::printf("%s\n", j.dump().c_str());
}

struct EvalSimCli {
  SimEvalOptions options;
  std::string seeds;         ///< --seeds A..B or A,B,C; empty: --seed alone
  std::string retarget_map;  ///< --retarget-map FILE
  FieldOptions field;        ///< --magnet, --field-gradient
  std::string hinges = "on";  ///< --hinges on|off
  std::string config = "full";
  std::string error_model = "default";
  bool keep_heading = false;
  bool json = false;
  bool check = false;
};

/// The accuracy targets (docs/body.md): each missed one, with its figure.
std::vector<std::string> missedTargets(const SimEvalReport& r) {
  std::vector<std::string> missed;
  char buf[96];
  if (!(r.body_segment_rms_deg <= 2.0)) {
    std::snprintf(buf, sizeof buf, "body segments %.2f deg RMS (target <= 2)", r.body_segment_rms_deg);
    missed.emplace_back(buf);
  }
  if (!(r.finger_joint_rms_deg <= 3.0)) {
    std::snprintf(buf, sizeof buf, "finger joints %.2f deg RMS (target <= 3)", r.finger_joint_rms_deg);
    missed.emplace_back(buf);
  }
  if (!(r.fingertip_rms_mm <= 10.0)) {
    std::snprintf(buf, sizeof buf, "fingertips %.1f mm RMS (target <= 10)", r.fingertip_rms_mm);
    missed.emplace_back(buf);
  }
  return missed;
}

/// The most runs one command makes (clips x seeds).
constexpr std::size_t kMaxSeeds = 1000;

/// "3", "1..3" or "1,2,5": the seeds, in the order given.
Result<std::vector<std::uint64_t>> parseSeeds(const std::string& text) {
  const auto bad = [&] {
    return makeError(ErrorCode::InvalidArgument,
                     "--seeds: '" + text + "' is not a seed list (A..B with A <= B, or A,B,C; at most " +
                         std::to_string(kMaxSeeds) + " seeds)");
  };
  auto number = [](std::string_view t) -> std::optional<std::uint64_t> {
    std::uint64_t v = 0;
    if (t.empty() || !std::all_of(t.begin(), t.end(), [](char c) { return c >= '0' && c <= '9'; })) {
      return std::nullopt;
    }
    const auto [end, ec] = std::from_chars(t.data(), t.data() + t.size(), v);
    if (ec != std::errc{} || end != t.data() + t.size()) return std::nullopt;
    return v;
  };
  std::vector<std::uint64_t> out;
  const std::string_view t(text);
  if (const auto dots = t.find(".."); dots != std::string_view::npos) {
    const auto a = number(t.substr(0, dots));
    const auto b = number(t.substr(dots + 2));
    if (!a || !b || *a > *b || *b - *a >= kMaxSeeds) return bad();
    for (std::uint64_t s = *a;; ++s) {
      out.push_back(s);
      if (s == *b) break;
    }
    return out;
  }
  std::size_t start = 0;
  while (start <= t.size()) {
    const auto comma = t.find(',', start);
    const auto v = number(t.substr(start, comma == std::string_view::npos ? std::string_view::npos : comma - start));
    if (!v) return bad();
    out.push_back(*v);
    if (out.size() > kMaxSeeds) return bad();
    if (comma == std::string_view::npos) break;
    start = comma + 1;
  }
  return out;
}

/// Every BVH file below `dir` (any depth; .bvh in any case), sorted by path.
std::vector<std::filesystem::path> clipsIn(const std::filesystem::path& dir, std::error_code& ec) {
  std::vector<std::filesystem::path> out;
  for (auto it = std::filesystem::recursive_directory_iterator(dir, ec);
       !ec && it != std::filesystem::recursive_directory_iterator(); it.increment(ec)) {
    std::string ext = it->path().extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(), [](char c) { return static_cast<char>(std::tolower(c)); });
    std::error_code file_ec;
    if (ext == ".bvh" && it->is_regular_file(file_ec)) out.push_back(it->path());
  }
  std::sort(out.begin(), out.end());
  return out;
}

/// One table row's figures: "not scored" where the line has nothing.
std::string figures(const SimEvalReport& r) {
  std::size_t hands = 0, fingers = 0;
  for (std::size_t n = 0; n < body::kNodeCount; ++n) {
    const body::NodeId node = body::nodeAt(n);
    if (r.driven.test(n) && body::kindOf(node) == body::SegmentKind::Hand) ++hands;
    if (r.joint_scored[n] && body::kindOf(node) == body::SegmentKind::Phalanx) ++fingers;
  }
  char buf[160];
  auto cell = [&](bool scored, double v, int decimals) {
    char c[32];
    if (scored) {
      std::snprintf(c, sizeof c, "%*.*f", 13, decimals, v);
    } else {
      std::snprintf(c, sizeof c, "%13s", "-");
    }
    return std::string(c);
  };
  std::snprintf(buf, sizeof buf, "%s%s%s%s", cell(r.scored_segments > 0, r.body_segment_rms_deg, 2).c_str(),
                cell(hands > 0, r.hand_segment_rms_deg, 2).c_str(), cell(fingers > 0, r.finger_joint_rms_deg, 2).c_str(),
                cell(r.scored_fingertips > 0, r.fingertip_rms_mm, 1).c_str());
  return buf;
}

constexpr const char* kTableHeader = "       body deg     hand deg   finger deg  fingertip mm";

/// --motion DIR and/or several seeds: every clip with every seed, a table per clip (RMS errors: body segments,
/// backs of the hands, finger joints, fingertips), then one line per clip (means over the seeds).
int runEvalSimBatch(AppContext& ctx, const EvalSimCli& cli, const SimEvalOptions& base,
                    const std::vector<std::uint64_t>& seeds) {
  const std::filesystem::path motion(base.motion);
  std::vector<std::filesystem::path> clips;
  std::error_code ec;
  const bool folder = !base.motion.starts_with("builtin:") && std::filesystem::is_directory(motion, ec);
  if (folder) {
    clips = clipsIn(motion, ec);
    if (ec) {
      std::fprintf(stderr, "imucap eval sim: cannot read the folder '%s': %s\n", base.motion.c_str(),
                   ec.message().c_str());
      return kExitFailure;
    }
    if (clips.empty()) {
      std::fprintf(stderr, "imucap eval sim: no .bvh file in the folder '%s'\n", base.motion.c_str());
      return kExitUsage;
    }
  } else {
    clips.push_back(motion);
  }
  if (!cli.json) {
    std::printf("imucap eval sim: %zu clip(s) x %zu seed(s), %u Hz, error model %s, configuration %s, %.1f s "
                "scored each; RMS errors\n",
                clips.size(), seeds.size(), base.rate_hz, std::string(sim::toString(base.sensor.error_model)).c_str(),
                cli.config.c_str(), base.duration_s);
  }
  struct Summary {
    std::string name;
    std::string error;
    std::vector<SimEvalReport> runs;
  };
  std::vector<Summary> summary;
  bool failed = false;
  bool missed = false;
  for (const auto& clip : clips) {
    if (ctx.stop_requested.load()) break;
    Summary s;
    s.name = folder ? std::filesystem::relative(clip, motion, ec).generic_string() : clip.string();
    if (!cli.json) std::printf("\n%s\n  seed%s\n", s.name.c_str(), kTableHeader);
    for (const std::uint64_t seed : seeds) {
      if (ctx.stop_requested.load()) break;
      SimEvalOptions o = base;
      o.motion = clip.string();
      o.seed = seed;
      auto report = runSimEval(o);
      if (!report) {
        s.error = report.error().message;
        failed = true;
        if (!cli.json) std::printf("  error: %s\n", s.error.c_str());
        if (cli.json) std::printf("{\"motion\":%s,\"error\":%s}\n", nlohmann::json(o.motion).dump().c_str(),
                                  nlohmann::json(s.error).dump().c_str());
        break;  // the clip's other seeds would fail the same way
      }
      for (const StepReport& step : report->calibration) failed = failed || !step.ok;
      if (cli.check && !missedTargets(*report).empty()) {
        missed = true;
        for (const std::string& m : missedTargets(*report)) {
          std::fprintf(stderr, "imucap eval sim: %s seed %llu: target missed: %s\n", s.name.c_str(),
                       static_cast<unsigned long long>(seed), m.c_str());
        }
      }
      if (cli.json) {
        printJson(*report, o);
      } else {
        std::printf("  %4llu%s\n", static_cast<unsigned long long>(seed), figures(*report).c_str());
      }
      std::fflush(stdout);
      s.runs.push_back(std::move(*report));
    }
    if (!s.runs.empty() && !cli.json) {
      SimEvalReport mean = s.runs.front();
      const double k = 1.0 / static_cast<double>(s.runs.size());
      mean.body_segment_rms_deg = mean.hand_segment_rms_deg = mean.finger_joint_rms_deg = mean.fingertip_rms_mm = 0;
      for (const auto& r : s.runs) {
        mean.body_segment_rms_deg += k * r.body_segment_rms_deg;
        mean.hand_segment_rms_deg += k * r.hand_segment_rms_deg;
        mean.finger_joint_rms_deg += k * r.finger_joint_rms_deg;
        mean.fingertip_rms_mm += k * r.fingertip_rms_mm;
      }
      s.runs.assign(1, mean);
      std::printf("  mean%s\n", figures(mean).c_str());
      std::fflush(stdout);
    }
    summary.push_back(std::move(s));
  }
  if (!cli.json && clips.size() > 1) {
    std::size_t width = 4;
    for (const auto& s : summary) width = std::max(width, s.name.size());
    std::printf("\nmeans over the seeds\n%-*s%s\n", static_cast<int>(width), "clip", kTableHeader);
    for (const auto& s : summary) {
      if (!s.error.empty() || s.runs.empty()) {
        std::printf("%-*s  %s\n", static_cast<int>(width), s.name.c_str(), s.error.empty() ? "stopped" : "error");
      } else {
        std::printf("%-*s%s\n", static_cast<int>(width), s.name.c_str(), figures(s.runs.front()).c_str());
      }
    }
  }
  if (ctx.stop_requested.load()) return kExitFailure;
  return failed || missed ? kExitFailure : kExitOk;
}

int runEvalSim(AppContext& ctx, const EvalSimCli& cli) {
  SimEvalOptions o = cli.options;
  o.sensor.error_model = cli.error_model == "off" ? sim::ErrorModel::Off : sim::ErrorModel::Default;
  o.remove_heading = !cli.keep_heading;
  auto nodes = body::parseSuitConfiguration(cli.config);
  if (!nodes) {
    std::fprintf(stderr, "imucap eval sim: --config: %s\n", nodes.error().message.c_str());
    return kExitUsage;
  }
  o.nodes = *nodes;
  o.config = cli.config;
  o.stop = &ctx.stop_requested;
  auto map = readRetargetMap(cli.retarget_map, o.motion);
  if (!map) {
    std::fprintf(stderr, "imucap eval sim: %s\n", map.error().message.c_str());
    return map.error().code == ErrorCode::Io ? kExitFailure : kExitUsage;
  }
  o.retarget_map = *map;
  applyFieldOptions(cli.field, o.magnetic);
  o.hinge_constraints = cli.hinges == "on";
  if (!disturbsField(cli.field) && o.disturb_calibration) {
    std::fprintf(stderr, "imucap eval sim: --disturb-calibration needs --magnet or --field-gradient\n");
    return kExitUsage;
  }
  std::vector<std::uint64_t> seeds{o.seed};
  if (!cli.seeds.empty()) {
    auto parsed = parseSeeds(cli.seeds);
    if (!parsed) {
      std::fprintf(stderr, "imucap eval sim: %s\n", parsed.error().message.c_str());
      return kExitUsage;
    }
    seeds = *parsed;
  }
  std::error_code ec;
  if (seeds.size() > 1 || (!o.motion.starts_with("builtin:") && std::filesystem::is_directory(o.motion, ec))) {
    return runEvalSimBatch(ctx, cli, o, seeds);
  }
  o.seed = seeds.front();
  auto report = runSimEval(o);
  if (!report) {
    std::fprintf(stderr, "imucap eval sim: %s\n", report.error().message.c_str());
    return report.error().code == ErrorCode::Io ? kExitFailure : kExitUsage;
  }
  if (cli.json) {
    printJson(*report, o);
  } else {
    printText(*report, o);
  }
  for (const StepReport& s : report->calibration) {
    if (!s.ok) return kExitFailure;
  }
  if (cli.check) {
    const std::vector<std::string> missed = missedTargets(*report);
    for (const std::string& m : missed) std::fprintf(stderr, "imucap eval sim: target missed: %s\n", m.c_str());
    if (!missed.empty()) return kExitFailure;
  }
  return kExitOk;
}

}  // namespace

void addEvalSimCommand(CLI::App& app, AppContext& ctx) {
  CLI::App* eval = nullptr;
  for (auto* sub : app.get_subcommands([](CLI::App*) { return true; })) {
    if (sub->get_name() == "eval") eval = sub;
  }
  if (eval == nullptr) eval = app.add_subcommand("eval", "Evaluations");
  auto cli = std::make_shared<EvalSimCli>();
  auto* cmd = eval->add_subcommand(
      "sim", "The simulated suit through the solver (calibration routine first: gyro still, mag moves, T-pose), "
             "scored against the ground truth: RMS orientation and joint angle errors, fingertip and hand positions");
  cmd->add_option("--motion", cli->options.motion,
                  "FILE.bvh, builtin:NAME (a clip gets the calibration routine in front) or a FOLDER: every .bvh "
                  "below it, a table per clip")
      ->capture_default_str();
  cmd->add_option("--retarget-map", cli->retarget_map, kRetargetMapHelp);
  cmd->add_option("--seeds", cli->seeds,
                  "Several seeds, A..B or A,B,C (instead of --seed): a table per clip, a row per seed and their mean");
  cmd->add_option("--seed", cli->options.seed, "Seed of the mountings, sensor errors and noise")
      ->capture_default_str()
      ->check(anyUnsigned<std::uint64_t>());
  cmd->add_option("--duration", cli->options.duration_s, "Scored seconds after the calibration routine")
      ->capture_default_str()
      ->check(numberIn(1.0, 3600.0));
  cmd->add_option("--height", cli->options.height_m, "Performer height, metres")
      ->capture_default_str()
      ->check(numberIn(0.5, 2.5));
  cmd->add_option("--rate", cli->options.rate_hz, "Sample rate, Hz")
      ->capture_default_str()
      ->check(CLI::IsMember({100, 200, 400, 500, 1000}));
  cmd->add_option("--error-model", cli->error_model, "Sensor errors: default (ICM-20948 datasheet figures) or off")
      ->capture_default_str()
      ->check(CLI::IsMember({"default", "off"}));
  cmd->add_option("--config", cli->config,
                  "Suit configuration: full, upper, lower, hands, left-hand, right-hand, or a comma-separated list "
                  "of node names; only those channels are present and only the segments they drive are scored")
      ->capture_default_str();
  addFieldOptions(cmd, cli->field);
  cmd->add_flag("--disturb-calibration", cli->options.disturb_calibration,
                "The --magnet and --field-gradient disturbances act during the calibration routine too (by default "
                "they start with the motion after it: the suit was calibrated in a clean spot)");
  cmd->add_option("--hinges", cli->hinges,
                  "The solver's hinge constraints (knees, fingers' middle and end joints keep their axes aligned "
                  "whatever the magnetometers say): on, or off to compare")
      ->capture_default_str()
      ->check(CLI::IsMember({"on", "off"}));
  cmd->add_flag("--keep-heading", cli->keep_heading, "Do not remove the global heading offset before scoring");
  cmd->add_flag("--json", cli->json, "One JSON object instead of the table");
  cmd->add_flag("--check", cli->check,
                "Exit with 1 when an accuracy target is missed (body segments <= 2 deg, finger joints <= 3 deg, "
                "fingertips <= 10 mm RMS), naming it");
  cmd->callback([&ctx, cli] { ctx.action = [&ctx, cli] { return runEvalSim(ctx, *cli); }; });
}

}  // namespace imucap::app
