// imucap export: a recording re-solved and written as BVH, glTF and/or CSV (docs/recording.md), and which segments
// their sensors drove.

#include "app_context.hpp"
#include "progress_bar.hpp"
#include "recording_report.hpp"

#include "imucap/body/configuration.hpp"
#include "imucap/runtime/export.hpp"
#include "imucap/runtime/output_file.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>
#include <string_view>

namespace imucap::app {
namespace {

namespace fs = std::filesystem;

struct ExportOptions {
  std::string recording;
  std::string bvh;
  std::string csv;
  std::string gltf;
  double fps = 60.0;
  bool no_fingers = false;
  bool driven_only = false;
  bool skin = false;
  bool force = false;
};

std::string nodeList(const body::NodeMask& nodes) {
  std::string out;
  for (std::size_t n = 0; n < body::kNodeCount; ++n) {
    if (nodes.test(n)) out += (out.empty() ? "" : ", ") + std::string(body::nodeName(body::nodeAt(n)));
  }
  return out.empty() ? "none" : out;
}

/// On stdout: which segments their sensors drove, which followed the undriven rule (docs/body.md), which hands a
/// tracker placed, and, for a BVH, which segments were left out.
void printDriven(const runtime::ExportSummary& summary, const std::string* bvh_out) {
  const std::uint64_t frames = summary.replay.frames;
  body::NodeMask always;
  body::NodeMask never;
  std::string partly;
  std::string tracked;
  for (std::size_t n = 0; n < body::kNodeCount; ++n) {
    const std::uint64_t driven = summary.driven_frames[n];
    const std::string name(body::nodeName(body::nodeAt(n)));
    if (driven == frames && frames > 0) {
      always.set(n);
    } else if (driven == 0) {
      never.set(n);
    } else {
      partly += fmt::format("{}{} ({:.1f} % of the frames)", partly.empty() ? "" : ", ", name,
                            100.0 * static_cast<double>(driven) / static_cast<double>(frames));
    }
    if (summary.tracked_frames[n] > 0) {
      tracked += fmt::format("{}{} ({:.1f} % of the frames)", tracked.empty() ? "" : ", ", name,
                             100.0 * static_cast<double>(summary.tracked_frames[n]) / static_cast<double>(frames));
    }
  }
  // A named configuration is said by its name; any other set is listed.
  const auto* named = std::find_if(body::kSuitConfigurations.begin(), body::kSuitConfigurations.end(),
                                   [&](body::SuitConfiguration c) { return body::nodesOf(c) == always; });
  if (named != body::kSuitConfigurations.end()) {
    std::printf("driven by their sensors: %zu segments, the '%s' configuration (docs/body.md)\n", always.count(),
                std::string(body::toString(*named)).c_str());
  } else {
    std::printf("driven by their sensors (%zu): %s\n", always.count(), nodeList(always).c_str());
  }
  if (!partly.empty()) std::printf("driven in part of the frames: %s\n", partly.c_str());
  std::printf("followed the undriven rule (%zu): %s\n", never.count(), nodeList(never).c_str());
  if (!tracked.empty()) std::printf("placed by a tracker pose: %s\n", tracked.c_str());
  if (bvh_out != nullptr) {
    const body::NodeMask left_out = ~summary.exported & body::allNodesMask();
    std::printf("%s: %zu joints written, %zu segments left out: %s\n", bvh_out->c_str(), summary.exported.count(),
                left_out.count(), nodeList(left_out).c_str());
    if (summary.hand_positions) {
      std::printf("%s: the hands have position channels (placed apart from their arms in some frames)\n",
                  bvh_out->c_str());
    }
  }
}

int runExport(AppContext& ctx, const ExportOptions& o) {
  const char* cmd = "imucap export";
  if (o.bvh.empty() && o.csv.empty() && o.gltf.empty()) {
    std::fprintf(stderr, "%s: nothing to do: give --bvh OUT.bvh, --gltf OUT.glb (or .gltf) and/or --csv OUT.csv\n",
                 cmd);
    return kExitUsage;
  }
  if (o.skin && o.gltf.empty()) {
    std::fprintf(stderr, "%s: --skin adds a figure to the glTF file: give --gltf OUT.glb\n", cmd);
    return kExitUsage;
  }
  if (!o.gltf.empty()) {
    const std::string ending = fs::path(o.gltf).extension().string();
    if (ending != ".glb" && ending != ".gltf") {
      std::fprintf(stderr, "%s: --gltf %s: the name ends in .glb (binary) or .gltf (JSON, buffer embedded)\n", cmd,
                   o.gltf.c_str());
      return kExitUsage;
    }
  }
  if (!fs::exists(o.recording)) {
    std::fprintf(stderr, "%s: recording %s not found\n", cmd, o.recording.c_str());
    return kExitFailure;
  }
  // Refuse an output that is the recording itself (also through a link), one file named twice, and existing
  // outputs without --force, before any work. Outputs are replaced only once written in full (output_file.hpp).
  const std::array<const std::string*, 3> outputs{&o.bvh, &o.gltf, &o.csv};
  for (const std::string* out : outputs) {
    if (!out->empty() && runtime::sameFile(o.recording, *out)) {
      std::fprintf(stderr, "%s: %s is the recording itself; it is never changed (give another output file)\n", cmd,
                   out->c_str());
      return kExitUsage;
    }
  }
  const auto samePath = [](const fs::path& a, const fs::path& b) {
    std::error_code ea;
    std::error_code eb;
    const fs::path ca = fs::weakly_canonical(a, ea);
    const fs::path cb = fs::weakly_canonical(b, eb);
    return ea || eb ? a == b : ca == cb;
  };
  const std::array<const char*, 3> option_names{"--bvh", "--gltf", "--csv"};
  for (std::size_t i = 0; i < outputs.size(); ++i) {
    for (std::size_t j = i + 1; j < outputs.size(); ++j) {
      const std::string& a = *outputs[i];
      const std::string& b = *outputs[j];
      if (!a.empty() && !b.empty() && (samePath(a, b) || runtime::sameFile(a, b))) {
        std::fprintf(stderr, "%s: %s and %s name the same file %s\n", cmd, option_names[i], option_names[j],
                     a.c_str());
        return kExitUsage;
      }
    }
  }
  for (const std::string* out : outputs) {
    if (!out->empty() && fs::exists(*out) && !o.force) {
      std::fprintf(stderr, "%s: %s already exists (use --force to replace it)\n", cmd, out->c_str());
      return kExitFailure;
    }
  }
  struct Job {
    const char* kind;
    const std::string* out;
  };
  bool reported = false;
  bool incomplete = false;  // a damaged recording: the outputs hold its intact blocks
  for (const Job job : {Job{"BVH", &o.bvh}, Job{"glTF", &o.gltf}, Job{"CSV", &o.csv}}) {
    if (job.out->empty()) continue;
    ProgressBar bar(fmt::format("{}: {}", cmd, *job.out));
    runtime::ExportParams params;
    params.bvh_fps = o.fps;
    params.include_fingers = !o.no_fingers;
    params.driven_only = o.driven_only;
    params.gltf_skin_mesh = o.skin;
    params.overwrite = o.force;
    params.progress = [&bar](double f) { bar.update(f); };
    params.cancel = &ctx.stop_requested;
    const std::string_view kind(job.kind);
    auto summary = kind == "BVH"    ? runtime::exportBvh(o.recording, *job.out, params, ctx.clock)
                   : kind == "glTF" ? runtime::exportGltf(o.recording, *job.out, params, ctx.clock)
                                    : runtime::exportCsv(o.recording, *job.out, params, ctx.clock);
    bar.finish();
    if (!summary) {
      std::fprintf(stderr, "%s: %s\n", cmd, summary.error().describe().c_str());
      return kExitFailure;
    }
    if (!incomplete) incomplete = reportDamage(cmd, o.recording, summary->replay);
    if (kind != "CSV") {
      std::fprintf(stderr, "%s: %s: %llu frames at %g fps (%.2f s, from %llu solved frames), %s\n", cmd,
                   job.out->c_str(), static_cast<unsigned long long>(summary->rows), o.fps,
                   static_cast<double>(summary->rows) / o.fps,
                   static_cast<unsigned long long>(summary->replay.frames), megabytes(summary->bytes).c_str());
    } else {
      std::fprintf(stderr, "%s: %s: %llu rows, %s\n", cmd, job.out->c_str(),
                   static_cast<unsigned long long>(summary->rows), megabytes(summary->bytes).c_str());
    }
    if (kind == "glTF") {
      std::printf("%s: %zu joints%s, driven marks in the nodes' extras (docs/recording.md)\n", job.out->c_str(),
                  summary->exported.count(), o.skin ? " and a skinned figure" : "");
    }
    const bool is_bvh = kind == "BVH";
    if (!reported || is_bvh) printDriven(*summary, is_bvh ? job.out : nullptr);
    reported = true;
  }
  return incomplete ? kExitFailure : kExitOk;
}

}  // namespace

void addExportCommand(CLI::App& app, AppContext& ctx) {
  auto exp = std::make_shared<ExportOptions>();
  auto* exportCmd = app.add_subcommand("export", "Export a recording to BVH, glTF and/or CSV (re-solved)");
  exportCmd->add_option("REC", exp->recording, "The recording")->required();
  exportCmd->add_option("--bvh", exp->bvh, "Write a BVH file (Y up, centimetres, T-pose rest, root motion)");
  exportCmd->add_option("--gltf", exp->gltf,
                        "Write a glTF 2.0 file: OUT.glb binary, OUT.gltf JSON with the buffer embedded (47 joints, "
                        "Y up, metres, T-pose rest, root motion)");
  exportCmd->add_option("--csv", exp->csv, "Write a CSV file (one row per solved frame, docs/recording.md)");
  exportCmd->add_option("--fps", exp->fps, "BVH and glTF frame rate, resampled from the sensor rate")
      ->check(numberIn(1.0, 1000.0))
      ->capture_default_str();
  exportCmd->add_flag("--no-fingers", exp->no_fingers, "BVH: end the hands in an End Site, no finger joints");
  exportCmd->add_flag("--driven-only", exp->driven_only,
                      "BVH: leave out the subtrees without a driven segment (e.g. the legs of an upper-body suit)");
  exportCmd->add_flag("--skin", exp->skin, "glTF: add a simple skinned figure (one box per segment)");
  exportCmd->add_flag("--force", exp->force, "Replace existing output files");
  exportCmd->callback([&ctx, exp] { ctx.action = [&ctx, exp] { return runExport(ctx, *exp); }; });
}

}  // namespace imucap::app
