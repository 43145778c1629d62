// imucap gesture train --adapt (the per-user calibration) and imucap eval gestures --real over the built binary.
#include "cli_fixture.hpp"

#include "imucap/interact/evaluation.hpp"

#include <fstream>
#include <sstream>

namespace imucap::testing {
namespace {

using interact::SimGesture;

class CliGesture : public CliFixture {
 protected:
  /// Poses of one person whose fingers do not straighten fully (PIP/DIP bent 30-35 deg even when open), which the
  /// built-in model does not know, as an OpenXR pose file with labels.
  std::string writeUser(const std::string& name, std::uint64_t first, std::size_t per_shape,
                        std::initializer_list<SimGesture> shapes) {
    const interact::HandPerson person = interact::samplePerson(4711);
    const body::Skeleton skel = interact::skeletonOf(person);
    std::vector<interact::HandJoints> hands;
    std::vector<std::string> labels;
    for (const auto g : shapes) {
      for (std::size_t k = 0; k < per_shape; ++k) {
        const std::uint64_t seed = first + 1000 * static_cast<std::uint64_t>(g) + k;
        interact::HandAngles a = interact::gestureAngles(skel, person, g, seed);
        for (auto& f : a.finger) {
          f.pip_rad = std::max(f.pip_rad, 0.6);
          f.dip_rad = std::max(f.dip_rad, 0.55);
          f.mcp_rad = std::max(f.mcp_rad, 0.35);
        }
        interact::Rng rng(seed);
        hands.push_back(interact::poseHand(skel, seed % 2 == 0 ? body::Side::Left : body::Side::Right, a,
                                           interact::randomRotation(rng), Vec3(0.2, 0.1, 1.0)));
        labels.emplace_back(interact::labelOf(g));
      }
    }
    const std::string path = (dir_ / name).string();
    std::ofstream(path) << interact::formatOpenXrPoses(hands, labels);
    return path;
  }
  /// How many poses of `file` imucap gesture classify labels as the file says.
  std::size_t rightOf(const std::string& file, const std::vector<std::string>& extra, const std::string& name) {
    std::vector<std::string> args{"gesture", "classify", file};
    args.insert(args.end(), extra.begin(), extra.end());
    const Run r = imucap(args, name);
    EXPECT_EQ(r.code, 0) << r.err;
    std::ifstream in(file);
    std::ostringstream text;
    text << in.rdbuf();
    const auto poses = nlohmann::json::parse(text.str());
    std::istringstream lines(r.out);
    std::size_t right = 0;
    std::string line;
    for (std::size_t i = 0; std::getline(lines, line) && i < poses.size(); ++i)
      right += nlohmann::json::parse(line)["label"] == poses[i]["label"] ? 1U : 0U;
    return right;
  }
};

TEST_F(CliGesture, TrainAdaptTeachesTheBuiltInModelOneUsersHandFromAFewSecondsOfEachGesture) {
#ifdef IMUCAP_SLOW_BUILD
  GTEST_SKIP() << "the adaptation (a training) takes a minute or more in the -O0 sanitizer build; the optimised builds run it";
#endif
  const auto shapes = {SimGesture::Open, SimGesture::Grab, SimGesture::Pinch, SimGesture::Point};
  const std::string calibration = writeUser("calibration.json", 1, 30, shapes);  // a second of each at 30 Hz
  const std::string probe = writeUser("probe.json", 500, 25, shapes);
  const std::size_t before = rightOf(probe, {}, "before");
  const std::string mine = (dir_ / "mine.json").string();
  const Run train = imucap({"gesture", "train", calibration, "--adapt", "--out", mine}, "train");
  ASSERT_EQ(train.code, 0) << train.err;
  EXPECT_NE(train.out.find("wrote " + mine), std::string::npos) << train.out;
  const std::size_t after = rightOf(probe, {"--templates", mine}, "after");
  EXPECT_LT(before, 75U) << "the built-in model already knows this hand";
  EXPECT_GE(after, 90U) << before << " of 100 before";
  // Bad input is refused with the reason, and no file is written.
  const Run few = imucap({"gesture", "train", writeUser("few.json", 1, 3, {SimGesture::Grab}), "--adapt", "--out",
                          (dir_ / "few_out.json").string()},
                         "few");
  EXPECT_EQ(few.code, 1);
  EXPECT_NE(few.err.find("at least 5"), std::string::npos) << few.err;
  EXPECT_FALSE(std::filesystem::exists(dir_ / "few_out.json"));
  const Run sim = imucap({"gesture", "train", calibration, "--adapt", "--sim", "--out", (dir_ / "x.json").string()}, "sim");
  EXPECT_EQ(sim.code, 2) << sim.err;
}

}  // namespace
}  // namespace imucap::testing
