// Motion clips from elsewhere, through the built binary: a skeleton the guess cannot map gets an error naming its
// joints and the segments without one, and a --retarget-map file (text or JSON, on sim, eval sim and demo) makes it
// load; eval sim over a folder of clips and several seeds prints a table per clip and goes on past a broken clip.

#include "cli_fixture.hpp"

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <fstream>
#include <string>
#include <vector>

namespace imucap {
namespace {

using namespace std::chrono_literals;
namespace fs = std::filesystem;

struct Joint {
  std::string name;
  int parent;
  double x, y, z;  ///< offset from the parent, centimetres, Y up, facing +Z, left +X
  bool end = false;
};

/// A BVH text of the joints, 2 s at 60 Hz, every joint swinging a little about X.
std::string bvhOf(const std::vector<Joint>& joints) {
  std::string out = "HIERARCHY\n";
  const auto emit = [&](const auto& self, int j) -> void {
    const Joint& jt = joints[static_cast<std::size_t>(j)];
    out += (jt.parent < 0 ? "ROOT " : "JOINT ") + jt.name + "\n{\nOFFSET " + std::to_string(jt.x) + " " +
           std::to_string(jt.y) + " " + std::to_string(jt.z) + "\n";
    out += jt.parent < 0 ? "CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n"
                         : "CHANNELS 3 Zrotation Xrotation Yrotation\n";
    for (std::size_t k = 0; k < joints.size(); ++k) {
      if (joints[k].parent == j) self(self, static_cast<int>(k));
    }
    if (jt.end) out += "End Site\n{\nOFFSET 0 -5 0\n}\n";
    out += "}\n";
  };
  emit(emit, 0);
  constexpr int kFrames = 120;
  out += "MOTION\nFrames: " + std::to_string(kFrames) + "\nFrame Time: 0.0166667\n";
  for (int f = 0; f < kFrames; ++f) {
    const double a = 10.0 * std::sin(2.0 * 3.14159265 * f / kFrames);
    out += "0 95 0 0 0 0";
    for (std::size_t j = 1; j < joints.size(); ++j) out += " 0 " + std::to_string(a) + " 0";
    out += "\n";
  }
  return out;
}

/// Legs, a spine and a head, no arms, every joint named by a number: neither the structure (a body has four
/// limbs) nor the names say where the thighs are.
std::vector<Joint> armlessRig() {
  return {{"b0", -1, 0, 95, 0},         {"b1", 0, 9, -3, 0},   {"b2", 1, 0, -42, 0},  {"b3", 2, 0, -42, 0, true},
          {"b4", 0, -9, -3, 0},         {"b5", 4, 0, -42, 0},  {"b6", 5, 0, -42, 0, true},
          {"b7", 0, 0, 20, 0},          {"b8", 7, 0, 25, 0},   {"b9", 8, 0, 15, 0, true}};
}

/// A small humanoid in the CMU joint naming (LeftHip, LeftCollar/LeftShoulder/LeftElbow/LeftWrist).
std::vector<Joint> jointNamedRig() {
  std::vector<Joint> j{{"Hips", -1, 0, 95, 0}};
  const auto add = [&](const std::string& name, const std::string& parent, double x, double y, double z,
                       bool end = false) {
    int p = 0;
    for (std::size_t k = 0; k < j.size(); ++k) {
      if (j[k].name == parent) p = static_cast<int>(k);
    }
    j.push_back({name, p, x, y, z, end});
  };
  for (const int s : {1, -1}) {
    const std::string side = s > 0 ? "Left" : "Right";
    add(side + "Hip", "Hips", 9 * s, -3, 0);
    add(side + "Knee", side + "Hip", 0, -42, 0);
    add(side + "Ankle", side + "Knee", 0, -42, 0);
    add(side + "Toe", side + "Ankle", 0, -6, 12, true);
  }
  add("Chest", "Hips", 0, 25, 0);
  add("Neck", "Chest", 0, 20, 0);
  add("Head", "Neck", 0, 10, 0, true);
  for (const int s : {1, -1}) {
    const std::string side = s > 0 ? "Left" : "Right";
    add(side + "Collar", "Chest", 3 * s, 15, 0);
    add(side + "Shoulder", side + "Collar", 15 * s, 2, 0);
    add(side + "Elbow", side + "Shoulder", 28 * s, 0, 0);
    add(side + "Wrist", side + "Elbow", 25 * s, 0, 0, true);
  }
  return j;
}

class CliMotion : public testing::CliFixture {
 protected:
  fs::path write(const std::string& name, const std::string& text) {
    const fs::path path = dir_ / name;
    fs::create_directories(path.parent_path());
    std::ofstream(path, std::ios::binary) << text;
    return path;
  }
};

TEST_F(CliMotion, AClipTheGuessCannotMapIsNamedAndARetargetMapMakesItLoad) {
  const fs::path clip = write("armless.bvh", bvhOf(armlessRig()));
  const Run unmapped = imucap({"eval", "sim", "--motion", clip.string(), "--duration", "1"}, "unmapped");
  EXPECT_EQ(unmapped.code, 2) << unmapped.err;
  EXPECT_NE(unmapped.err.find("no joint of the clip drives chest, left_thigh, right_thigh"), std::string::npos)
      << unmapped.err;
  EXPECT_NE(unmapped.err.find("the clip's 10 joints: b0, b1, b2"), std::string::npos) << unmapped.err;
  EXPECT_NE(unmapped.err.find("--retarget-map"), std::string::npos) << unmapped.err;

  const fs::path text_map = write("armless.map", "# our segment = the clip's joint\npelvis = b0\nchest = b8\n"
                                                 "left_thigh = b1\nleft_shank = b2\nright_thigh = b4\n"
                                                 "right_shank = b5\nhead = b9\n");
  const Run mapped = imucap({"eval", "sim", "--motion", clip.string(), "--retarget-map", text_map.string(),
                             "--duration", "1", "--config", "lower", "--json"},
                            "mapped");
  ASSERT_EQ(mapped.code, 0) << mapped.err;
  ASSERT_TRUE(mapped.json.is_object()) << mapped.out;
  EXPECT_TRUE(mapped.json["segments"].contains("left_thigh"));

  // The same map as JSON, through sim (a second of frames to nobody) and demo's check before it serves.
  const fs::path json_map = write("armless.json", R"({"pelvis": "b0", "chest": "b8", "left_thigh": "b1",
                                                      "right_thigh": "b4", "left_shoulder": null})");
  const Run sim = imucap({"sim", "--motion", clip.string(), "--retarget-map", json_map.string(), "--duration", "0.5",
                          "--no-broadcast", "--no-flash", "--discovery-port", std::to_string(testing::freeUdpPort())},
                         "sim");
  EXPECT_EQ(sim.code, 0) << sim.err;
  const Run sim_unmapped = imucap({"sim", "--motion", clip.string(), "--duration", "0.5", "--no-broadcast",
                                   "--no-flash", "--discovery-port", std::to_string(testing::freeUdpPort())},
                                  "sim_unmapped");
  EXPECT_EQ(sim_unmapped.code, 2) << sim_unmapped.err;
  EXPECT_NE(sim_unmapped.err.find("left_thigh"), std::string::npos) << sim_unmapped.err;
}

TEST_F(CliMotion, ABadRetargetMapIsRefusedBeforeAnythingRuns) {
  const fs::path clip = write("armless.bvh", bvhOf(armlessRig()));
  const fs::path bad = write("bad.map", "pelvis = b0\nleft_elbow = b2\n");
  for (const std::vector<std::string>& cmd :
       {std::vector<std::string>{"eval", "sim", "--duration", "1"},
        std::vector<std::string>{"sim", "--duration", "0.5", "--no-broadcast", "--no-flash", "--discovery-port", std::to_string(testing::freeUdpPort())},
        std::vector<std::string>{"demo", "--duration", "1", "--port", "0"}}) {
    std::vector<std::string> args = cmd;
    args.insert(args.end(), {"--motion", clip.string(), "--retarget-map", bad.string()});
    const Run r = imucap(args, cmd.front() + "_bad");
    EXPECT_EQ(r.code, 2) << cmd.front() << ": " << r.err;
    EXPECT_NE(r.err.find("bad.map"), std::string::npos) << cmd.front() << ": " << r.err;
    EXPECT_NE(r.err.find("line 2"), std::string::npos) << cmd.front() << ": " << r.err;
    EXPECT_NE(r.err.find("left_elbow"), std::string::npos) << cmd.front() << ": " << r.err;
  }
  const Run missing = imucap({"eval", "sim", "--motion", clip.string(), "--retarget-map",
                              (dir_ / "none.map").string()},
                             "missing");
  EXPECT_EQ(missing.code, 2) << missing.err;
  EXPECT_NE(missing.err.find("none.map"), std::string::npos) << missing.err;
  const Run builtin = imucap({"eval", "sim", "--motion", "builtin:idle", "--retarget-map", bad.string()}, "builtin");
  EXPECT_EQ(builtin.code, 2) << builtin.err;
  EXPECT_NE(builtin.err.find("for a BVH clip"), std::string::npos) << builtin.err;
}

TEST_F(CliMotion, EvalSimOverAFolderPrintsATablePerClipAndGoesOnPastABrokenOne) {
#ifdef IMUCAP_SLOW_BUILD
  GTEST_SKIP() << "four calibration routines and solves takes a minute or more in the -O0 sanitizer build; the optimised builds run it";
#endif
  write("clips/walk/joint_named.bvh", bvhOf(jointNamedRig()));
  write("clips/armless.bvh", bvhOf(armlessRig()));
  write("clips/notes.txt", "not a clip");
  const Run r = imucap({"eval", "sim", "--motion", (dir_ / "clips").string(), "--seeds", "1..2", "--duration", "1",
                        "--config", "lower"},
                       "folder");
  EXPECT_EQ(r.code, 1) << "a clip failed: " << r.err;
  // Sorted by path: the broken clip first, with its reason; the other one still scored with both seeds.
  const auto broken = r.out.find("armless.bvh\n");
  const auto good = r.out.find("walk/joint_named.bvh\n");
  ASSERT_NE(broken, std::string::npos) << r.out;
  ASSERT_NE(good, std::string::npos) << r.out;
  EXPECT_LT(broken, good);
  EXPECT_NE(r.out.find("error: ", broken), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("body deg", good), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("\n     1 ", good), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("\n     2 ", good), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("\n  mean ", good), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("means over the seeds"), std::string::npos) << r.out;
  EXPECT_EQ(r.out.find("notes.txt"), std::string::npos) << r.out;

  const Run bad_seeds = imucap({"eval", "sim", "--motion", (dir_ / "clips").string(), "--seeds", "3..1"}, "seeds");
  EXPECT_EQ(bad_seeds.code, 2);
  EXPECT_NE(bad_seeds.err.find("--seeds: '3..1'"), std::string::npos) << bad_seeds.err;
}

}  // namespace
}  // namespace imucap
