// The glTF writer read back with tinygltf: 47 nodes with the BVH export's names, our hierarchy and rest offsets,
// the skin, one sampler per joint plus root (and hand) translations on one time line, rotations that compose back
// to the orientations given, the driven marks in the extras, both file forms, and the optional skinned figure.

#include "imucap/gltf/gltf_export.hpp"

#include "imucap/body/bvh_export.hpp"

#include <gtest/gtest.h>
#include <tiny_gltf.h>

#include <cstring>
#include <map>

namespace imucap::gltf {
namespace {

using body::NodeId;
using body::kNodeCount;

tinygltf::Model load(const std::string& bytes, GltfFormat format) {
  tinygltf::TinyGLTF loader;
  tinygltf::Model model;
  std::string err;
  std::string warn;
  const auto* data = reinterpret_cast<const unsigned char*>(bytes.data());
  const bool ok = format == GltfFormat::Binary
                      ? loader.LoadBinaryFromMemory(&model, &err, &warn, data, static_cast<unsigned>(bytes.size()))
                      : loader.LoadASCIIFromString(&model, &err, &warn, bytes.data(),
                                                   static_cast<unsigned>(bytes.size()), "");
  EXPECT_TRUE(ok) << err;
  EXPECT_EQ(warn, "");
  return model;
}

std::vector<float> floats(const tinygltf::Model& model, int accessor_index) {
  const tinygltf::Accessor& a = model.accessors.at(static_cast<std::size_t>(accessor_index));
  const tinygltf::BufferView& v = model.bufferViews.at(static_cast<std::size_t>(a.bufferView));
  const std::vector<unsigned char>& data = model.buffers.at(static_cast<std::size_t>(v.buffer)).data;
  const std::size_t width = static_cast<std::size_t>(tinygltf::GetNumComponentsInType(static_cast<std::uint32_t>(a.type)));
  std::vector<float> out(a.count * width);
  EXPECT_EQ(a.componentType, TINYGLTF_COMPONENT_TYPE_FLOAT);
  std::memcpy(out.data(), data.data() + v.byteOffset + a.byteOffset, out.size() * sizeof(float));
  return out;
}

/// Three frames: the T-pose facing north, then the left forearm bent and the whole body turned, the root moving.
std::vector<body::SegmentOrientations> takeOf() {
  std::vector<body::SegmentOrientations> frames(3);
  frames[0].fill(body::bodyToWorld(0.5 * kPi));
  frames[1] = frames[0];
  frames[1][body::index(NodeId::LeftForearm)] =
      body::bodyToWorld(0.5 * kPi) * Quat::fromAxisAngle(Vec3(0.0, 0.0, 1.0), 0.6);
  frames[2].fill(body::bodyToWorld(1.2) * Quat::fromAxisAngle(Vec3(1.0, 0.2, 0.0), 0.3));
  frames[2][body::index(NodeId::RightIndexMiddle)] = Quat::fromAxisAngle(Vec3(0.3, -1.0, 0.5), 2.5);
  return frames;
}

struct Written {
  GltfWriter writer;
  std::vector<body::SegmentOrientations> q;
  std::vector<Vec3> root;
};

Written writeTake(bool skin) {
  GltfExportParams params;
  params.frame_time_s = 0.04;
  params.skin_mesh = skin;
  Written w{GltfWriter(body::Skeleton(body::BodyProfile{}), params), takeOf(), {}};
  for (std::size_t k = 0; k < w.q.size(); ++k) {
    w.root.emplace_back(0.1 * static_cast<double>(k), -0.2 * static_cast<double>(k), 0.95);
    w.writer.addFrame(w.q[k], w.root.back());
  }
  return w;
}

TEST(GltfExport, NodesAreTheBvhJointsWithOurHierarchyRestOffsetsAndSkin) {
  const Written w = writeTake(false);
  const body::Skeleton skeleton(body::BodyProfile{});
  for (const GltfFormat format : {GltfFormat::Binary, GltfFormat::Json}) {
    auto bytes = w.writer.serialize(format, {}, false);
    ASSERT_TRUE(bytes) << bytes.error().describe();
    if (format == GltfFormat::Binary) {
      ASSERT_EQ(bytes->substr(0, 4), "glTF");
    } else {
      ASSERT_EQ(bytes->front(), '{');
      EXPECT_NE(bytes->find("data:application/octet-stream;base64,"), std::string::npos);
    }
    const tinygltf::Model model = load(*bytes, format);
    ASSERT_EQ(model.nodes.size(), kNodeCount);
    ASSERT_EQ(model.scenes.size(), 1u);
    EXPECT_EQ(model.scenes[0].nodes, std::vector<int>{0});
    std::map<int, int> parent_of;
    for (std::size_t n = 0; n < kNodeCount; ++n) {
      for (const int c : model.nodes[n].children) parent_of[c] = static_cast<int>(n);
    }
    for (std::size_t n = 0; n < kNodeCount; ++n) {
      const NodeId node = body::nodeAt(n);
      const tinygltf::Node& gnode = model.nodes[n];
      EXPECT_EQ(gnode.name, body::bvhJointName(node));
      const auto parent = body::parentOf(node);
      if (parent) {
        EXPECT_EQ(parent_of.at(static_cast<int>(n)), static_cast<int>(body::index(*parent))) << gnode.name;
      } else {
        EXPECT_EQ(parent_of.count(0), 0u);
      }
      ASSERT_EQ(gnode.translation.size(), 3u);
      // glTF X = body y (left), Y = body z (up), Z = body x (forward), metres.
      const Vec3& offset = skeleton.jointOffset(node);
      EXPECT_NEAR(gnode.translation[0], offset.y(), 1e-12) << gnode.name;
      EXPECT_NEAR(gnode.translation[1], offset.z(), 1e-12) << gnode.name;
      EXPECT_NEAR(gnode.translation[2], offset.x(), 1e-12) << gnode.name;
      EXPECT_TRUE(gnode.rotation.empty());
    }
    ASSERT_EQ(model.skins.size(), 1u);
    EXPECT_EQ(model.skins[0].joints.size(), kNodeCount);
    EXPECT_EQ(model.skins[0].skeleton, 0);
    const std::vector<float> ibm = floats(model, model.skins[0].inverseBindMatrices);
    ASSERT_EQ(ibm.size(), 16 * kNodeCount);
    // The hips' inverse bind matrix takes the hips' joint (hip height up) to the origin.
    EXPECT_NEAR(ibm[13], -skeleton.jointOffset(NodeId::Pelvis).z(), 1e-6);
    EXPECT_TRUE(model.meshes.empty());
  }
}

TEST(GltfExport, OneSamplerPerJointAndTheRootWhoseRotationsComposeBackToTheOrientations) {
  const Written w = writeTake(false);
  auto bytes = w.writer.serialize(GltfFormat::Binary, {}, false);
  ASSERT_TRUE(bytes);
  const tinygltf::Model model = load(*bytes, GltfFormat::Binary);
  ASSERT_EQ(model.animations.size(), 1u);
  const tinygltf::Animation& take = model.animations[0];
  ASSERT_EQ(take.samplers.size(), kNodeCount + 1);
  ASSERT_EQ(take.channels.size(), kNodeCount + 1);
  const int input = take.samplers[0].input;
  const std::vector<float> times = floats(model, input);
  ASSERT_EQ(times.size(), 3u);
  EXPECT_FLOAT_EQ(times[2], 0.08f);
  std::array<std::vector<float>, kNodeCount> rotation;
  std::vector<float> root;
  for (const tinygltf::AnimationChannel& c : take.channels) {
    const tinygltf::AnimationSampler& s = take.samplers.at(static_cast<std::size_t>(c.sampler));
    EXPECT_EQ(s.input, input);
    EXPECT_EQ(s.interpolation, "LINEAR");
    if (c.target_path == "rotation") {
      rotation.at(static_cast<std::size_t>(c.target_node)) = floats(model, s.output);
    } else {
      ASSERT_EQ(c.target_path, "translation");
      ASSERT_EQ(c.target_node, 0);
      root = floats(model, s.output);
    }
  }
  for (std::size_t k = 0; k < 3; ++k) {
    std::array<Quat, kNodeCount> global{};
    for (std::size_t n = 0; n < kNodeCount; ++n) {
      ASSERT_EQ(rotation[n].size(), 12u) << n;
      const float* r = &rotation[n][4 * k];
      const Quat local(r[3], r[0], r[1], r[2]);
      const auto parent = body::parentOf(body::nodeAt(n));
      global[n] = parent ? global[body::index(*parent)] * local : local;
      EXPECT_LT(global[n].angleTo(w.writer.toGltfRotation(w.q[k][n])), 1e-6) << "frame " << k << ", node " << n;
    }
    const Vec3 expected = w.writer.toGltfPosition(w.root[k]);
    for (std::size_t i = 0; i < 3; ++i) {
      EXPECT_NEAR(root[3 * k + i], expected[static_cast<Eigen::Index>(i)], 1e-6);
    }
  }
  // Facing north, +Z is north and the body's left (west) is +X: the root's east step goes to -X.
  EXPECT_NEAR(root[3], -0.1, 1e-6);
  EXPECT_NEAR(root[5], -0.2, 1e-6);
}

TEST(GltfExport, TheDrivenMarksAreInTheExtrasAndTheHandsCanCarryTranslations) {
  const Written w = writeTake(false);
  SegmentMarks marks;
  marks.configuration = "upper";
  marks.driven_fraction[body::index(NodeId::LeftForearm)] = 1.0;
  marks.driven_fraction[body::index(NodeId::Chest)] = 0.25;
  marks.tracked_fraction[body::index(NodeId::RightHand)] = 0.5;
  auto bytes = w.writer.serialize(GltfFormat::Json, marks, true);
  ASSERT_TRUE(bytes);
  const tinygltf::Model model = load(*bytes, GltfFormat::Json);
  const auto extra = [&](NodeId node, const char* key) { return model.nodes[body::index(node)].extras.Get(key); };
  EXPECT_EQ(extra(NodeId::LeftForearm, "imucap_segment").Get<std::string>(), "left_forearm");
  EXPECT_TRUE(extra(NodeId::LeftForearm, "imucap_driven").Get<bool>());
  EXPECT_DOUBLE_EQ(extra(NodeId::LeftForearm, "imucap_driven_fraction").GetNumberAsDouble(), 1.0);
  EXPECT_DOUBLE_EQ(extra(NodeId::Chest, "imucap_driven_fraction").GetNumberAsDouble(), 0.25);
  EXPECT_FALSE(extra(NodeId::LeftThigh, "imucap_driven").Get<bool>());
  EXPECT_TRUE(extra(NodeId::RightHand, "imucap_driven").Get<bool>());
  EXPECT_DOUBLE_EQ(extra(NodeId::RightHand, "imucap_tracked_fraction").GetNumberAsDouble(), 0.5);
  EXPECT_FALSE(model.nodes[body::index(NodeId::LeftHand)].extras.Has("imucap_tracked_fraction"));
  EXPECT_EQ(model.scenes[0].extras.Get("imucap_configuration").Get<std::string>(), "upper");
  EXPECT_DOUBLE_EQ(model.scenes[0].extras.Get("imucap_fps").GetNumberAsDouble(), 25.0);
  // Both hands get a translation sampler: at their rest offsets when no joint positions were given.
  ASSERT_EQ(model.animations[0].channels.size(), kNodeCount + 3);
  std::size_t hands = 0;
  for (const tinygltf::AnimationChannel& c : model.animations[0].channels) {
    if (c.target_path != "translation" || c.target_node == 0) continue;
    const NodeId hand = body::nodeAt(static_cast<std::size_t>(c.target_node));
    ASSERT_EQ(body::kindOf(hand), body::SegmentKind::Hand);
    const std::vector<float> t = floats(model, model.animations[0].samplers[static_cast<std::size_t>(c.sampler)].output);
    EXPECT_NEAR(t[0], w.writer.restTranslation(hand).x(), 1e-6);
    ++hands;
  }
  EXPECT_EQ(hands, 2u);
}

TEST(GltfExport, TheSkinnedFigureIsOneBoxPerSegmentBoundToItAlone) {
  const Written w = writeTake(true);
  auto bytes = w.writer.serialize(GltfFormat::Binary, {}, false);
  ASSERT_TRUE(bytes);
  const tinygltf::Model model = load(*bytes, GltfFormat::Binary);
  ASSERT_EQ(model.nodes.size(), kNodeCount + 1);
  const tinygltf::Node& body_node = model.nodes[kNodeCount];
  EXPECT_EQ(body_node.name, "Body");
  EXPECT_EQ(body_node.skin, 0);
  EXPECT_EQ(model.scenes[0].nodes, (std::vector<int>{0, static_cast<int>(kNodeCount)}));
  ASSERT_EQ(model.meshes.size(), 1u);
  const tinygltf::Primitive& p = model.meshes[0].primitives.at(0);
  for (const char* attribute : {"POSITION", "NORMAL", "JOINTS_0", "WEIGHTS_0"}) {
    ASSERT_EQ(p.attributes.count(attribute), 1u) << attribute;
  }
  const tinygltf::Accessor& joints = model.accessors[static_cast<std::size_t>(p.attributes.at("JOINTS_0"))];
  EXPECT_EQ(joints.count, kNodeCount * 24);
  EXPECT_EQ(model.accessors[static_cast<std::size_t>(p.indices)].count, kNodeCount * 36);
  const std::vector<float> weights = floats(model, p.attributes.at("WEIGHTS_0"));
  for (std::size_t v = 0; v < weights.size(); v += 4) ASSERT_EQ(weights[v], 1.0f);
}

TEST(GltfExport, RotationsStayOnOneHemisphereAndATakeNeedsAFrame) {
  GltfWriter writer(body::Skeleton(body::BodyProfile{}));
  EXPECT_EQ(writer.serialize(GltfFormat::Binary, {}, false).error().code, ErrorCode::InvalidArgument);
  // q and -q are one rotation; the samples must not flip sign between frames (LINEAR would take the long way).
  body::SegmentOrientations q;
  for (std::size_t k = 0; k < 4; ++k) {
    const Quat r = Quat::fromAxisAngle(Vec3(0.0, 1.0, 0.0), 3.0 + 0.05 * static_cast<double>(k));
    const Quat s = k % 2 == 0 ? r : Quat(-r.w(), -r.x(), -r.y(), -r.z());
    q.fill(s);
    writer.addFrame(q, Vec3(0.0, 0.0, 1.0));
  }
  auto bytes = writer.serialize(GltfFormat::Binary, {}, false);
  ASSERT_TRUE(bytes);
  const tinygltf::Model model = load(*bytes, GltfFormat::Binary);
  const tinygltf::Animation& take = model.animations[0];
  for (const tinygltf::AnimationChannel& c : take.channels) {
    if (c.target_path != "rotation") continue;
    const std::vector<float> r = floats(model, take.samplers[static_cast<std::size_t>(c.sampler)].output);
    for (std::size_t k = 1; k < 4; ++k) {
      float dot = 0.0f;
      for (std::size_t i = 0; i < 4; ++i) dot += r[4 * k + i] * r[4 * (k - 1) + i];
      EXPECT_GT(dot, 0.9f) << "node " << c.target_node << ", frame " << k;
    }
  }
}

}  // namespace
}  // namespace imucap::gltf
