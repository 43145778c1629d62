// imucap eval sim: the simulated suit through the solver, scored against the simulator's ground truth.

#include "app_context.hpp"
#include "sim_eval.hpp"

#include "imucap/body/topology.hpp"

#include <nlohmann/json.hpp>

#include <cstdio>
#include <memory>
#include <string>
#include <vector>

namespace imucap::app {
namespace {

void printText(const SimEvalReport& r, const SimEvalOptions& o) {
  std::printf("imucap eval sim: motion %s, seed %llu, %u Hz, error model %s, %.1f s scored (%zu frames)\n",
              r.motion.c_str(), static_cast<unsigned long long>(o.seed), o.rate_hz,
              std::string(sim::toString(o.sensor.error_model)).c_str(), r.scored_s, r.frames);
  for (const StepReport& s : r.calibration) {
    std::printf("  calibration %-5s %s: %s\n", s.step.c_str(), s.ok ? "done" : "FAILED", s.message.c_str());
  }
  std::printf("heading offset (truth - solved) %.2f deg%s\n", r.heading_offset_deg,
              o.remove_heading ? ", removed before scoring" : ", not removed");
  std::printf("\n%-24s %14s %16s\n", "segment", "orientation", "joint angle");
  for (std::size_t n = 0; n < body::kNodeCount; ++n) {
    std::printf("%-24s %10.2f deg %12.2f deg\n", std::string(body::nodeName(body::nodeAt(n))).c_str(),
                r.segment_rms_deg[n], r.joint_rms_deg[n]);
  }
  std::printf("\nRMS                          target\n");
  std::printf("body segments   %8.2f deg   <= 2 deg\n", r.body_segment_rms_deg);
  std::printf("hands           %8.2f deg\n", r.hand_segment_rms_deg);
  std::printf("phalanges       %8.2f deg\n", r.finger_segment_rms_deg);
  std::printf("body joints     %8.2f deg\n", r.body_joint_rms_deg);
  std::printf("finger joints   %8.2f deg   <= 3 deg\n", r.finger_joint_rms_deg);
  std::printf("fingertips      %8.1f mm    <= 10 mm (relative to the wrist)\n", r.fingertip_rms_mm);
  std::printf("hands           %8.1f mm    (wrist relative to the pelvis joint)\n", r.hand_rms_mm);
  std::printf("root            %8.1f mm    (pelvis joint in the world)\n", r.root_rms_mm);
  std::printf("gestures        %8.1f %%     of %zu held-gesture frames labelled as the truth\n",
              100.0 * r.gesture_agreement, r.gesture_frames);
}

void printJson(const SimEvalReport& r, const SimEvalOptions& o) {
  nlohmann::ordered_json j;
  j["motion"] = r.motion;
  j["seed"] = o.seed;
  j["rate_hz"] = o.rate_hz;
  j["error_model"] = std::string(sim::toString(o.sensor.error_model));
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
    segments[std::string(body::nodeName(body::nodeAt(n)))] = {{"orientation_rms_deg", r.segment_rms_deg[n]},
                                                              {"joint_rms_deg", r.joint_rms_deg[n]}};
  }
  j["segments"] = segments;
  std::printf("%s\n", j.dump().c_str());
}

struct EvalSimCli {
  SimEvalOptions options;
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

int runEvalSim(const EvalSimCli& cli) {
  SimEvalOptions o = cli.options;
  o.sensor.error_model = cli.error_model == "off" ? sim::ErrorModel::Off : sim::ErrorModel::Default;
  o.remove_heading = !cli.keep_heading;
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
  cmd->add_option("--motion", cli->options.motion, "FILE.bvh or builtin:NAME (a clip gets the calibration routine "
                                                   "in front)")
      ->capture_default_str();
  cmd->add_option("--seed", cli->options.seed, "Seed of the mountings, sensor errors and noise")->capture_default_str();
  cmd->add_option("--duration", cli->options.duration_s, "Scored seconds after the calibration routine")
      ->capture_default_str()
      ->check(CLI::Range(1.0, 3600.0));
  cmd->add_option("--height", cli->options.height_m, "Performer height, metres")
      ->capture_default_str()
      ->check(CLI::Range(0.5, 2.5));
  cmd->add_option("--rate", cli->options.rate_hz, "Sample rate, Hz")
      ->capture_default_str()
      ->check(CLI::IsMember({100, 200, 400, 500, 1000}));
  cmd->add_option("--error-model", cli->error_model, "Sensor errors: default (ICM-20948 datasheet figures) or off")
      ->capture_default_str()
      ->check(CLI::IsMember({"default", "off"}));
  cmd->add_flag("--keep-heading", cli->keep_heading, "Do not remove the global heading offset before scoring");
  cmd->add_flag("--json", cli->json, "One JSON object instead of the table");
  cmd->add_flag("--check", cli->check,
                "Exit with 1 when an accuracy target is missed (body segments <= 2 deg, finger joints <= 3 deg, "
                "fingertips <= 10 mm RMS), naming it");
  cmd->callback([&ctx, cli] { ctx.action = [cli] { return runEvalSim(*cli); }; });
}

}  // namespace imucap::app
