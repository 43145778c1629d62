// glTF export of a recording, read back with tinygltf: 47 joint nodes with the BVH export's names and hierarchy,
// one rotation sampler per joint and the root's translation, the take's frame count, rotations equal to the
// solver's at solved frames, the partial suit's marks in the extras; the file name's ending chooses .glb or .gltf;
// an empty recording, a bad name and a full disk leave nothing behind.

#include "temp_dir.hpp"
#include "imucap/body/bvh_export.hpp"
#include "imucap/body/configuration.hpp"
#include "imucap/body/sensor_map.hpp"
#include "imucap/gltf/gltf_export.hpp"
#include "imucap/runtime/export.hpp"
#include "imucap/runtime/replay.hpp"
#include "sim_recording.hpp"

#include <gtest/gtest.h>
#include <tiny_gltf.h>

#include <cmath>
#include <csignal>
#include <cstring>
#include <fstream>
#include <map>
#include <sstream>

#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

namespace imucap::runtime {
namespace {

namespace fs = std::filesystem;

class TempDir : public testing::TempDir {
 public:
  TempDir() : testing::TempDir("imucap-gltf") {}
};

std::string readText(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream out;
  out << in.rdbuf();
  return out.str();
}

std::vector<std::string> leftovers(const fs::path& folder) {
  std::vector<std::string> out;
  for (const auto& entry : fs::directory_iterator(folder)) {
    const std::string name = entry.path().filename().string();
    if (name.find(".tmp-") != std::string::npos) out.push_back(name);
  }
  return out;
}

tinygltf::Model load(const fs::path& path) {
  tinygltf::TinyGLTF loader;
  tinygltf::Model model;
  std::string err;
  std::string warn;
  const bool ok = path.extension() == ".glb" ? loader.LoadBinaryFromFile(&model, &err, &warn, path.string())
                                             : loader.LoadASCIIFromFile(&model, &err, &warn, path.string());
  EXPECT_TRUE(ok) << err;
  EXPECT_EQ(warn, "");
  return model;
}

std::vector<float> floats(const tinygltf::Model& model, int accessor_index) {
  const tinygltf::Accessor& a = model.accessors.at(static_cast<std::size_t>(accessor_index));
  const tinygltf::BufferView& v = model.bufferViews.at(static_cast<std::size_t>(a.bufferView));
  const std::vector<unsigned char>& data = model.buffers.at(static_cast<std::size_t>(v.buffer)).data;
  const auto width = static_cast<std::size_t>(tinygltf::GetNumComponentsInType(static_cast<std::uint32_t>(a.type)));
  std::vector<float> out(a.count * width);
  std::memcpy(out.data(), data.data() + v.byteOffset + a.byteOffset, out.size() * sizeof(float));
  return out;
}

class ExportGltfTest : public ::testing::Test {
 protected:
  void SetUp() override {
    testing::SimRecordingParams p;
    p.seconds = 2.0;  // 200 frames at 100 Hz
    p.present_mask = body::SensorMap::defaultMap().channelMask(body::nodesOf(body::SuitConfiguration::Upper));
    ASSERT_EQ(testing::writeSimRecording(rec_, p), "");
  }
  TempDir dir_;
  fs::path rec_ = dir_ / "upper.rec";
  SteadyClock clock_;
};

TEST_F(ExportGltfTest, ReadBackTheJointsSamplersAndRotationsAreTheSolversAtSolvedFrames) {
  ExportParams params;
  params.bvh_fps = 50.0;  // every other solved frame of the 100 Hz recording
  const fs::path out = dir_ / "upper.glb";
  auto summary = exportGltf(rec_, out, params, clock_);
  ASSERT_TRUE(summary) << summary.error().describe();
  EXPECT_EQ(summary->replay.frames, 200u);
  EXPECT_EQ(summary->rows, 100u);  // 0 .. 1.98 s at 50 fps
  EXPECT_EQ(summary->bytes, fs::file_size(out));
  EXPECT_EQ(summary->exported, body::allNodesMask());
  EXPECT_EQ(readText(out).substr(0, 4), "glTF");

  const tinygltf::Model model = load(out);
  ASSERT_EQ(model.nodes.size(), kNodeCount);
  std::map<int, int> parent_of;
  for (std::size_t n = 0; n < kNodeCount; ++n) {
    EXPECT_EQ(model.nodes[n].name, body::bvhJointName(body::nodeAt(n)));
    for (const int c : model.nodes[n].children) parent_of[c] = static_cast<int>(n);
  }
  for (std::size_t n = 1; n < kNodeCount; ++n) {
    EXPECT_EQ(parent_of.at(static_cast<int>(n)), static_cast<int>(body::index(*body::parentOf(body::nodeAt(n)))));
  }
  ASSERT_EQ(model.animations.size(), 1u);
  const tinygltf::Animation& take = model.animations[0];
  ASSERT_EQ(take.samplers.size(), kNodeCount + 1);  // 47 rotations, the root's translation
  std::array<std::vector<float>, kNodeCount> rotation;
  std::vector<float> root;
  for (const tinygltf::AnimationChannel& c : take.channels) {
    const tinygltf::AnimationSampler& s = take.samplers.at(static_cast<std::size_t>(c.sampler));
    ASSERT_EQ(floats(model, s.input).size(), 100u);
    if (c.target_path == "rotation") {
      rotation.at(static_cast<std::size_t>(c.target_node)) = floats(model, s.output);
    } else {
      ASSERT_EQ(c.target_node, 0);
      root = floats(model, s.output);
    }
  }

  // The solver's orientations at a few solved frames, replayed: glTF frame k is the solved frame at t = k / 50 s.
  gltf::GltfWriter frames(body::Skeleton(body::BodyProfile{}));
  std::map<std::uint64_t, Snapshot> solved;
  auto replay = Replay::open(rec_);
  ASSERT_TRUE(replay);
  ASSERT_TRUE((*replay)->run(
      [&](const Snapshot& s) {
        const long tick = std::lround(s.t_s * 100.0);  // 10 ms ticks of the 100 Hz recording
        if (tick % 60 == 0) solved[static_cast<std::uint64_t>(tick)] = s;
        return true;
      },
      clock_));
  ASSERT_EQ(solved.size(), 4u);  // 0, 0.6, 1.2, 1.8 s
  for (const auto& [tick, s] : solved) {
    const std::size_t k = tick / 2;
    ASSERT_NEAR(s.t_s, static_cast<double>(k) / 50.0, 1e-9);
    std::array<Quat, kNodeCount> global{};
    for (std::size_t n = 0; n < kNodeCount; ++n) {
      const float* r = &rotation[n].at(4 * k);
      const Quat local(static_cast<double>(r[3]), static_cast<double>(r[0]), static_cast<double>(r[1]),
                       static_cast<double>(r[2]));
      const auto parent = body::parentOf(body::nodeAt(n));
      global[n] = parent ? global[body::index(*parent)] * local : local;
      const Quat expected = frames.toGltfRotation(s.segments[n].q_world_segment);
      EXPECT_LT(global[n].angleTo(expected), 1e-5) << "t " << s.t_s << " s, " << model.nodes[n].name;
    }
    const Vec3 p = frames.toGltfPosition(s.root_m);
    EXPECT_NEAR(static_cast<double>(root[3 * k + 1]), p.y(), 1e-6);
  }

  // The upper-body suit's marks: arms driven throughout, legs never.
  const auto extra = [&](body::NodeId node, const char* key) {
    return model.nodes[body::index(node)].extras.Get(key);
  };
  EXPECT_TRUE(extra(body::NodeId::LeftForearm, "imucap_driven").Get<bool>());
  EXPECT_DOUBLE_EQ(extra(body::NodeId::LeftForearm, "imucap_driven_fraction").GetNumberAsDouble(), 1.0);
  EXPECT_FALSE(extra(body::NodeId::RightShank, "imucap_driven").Get<bool>());
  EXPECT_EQ(extra(body::NodeId::RightShank, "imucap_segment").Get<std::string>(), "right_shank");
  EXPECT_EQ(model.scenes.at(0).extras.Get("imucap_configuration").Get<std::string>(), "upper");
}

TEST_F(ExportGltfTest, TheNameChoosesTheFormAndTheFigureIsOptional) {
  ExportParams params;
  params.gltf_skin_mesh = true;
  const fs::path out = dir_ / "upper.gltf";
  auto summary = exportGltf(rec_, out, params, clock_);
  ASSERT_TRUE(summary) << summary.error().describe();
  EXPECT_EQ(summary->rows, 120u);
  const std::string text = readText(out);
  EXPECT_EQ(text.front(), '{');
  EXPECT_NE(text.find("data:application/octet-stream;base64,"), std::string::npos);
  const tinygltf::Model model = load(out);
  EXPECT_EQ(model.nodes.size(), kNodeCount + 1);
  EXPECT_EQ(model.meshes.size(), 1u);

  // Another ending, an empty recording, a folder that does not exist: refused, nothing written.
  EXPECT_EQ(exportGltf(rec_, dir_ / "upper.obj", {}, clock_).error().code, ErrorCode::InvalidArgument);
  EXPECT_FALSE(fs::exists(dir_ / "upper.obj"));
  const fs::path empty = dir_ / "empty.rec";
  testing::SimRecordingParams none;
  none.seconds = 0.0;
  ASSERT_EQ(testing::writeSimRecording(empty, none), "");
  auto nothing = exportGltf(empty, dir_ / "empty.glb", {}, clock_);
  ASSERT_FALSE(nothing);
  EXPECT_NE(nothing.error().message.find("no frame to export"), std::string::npos) << nothing.error().describe();
  EXPECT_FALSE(fs::exists(dir_ / "empty.glb"));
  EXPECT_FALSE(exportGltf(rec_, dir_ / "missing" / "x.glb", {}, clock_));
  EXPECT_EQ(leftovers(dir_ / ""), std::vector<std::string>{});
}

/// The child of the next test: a file size limit makes the output's write fail. Returns 0 when the export failed
/// with the write error.
int exportGltfIntoAFullDisk(const fs::path& rec, const fs::path& out) {
  std::signal(SIGXFSZ, SIG_IGN);
  const rlimit limit{64 * 1024, 64 * 1024};
  if (::setrlimit(RLIMIT_FSIZE, &limit) != 0) return 10;
  SteadyClock clock;
  ExportParams params;
  params.overwrite = true;
  auto result = exportGltf(rec, out, params, clock);
  if (result) return 11;
  if (result.error().message.find(std::strerror(EFBIG)) == std::string::npos) return 12;
  return 0;
}

TEST_F(ExportGltfTest, AFullDiskLeavesTheExistingOutputAsItWas) {
  const fs::path out = dir_ / "full.glb";
  std::ofstream(out, std::ios::binary) << "the export before\n";
  const pid_t pid = ::fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) ::_exit(exportGltfIntoAFullDisk(rec_, out));
  int status = 0;
  ASSERT_EQ(::waitpid(pid, &status, 0), pid);
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 0);
  EXPECT_EQ(readText(out), "the export before\n");
  EXPECT_EQ(leftovers(dir_ / ""), std::vector<std::string>{});
}

}  // namespace
}  // namespace imucap::runtime
