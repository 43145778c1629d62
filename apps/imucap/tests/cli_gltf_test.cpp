// `imucap export --gltf` through the built binary, checked by the tools animators use: a short recording of the
// simulated upper-body suit is exported, and the file passes the Khronos glTF validator with no error and no
// warning, imports into headless Blender with 47 bones, the take's frames and the BVH export's rotations, and
// loads in three.js's GLTFLoader in headless Chromium with 47 bones and the take's duration. Each check is skipped,
// with the reason, when its tool is absent; the CLI's own refusals run always.

#include "cli_fixture.hpp"

#include "imucap/body/bvh.hpp"
#include "imucap/body/bvh_export.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cstdlib>
#include <cstring>
#include <set>
#include <fstream>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

namespace imucap {
namespace {

using testing::ChildProcess;
using testing::freeUdpPort;
namespace fs = std::filesystem;

constexpr const char* kImucap = IMUCAP_CLI_PATH;
constexpr int kFps = 60;

std::string readBytes(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream out;
  out << in.rdbuf();
  return out.str();
}

/// The program's full path from PATH, or empty.
std::string findProgram(const std::string& name) {
  const char* path = std::getenv("PATH");
  std::istringstream dirs(path != nullptr ? path : "");
  std::string dir;
  while (std::getline(dirs, dir, ':')) {
    const fs::path candidate = fs::path(dir.empty() ? "." : dir) / name;
    if (::access(candidate.c_str(), X_OK) == 0) return candidate.string();
  }
  return {};
}

std::vector<std::string> leftovers(const fs::path& folder) {
  std::vector<std::string> out;
  for (const auto& entry : fs::directory_iterator(folder)) {
    const std::string name = entry.path().filename().string();
    if (name.find(".tmp-") != std::string::npos) out.push_back(name);
  }
  return out;
}

class CliGltf : public testing::CliFixture {
 protected:
  /// Records the simulated upper-body suit (idle motion, 100 Hz) for three seconds into rec_.
  void recordTake() {
    const std::uint16_t port = freeUdpPort();
    ChildProcess sim(kImucap,
                     {"sim", "--rate", "100", "--no-broadcast", "--discovery-port", std::to_string(port), "--id",
                      "0x1A2B3C4D", "--no-flash", "--motion", "builtin:idle", "--config", "upper"},
                     dir_, "sim");
    ASSERT_TRUE(sim.started());
    const Run r = imucap({"record", rec_.string(), "--device", "0x1A2B3C4D", "--discovery-port",
                          std::to_string(port), "--find-timeout", "30", "--duration", "3", "--json"},
                         "record");
    sim.terminate();
    ASSERT_EQ(r.code, 0) << r.err;
    ASSERT_TRUE(r.json.is_object()) << r.out;
    ASSERT_GT(r.json["frames_recorded"].get<std::uint64_t>(), 200u);
  }
  /// Exports rec_ at kFps with `outputs`.
  void exportTake(const std::vector<std::string>& outputs) {
    std::vector<std::string> args{"export", rec_.string(), "--fps", std::to_string(kFps)};
    args.insert(args.end(), outputs.begin(), outputs.end());
    const Run r = imucap(args, "export");
    ASSERT_EQ(r.code, 0) << r.err;
  }
  /// node, with web/'s packages installed (the viewer's build runs npm ci), or the reason to skip.
  std::optional<std::string> nodeOrSkipReason(std::string& node, const char* package) {
    node = findProgram("node");
    if (node.empty()) node = findProgram("nodejs");
    if (node.empty()) return "node is not installed (scripts/bootstrap installs it)";
    if (!fs::exists(fs::path(IMUCAP_WEB_DIR) / "node_modules" / package)) {
      return std::string("web/node_modules/") + package + " is missing (the viewer's build runs npm ci in web/)";
    }
    return std::nullopt;
  }
  /// Runs `program args` to its end in the test's folder; its stdout.
  std::string run(const std::string& program, const std::vector<std::string>& args, const std::string& name,
                  int& code) {
    ChildProcess p(program, args, dir_, name);
    const auto ended = p.wait(std::chrono::seconds(120));
    code = ended ? *ended : -1;
    if (code != 0) ADD_FAILURE() << program << " exited " << code << ":\n" << p.err() << p.out();
    return p.out();
  }

  void SetUp() override {
    CliFixture::SetUp();
    rec_ = dir_ / "take.imucap";
  }

  fs::path rec_;
};

TEST_F(CliGltf, ExportRefusesABadNameAnEmptyRecordingAndAMissingFolderLeavingNothingBehind) {
  ASSERT_NO_FATAL_FAILURE(recordTake());
  const Run wrong = imucap({"export", rec_.string(), "--gltf", (dir_ / "take.fbx").string()}, "wrong");
  EXPECT_EQ(wrong.code, 2);
  EXPECT_NE(wrong.err.find("ends in .glb (binary) or .gltf"), std::string::npos) << wrong.err;
  const Run skin_alone = imucap({"export", rec_.string(), "--skin", "--bvh", (dir_ / "a.bvh").string()}, "skin");
  EXPECT_EQ(skin_alone.code, 2);
  EXPECT_NE(skin_alone.err.find("--skin adds a figure to the glTF file"), std::string::npos) << skin_alone.err;
  const Run twice = imucap(
      {"export", rec_.string(), "--gltf", (dir_ / "x.glb").string(), "--bvh", (dir_ / "." / "x.glb").string()},
      "twice");
  EXPECT_EQ(twice.code, 2);
  EXPECT_NE(twice.err.find("--bvh and --gltf name the same file"), std::string::npos) << twice.err;
  const Run nowhere = imucap({"export", rec_.string(), "--gltf", (dir_ / "missing" / "x.glb").string()}, "nowhere");
  EXPECT_EQ(nowhere.code, 1);
  EXPECT_NE(nowhere.err.find("cannot create"), std::string::npos) << nowhere.err;

  // A recording without frames (its settings block only) over an existing output with --force: kept as it was.
  const fs::path glb = dir_ / "old.glb";
  std::ofstream(glb, std::ios::binary) << "an older export\n";
  const std::string rec = readBytes(rec_);
  std::uint32_t first_block = 0;
  std::memcpy(&first_block, rec.data() + 32 + 8, 4);
  std::ofstream(dir_ / "empty.imucap", std::ios::binary) << rec.substr(0, 32 + 24 + first_block);
  const Run empty = imucap({"export", (dir_ / "empty.imucap").string(), "--gltf", glb.string(), "--force"}, "empty");
  EXPECT_EQ(empty.code, 1);
  EXPECT_NE(empty.err.find("no frame to export"), std::string::npos) << empty.err;
  EXPECT_EQ(readBytes(glb), "an older export\n");
  EXPECT_FALSE(fs::exists(dir_ / "x.glb"));
  EXPECT_EQ(leftovers(dir_), std::vector<std::string>{});
}

// The Khronos validator: no error and no warning. Its one info on the file without the figure is UNUSED_OBJECT
// for the skin (no mesh uses it; it is there so that importers build an armature); the file with the figure has
// none.
TEST_F(CliGltf, TheKhronosValidatorFindsNoErrorAndNoWarning) {
  std::string node;
  if (const auto reason = nodeOrSkipReason(node, "gltf-validator")) GTEST_SKIP() << *reason;
  ASSERT_NO_FATAL_FAILURE(recordTake());
  ASSERT_NO_FATAL_FAILURE(exportTake({"--gltf", (dir_ / "take.glb").string()}));
  const Run skinned = imucap({"export", rec_.string(), "--gltf", (dir_ / "take.gltf").string(), "--skin"}, "skin");
  ASSERT_EQ(skinned.code, 0) << skinned.err;
  int code = 0;
  const std::string out = run(node,
                              {std::string(IMUCAP_WEB_DIR) + "/test/gltf_validate.mjs", (dir_ / "take.glb").string(),
                               (dir_ / "take.gltf").string()},
                              "validate", code);
  ASSERT_EQ(code, 0);
  const auto report = nlohmann::json::parse(out, nullptr, false);
  ASSERT_TRUE(report.is_object()) << out;
  for (const char* file : {"take.glb", "take.gltf"}) {
    const auto& r = report.at((dir_ / file).string());
    EXPECT_EQ(r["errors"], 0) << file << ": " << r.dump(1);
    EXPECT_EQ(r["warnings"], 0) << file << ": " << r.dump(1);
    EXPECT_EQ(r["animations"], 1) << file;
    for (const auto& m : r["messages"]) {
      const bool unused_skin = m["code"] == "UNUSED_OBJECT" && m["pointer"] == "/skins/0";
      EXPECT_TRUE(std::string(file) == "take.glb" && unused_skin) << file << ": " << m.dump();
    }
  }
}

/// The BVH export's global rotations (glTF axes: the BVH's Y-up frame) and root positions (metres) per frame.
struct BvhTake {
  body::BvhClip clip;
  std::vector<std::vector<Quat>> rotation;
  std::vector<Vec3> root_m;
};

BvhTake readBvh(const fs::path& path, const std::vector<int>& frames) {
  BvhTake take;
  auto clip = body::parseBvh(readBytes(path));
  EXPECT_TRUE(clip) << clip.error().describe();
  if (!clip) return take;
  take.clip = *clip;
  for (const int f : frames) {
    std::vector<Quat> rotation;
    std::vector<Vec3> position;
    body::globalPose(take.clip, body::decodeFrame(take.clip, static_cast<std::size_t>(f)), rotation, position);
    take.rotation.push_back(rotation);
    take.root_m.push_back(position[0] / 100.0);
  }
  return take;
}

// Blender imports the skeleton as one armature of 47 bones in our hierarchy with the partial suit's marks, the
// take's frames as keyframes, and at sampled frames every bone's world rotation (relative to its rest) equals the
// BVH export's global rotation of that joint within 0.05 deg, the hips within 0.1 mm of the BVH root.
TEST_F(CliGltf, BlenderImportsTheJointsTheFramesAndTheRotationsOfTheBvhExport) {
  const std::string blender = findProgram("blender");
  if (blender.empty()) GTEST_SKIP() << "Blender is not installed (Debian's 'blender'; scripts/bootstrap installs it)";
  ASSERT_NO_FATAL_FAILURE(recordTake());
  ASSERT_NO_FATAL_FAILURE(exportTake({"--gltf", (dir_ / "take.glb").string(), "--bvh", (dir_ / "take.bvh").string()}));
  const auto probe = body::parseBvh(readBytes(dir_ / "take.bvh"));
  ASSERT_TRUE(probe);
  const int frames = static_cast<int>(probe->frame_count);
  ASSERT_GT(frames, 150);
  const std::vector<int> sampled{0, frames / 3, 2 * frames / 3, frames - 1};
  std::string list;
  for (const int f : sampled) list += (list.empty() ? "" : ",") + std::to_string(f);
  int code = 0;
  run(blender,
      {"-b", "--factory-startup", "--python-exit-code", "1", "--python", IMUCAP_GLTF_BLENDER_SCRIPT, "--",
       (dir_ / "take.glb").string(), (dir_ / "blender.json").string(), std::to_string(kFps), list},
      "blender", code);
  ASSERT_EQ(code, 0);
  const auto report = nlohmann::json::parse(readBytes(dir_ / "blender.json"), nullptr, false);
  ASSERT_TRUE(report.is_object());
  EXPECT_EQ(report["armatures"], 1);
  ASSERT_EQ(report["bones"].size(), body::kNodeCount);
  for (const auto& bone : report["bones"]) {
    const auto joint = probe->findJoint(bone["name"].get<std::string>());
    ASSERT_TRUE(joint) << bone["name"];
    const auto& parent = probe->joints[*joint].parent;
    if (parent) {
      EXPECT_EQ(bone["parent"], probe->joints[*parent].name) << bone["name"];
    } else {
      EXPECT_TRUE(bone["parent"].is_null());
    }
    const std::string name = bone["name"];
    const bool leg = name.find("UpLeg") != std::string::npos || name.find("Leg") != std::string::npos ||
                     name.find("Foot") != std::string::npos;
    EXPECT_EQ(bone["driven"], !leg) << name << ": the upper-body suit drives everything but the legs";
  }
  EXPECT_EQ(report["keyframes"], frames);
  EXPECT_EQ(report["frame_range"][0], 0.0);
  EXPECT_EQ(report["frame_range"][1], static_cast<double>(frames - 1));

  const BvhTake bvh = readBvh(dir_ / "take.bvh", sampled);
  double worst_deg = 0.0;
  for (std::size_t i = 0; i < sampled.size(); ++i) {
    const auto& at = report["frames"][std::to_string(sampled[i])];
    for (std::size_t j = 0; j < bvh.clip.joints.size(); ++j) {
      const auto& q = at["rotations"][bvh.clip.joints[j].name];
      const Quat blender_q(q[0].get<double>(), q[1].get<double>(), q[2].get<double>(), q[3].get<double>());
      const double deg = blender_q.angleTo(bvh.rotation[i][j]) * kDegPerRad;
      worst_deg = std::max(worst_deg, deg);
      EXPECT_LT(deg, 0.05) << "frame " << sampled[i] << ", " << bvh.clip.joints[j].name;
    }
    for (std::size_t c = 0; c < 3; ++c) {
      EXPECT_NEAR(at["hips_head"][c].get<double>(), bvh.root_m[i][static_cast<Eigen::Index>(c)], 1e-4)
          << "frame " << sampled[i];
    }
  }
  std::printf("Blender against the BVH export: worst bone rotation difference %.6f deg over %zu frames\n", worst_deg,
              sampled.size());
}

// three.js's GLTFLoader in headless Chromium: 47 bones, the figure skinned to them, one clip whose every track has
// the take's frames and whose duration is (frames - 1) / fps, and a frame drawn without a console error.
TEST_F(CliGltf, ThreeJsLoadsTheJointsTheFigureAndTheTakeInHeadlessChromium) {
  std::string node;
  if (const auto reason = nodeOrSkipReason(node, "playwright-core")) GTEST_SKIP() << *reason;
  if (!fs::exists("/usr/bin/chromium")) GTEST_SKIP() << "no Chromium at /usr/bin/chromium (scripts/bootstrap)";
  ASSERT_NO_FATAL_FAILURE(recordTake());
  ASSERT_NO_FATAL_FAILURE(
      exportTake({"--gltf", (dir_ / "take.glb").string(), "--bvh", (dir_ / "take.bvh").string(), "--skin"}));
  const auto bvh = body::parseBvh(readBytes(dir_ / "take.bvh"));
  ASSERT_TRUE(bvh);
  const auto frames = static_cast<int>(bvh->frame_count);
  int code = 0;
  const std::string out = run(node,
                              {std::string(IMUCAP_WEB_DIR) + "/test/gltf_three.mjs", "--file",
                               (dir_ / "take.glb").string()},
                              "three", code);
  ASSERT_EQ(code, 0);
  const auto report = nlohmann::json::parse(out, nullptr, false);
  ASSERT_TRUE(report.is_object()) << out;
  ASSERT_EQ(report["bones"].size(), body::kNodeCount);
  std::set<std::string> names;
  for (const auto& bone : report["bones"]) names.insert(bone["name"].get<std::string>());
  for (std::size_t n = 0; n < body::kNodeCount; ++n) {
    EXPECT_EQ(names.count(std::string(body::bvhJointName(body::nodeAt(n)))), 1u) << n;
  }
  ASSERT_EQ(report["skinnedMeshes"].size(), 1u);
  EXPECT_EQ(report["skinnedMeshes"][0]["bones"], body::kNodeCount);
  EXPECT_EQ(report["animations"], 1);
  EXPECT_EQ(report["clip"]["tracks"], body::kNodeCount + 1);
  for (const auto& keys : report["clip"]["keyframes"]) EXPECT_EQ(keys, frames);
  EXPECT_NEAR(report["clip"]["duration"].get<double>(), static_cast<double>(frames - 1) / kFps, 1e-5);
  EXPECT_EQ(report["sceneExtras"]["imucap_configuration"], "upper");
  EXPECT_TRUE(report["rendered"].get<bool>());
  EXPECT_TRUE(report["consoleErrors"].empty()) << report["consoleErrors"].dump();
}

}  // namespace
}  // namespace imucap
