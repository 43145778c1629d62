// imucap gesture train / classify, imucap eval gestures.

#include "app_context.hpp"

#include "imucap/interact/evaluation.hpp"

#include <nlohmann/json.hpp>

#include <cstdio>
#include <fstream>
#include <sstream>

namespace imucap::app {
namespace {

Result<std::string> readFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return makeError(ErrorCode::NotFound, "cannot open '" + path + "'");
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

Result<interact::GestureModel> loadModel(const std::string& path) {
  if (path.empty()) return interact::defaultGestureModel();
  auto text = readFile(path);
  if (!text) return std::move(text).error();
  return interact::GestureModel::fromJson(*text);
}

struct GestureOptions {
  std::string samples;
  std::string out;
  bool sim = false;
  std::string file;
  std::string templates;
  std::string method;
  bool json = false;
};

int train(const GestureOptions& o) {
  std::vector<interact::LabelledFeatures> samples;
  if (o.sim) samples = interact::labelledFeatures(interact::samplePopulation(interact::trainingPopulation()));
  if (!o.samples.empty()) {
    auto text = readFile(o.samples);
    if (!text) return std::fprintf(stderr, "imucap: %s\n", text.error().message.c_str()), kExitFailure;
    auto poses = interact::parseOpenXrPoses(*text);
    if (!poses) return std::fprintf(stderr, "imucap: %s: %s\n", o.samples.c_str(), poses.error().message.c_str()), kExitFailure;
    for (std::size_t i = 0; i < poses->hands.size(); ++i) {
      if (poses->labels[i].empty())
        return std::fprintf(stderr, "imucap: %s: pose %zu has no \"label\"\n", o.samples.c_str(), i), kExitFailure;
      samples.push_back({poses->labels[i], interact::computeFeatures(poses->hands[i])});
    }
  }
  if (samples.empty()) return std::fprintf(stderr, "imucap: give SAMPLES or --sim\n"), kExitUsage;
  auto model = interact::trainModel(samples);
  if (!model) return std::fprintf(stderr, "imucap: %s\n", model.error().message.c_str()), kExitFailure;
  std::ofstream(o.out) << model->toJson() << "\n";
  std::printf("%zu samples, %zu gestures; validation accuracy template %.2f%%, gaussian %.2f%%; default %s; wrote %s\n",
              samples.size(), model->gaussian.classes.size(), 100 * model->validation_accuracy_template,
              100 * model->validation_accuracy_gaussian, std::string(toString(model->default_method)).c_str(),
              o.out.c_str());
  return kExitOk;
}

int classify(const GestureOptions& o) {
  auto model = loadModel(o.templates);
  if (!model) return std::fprintf(stderr, "imucap: %s\n", model.error().message.c_str()), kExitFailure;
  if (o.method == "template") model->default_method = interact::ClassifierMethod::Template;
  if (o.method == "gaussian") model->default_method = interact::ClassifierMethod::Gaussian;
  auto text = readFile(o.file);
  if (!text) return std::fprintf(stderr, "imucap: %s\n", text.error().message.c_str()), kExitFailure;
  auto poses = interact::parseOpenXrPoses(*text);
  if (!poses) return std::fprintf(stderr, "imucap: %s: %s\n", o.file.c_str(), poses.error().message.c_str()), kExitFailure;
  const auto& c = model->active();
  for (std::size_t i = 0; i < poses->hands.size(); ++i) {
    const auto r = c.classify(interact::computeFeatures(poses->hands[i]));
    nlohmann::json line{{"pose", i},
                        {"side", poses->hands[i].side == body::Side::Left ? "left" : "right"},
                        {"label", c.label(r.index)},
                        {"score", r.score},
                        {"method", interact::toString(c.method)}};
    std::printf("%s\n", line.dump().c_str());
  }
  return kExitOk;
}

}  // namespace

void addInteractCommands(CLI::App& app, AppContext& ctx) {
  auto opts = std::make_shared<GestureOptions>();
  auto* gesture = app.add_subcommand("gesture", "Hand gestures: train templates, classify OpenXR hand poses");
  gesture->require_subcommand(1);
  auto* tr = gesture->add_subcommand("train", "Train gesture templates from labelled OpenXR poses and/or the "
                                              "simulated population");
  tr->add_option("SAMPLES", opts->samples, "JSON [{\"side\", \"joints\": 26 x [x,y,z], \"label\"}, ...]");
  tr->add_flag("--sim", opts->sim, "add the simulated training population (the default templates)");
  tr->add_option("--out", opts->out, "templates file to write")->required();
  tr->callback([&ctx, opts] { ctx.action = [opts] { return train(*opts); }; });
  auto* cl = gesture->add_subcommand("classify", "Classify hand poses (OpenXR 26-joint JSON); one JSON line each");
  cl->add_option("FILE", opts->file, "JSON [{\"side\": \"left\"|\"right\", \"joints\": [[x,y,z], ...]}, ...]")->required();
  cl->add_option("--templates", opts->templates, "templates file (default: the built-in templates)");
  cl->add_option("--method", opts->method, "template or gaussian (default: the file's default)")
      ->check(CLI::IsMember({"template", "gaussian"}));
  cl->callback([&ctx, opts] { ctx.action = [opts] { return classify(*opts); }; });

  CLI::App* eval = nullptr;
  for (auto* sub : app.get_subcommands([](CLI::App*) { return true; }))
    if (sub->get_name() == "eval") eval = sub;
  if (eval == nullptr) eval = app.add_subcommand("eval", "Evaluations on simulated data");
  auto* eg = eval->add_subcommand("gestures", "Gesture accuracy, onset delay and the cup scenario on a held-out "
                                              "simulated population");
  eg->add_flag("--json", opts->json, "one JSON object instead of the text report");
  eg->add_option("--templates", opts->templates, "templates file (default: the built-in templates)");
  eg->callback([&ctx, opts] {
    ctx.action = [opts] {
      auto model = loadModel(opts->templates);
      if (!model) return std::fprintf(stderr, "imucap: %s\n", model.error().message.c_str()), kExitFailure;
      const auto report = interact::evaluateGestures(*model);
      std::printf("%s\n", opts->json ? report.toJson().c_str() : report.toText().c_str());
      const bool ok = report.gaussian_method.accuracy >= 0.97 && report.temporal.late == 0 && report.cup.error_m < 0.02;
      return ok ? kExitOk : kExitFailure;
    };
  });
}

}  // namespace imucap::app
