// glTF 2.0 of our skeleton and its take, through tinygltf's model and writer (gltf_export.hpp).

#include "imucap/gltf/gltf_export.hpp"

#include "imucap/body/bvh_export.hpp"

#include <tiny_gltf.h>

#include <algorithm>
#include <cstring>
#include <limits>
#include <optional>
#include <sstream>

namespace imucap::gltf {
namespace {

using body::NodeId;
using body::kNodeCount;

constexpr int kFloat = TINYGLTF_COMPONENT_TYPE_FLOAT;

/// The model's one buffer: every accessor gets its own buffer view, 4-byte aligned.
class BufferBuilder {
 public:
  explicit BufferBuilder(tinygltf::Model& model) : model_(model) { model_.buffers.emplace_back(); }

  /// A tightly packed accessor over `bytes`; min/max (floats only, or when given) as the spec asks for positions
  /// and animation inputs.
  int add(const void* bytes, std::size_t size, int component_type, int type, std::size_t count, int target,
          std::vector<double> min = {}, std::vector<double> max = {}) {
    std::vector<unsigned char>& data = model_.buffers[0].data;
    while (data.size() % 4 != 0) data.push_back(0);
    tinygltf::BufferView view;
    view.buffer = 0;
    view.byteOffset = data.size();
    view.byteLength = size;
    view.target = target;
    const auto* p = static_cast<const unsigned char*>(bytes);
    data.insert(data.end(), p, p + size);
    model_.bufferViews.push_back(view);
    tinygltf::Accessor accessor;
    accessor.bufferView = static_cast<int>(model_.bufferViews.size() - 1);
    accessor.componentType = component_type;
    accessor.type = type;
    accessor.count = count;
    accessor.minValues = std::move(min);
    accessor.maxValues = std::move(max);
    model_.accessors.push_back(accessor);
    return static_cast<int>(model_.accessors.size() - 1);
  }

  /// Float data of `width` components per element, with its per-component min and max when `bounds`.
  int addFloats(const std::vector<float>& values, int type, std::size_t width, int target, bool bounds) {
    std::vector<double> min;
    std::vector<double> max;
    if (bounds) {
      min.assign(width, std::numeric_limits<double>::infinity());
      max.assign(width, -std::numeric_limits<double>::infinity());
      for (std::size_t i = 0; i < values.size(); ++i) {
        min[i % width] = std::min(min[i % width], static_cast<double>(values[i]));
        max[i % width] = std::max(max[i % width], static_cast<double>(values[i]));
      }
    }
    return add(values.data(), values.size() * sizeof(float), kFloat, type, values.size() / width, target,
               std::move(min), std::move(max));
  }

 private:
  tinygltf::Model& model_;
};

std::vector<double> toVector(const Vec3& v) { return {v.x(), v.y(), v.z()}; }

void push(std::vector<float>& out, const Vec3& v) {
  out.insert(out.end(), {static_cast<float>(v.x()), static_cast<float>(v.y()), static_cast<float>(v.z())});
}

/// Where a segment's box ends, from its joint, in its (T-pose body) frame: its free end, else its child's joint
/// (a hand's: the middle finger's knuckle; the pelvis's: the chest; the chest's: the neck).
Vec3 boneVector(const body::Skeleton& skeleton, NodeId node) {
  if (const auto& end = skeleton.endOffset(node)) return *end;
  if (body::kindOf(node) == body::SegmentKind::Hand) {
    return skeleton.jointOffset(body::fingerNode(body::sideOf(node), body::Finger::Middle, 0));
  }
  for (std::size_t k = 0; k < kNodeCount; ++k) {
    if (body::parentOf(body::nodeAt(k)) == node) return skeleton.jointOffset(body::nodeAt(k));
  }
  return Vec3(0.0, 0.0, 0.05);
}

struct MeshData {
  std::vector<float> positions;
  std::vector<float> normals;
  std::vector<std::uint8_t> joints;
  std::vector<float> weights;
  std::vector<std::uint16_t> indices;
};

/// One box per segment in the T-pose (glTF axes), every vertex bound to that segment with weight 1.
MeshData bodyMesh(const body::Skeleton& skeleton, const Quat& b, const std::array<Vec3, kNodeCount>& rest_joint) {
  MeshData mesh;
  for (std::size_t n = 0; n < kNodeCount; ++n) {
    const NodeId node = body::nodeAt(n);
    const Vec3 v = b * boneVector(skeleton, node);
    const double length = std::max(v.norm(), 1e-3);
    const Vec3 u = v / length;
    const Vec3 ref = std::abs(u.y()) < 0.9 ? Vec3(0.0, 1.0, 0.0) : Vec3(1.0, 0.0, 0.0);
    const Vec3 a = ref.cross(u).normalized();
    const Vec3 c = u.cross(a);  // (a, c, u) right-handed
    const double half_width = std::clamp(0.16 * length, 0.006, 0.06);
    const Vec3 centre = rest_joint[n] + 0.5 * v;
    const Vec3 half(half_width, half_width, 0.5 * length);  // along a, c, u
    const std::array<Vec3, 3> axes{a, c, u};
    // Each face: its normal axis and sign, and two in-plane axes whose cross product is the outward normal.
    struct Face {
      std::size_t normal;
      double sign;
      std::size_t e1;
      std::size_t e2;
    };
    constexpr std::array<Face, 6> kFaces{Face{0, 1.0, 1, 2}, Face{0, -1.0, 2, 1}, Face{1, 1.0, 2, 0},
                                         Face{1, -1.0, 0, 2}, Face{2, 1.0, 0, 1}, Face{2, -1.0, 1, 0}};
    for (const Face& f : kFaces) {
      const auto first = static_cast<std::uint16_t>(mesh.positions.size() / 3);
      const Vec3 normal = f.sign * axes[f.normal];
      const Vec3 mid = centre + normal * half[static_cast<Eigen::Index>(f.normal)];
      const Vec3 e1 = axes[f.e1] * half[static_cast<Eigen::Index>(f.e1)];
      const Vec3 e2 = axes[f.e2] * half[static_cast<Eigen::Index>(f.e2)];
      const std::array<Vec3, 4> corners{Vec3(mid - e1 - e2), Vec3(mid + e1 - e2), Vec3(mid + e1 + e2),
                                        Vec3(mid - e1 + e2)};
      for (const Vec3& corner : corners) {
        push(mesh.positions, corner);
        push(mesh.normals, normal);
        mesh.joints.insert(mesh.joints.end(), {static_cast<std::uint8_t>(n), 0, 0, 0});
        mesh.weights.insert(mesh.weights.end(), {1.0f, 0.0f, 0.0f, 0.0f});
      }
      for (const int k : {0, 1, 2, 0, 2, 3}) mesh.indices.push_back(static_cast<std::uint16_t>(first + k));
    }
  }
  return mesh;
}

tinygltf::Value::Object nodeExtras(NodeId node, const SegmentMarks& marks) {
  const std::size_t n = body::index(node);
  tinygltf::Value::Object extras;
  extras["imucap_segment"] = tinygltf::Value(std::string(body::nodeName(node)));
  extras["imucap_driven"] = tinygltf::Value(marks.driven_fraction[n] > 0.0 || marks.tracked_fraction[n] > 0.0);
  extras["imucap_driven_fraction"] = tinygltf::Value(marks.driven_fraction[n]);
  if (marks.tracked_fraction[n] > 0.0) {
    extras["imucap_tracked_fraction"] = tinygltf::Value(marks.tracked_fraction[n]);
  }
  return extras;
}

}  // namespace

GltfWriter::GltfWriter(const body::Skeleton& skeleton, GltfExportParams params)
    : skeleton_(skeleton), params_(params) {
  Mat3 b;
  b << 0, 1, 0,  //
      0, 0, 1,   //
      1, 0, 0;
  b_ = Quat(b);
  c_ = b_ * body::bodyToWorld(params_.forward_heading_rad).inverse();
}

void GltfWriter::addFrame(const body::SegmentOrientations& q_world_segment, const Vec3& root_m,
                          const std::array<Vec3, kNodeCount>* joint_m) {
  std::array<Quat, kNodeCount> g{};
  for (std::size_t i = 0; i < kNodeCount; ++i) g[i] = toGltfRotation(q_world_segment[i]);
  for (std::size_t i = 0; i < kNodeCount; ++i) {
    const auto parent = body::parentOf(body::nodeAt(i));
    const Quat local = parent ? g[body::index(*parent)].inverse() * g[i] : g[i];
    std::array<double, 4> xyzw{local.x(), local.y(), local.z(), local.w()};
    std::vector<float>& out = rotations_[i];
    if (out.size() >= 4) {
      const std::size_t p = out.size() - 4;
      double dot = 0.0;
      for (std::size_t c = 0; c < 4; ++c) dot += xyzw[c] * static_cast<double>(out[p + c]);
      if (dot < 0.0) {
        for (double& c : xyzw) c = -c;
      }
    }
    for (const double c : xyzw) out.push_back(static_cast<float>(c));
  }
  push(root_translation_, toGltfPosition(root_m));
  for (std::size_t s = 0; s < 2; ++s) {
    const NodeId hand = s == 0 ? NodeId::LeftHand : NodeId::RightHand;
    const NodeId forearm = *body::parentOf(hand);
    Vec3 t = restTranslation(hand);
    if (joint_m != nullptr) {
      const Vec3 d = c_ * ((*joint_m)[body::index(hand)] - (*joint_m)[body::index(forearm)]);
      t = g[body::index(forearm)].inverse() * d;
    }
    push(hand_translation_[s], t);
  }
  ++frames_;
}

Result<std::string> GltfWriter::serialize(GltfFormat format, const SegmentMarks& marks,
                                          bool hand_translations) const {
  if (frames_ == 0) return makeError(ErrorCode::InvalidArgument, "a glTF take needs at least one frame");
  if (!(params_.frame_time_s > 0.0)) {
    return makeError(ErrorCode::InvalidArgument, "a glTF take needs a frame time above 0");
  }
  tinygltf::Model model;
  model.asset.version = "2.0";
  model.asset.generator = "imucap";
  BufferBuilder buffer(model);

  // The skeleton: node i is NodeId i; parents come before their children.
  std::array<Vec3, kNodeCount> rest_joint{};
  for (std::size_t n = 0; n < kNodeCount; ++n) {
    const NodeId node = body::nodeAt(n);
    tinygltf::Node gnode;
    gnode.name = std::string(body::bvhJointName(node));
    gnode.translation = toVector(restTranslation(node));
    gnode.extras = tinygltf::Value(nodeExtras(node, marks));
    const auto parent = body::parentOf(node);
    rest_joint[n] = (parent ? rest_joint[body::index(*parent)] : Vec3::Zero()) + restTranslation(node);
    if (parent) model.nodes[body::index(*parent)].children.push_back(static_cast<int>(n));
    model.nodes.push_back(std::move(gnode));
  }

  // The skin: the inverse bind matrices undo each joint's T-pose position (column-major, no rotation).
  tinygltf::Skin skin;
  skin.name = "Armature";
  skin.skeleton = 0;
  std::vector<float> inverse_bind;
  for (std::size_t n = 0; n < kNodeCount; ++n) {
    skin.joints.push_back(static_cast<int>(n));
    std::array<float, 16> m{1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};
    m[12] = static_cast<float>(-rest_joint[n].x());
    m[13] = static_cast<float>(-rest_joint[n].y());
    m[14] = static_cast<float>(-rest_joint[n].z());
    inverse_bind.insert(inverse_bind.end(), m.begin(), m.end());
  }
  skin.inverseBindMatrices = buffer.addFloats(inverse_bind, TINYGLTF_TYPE_MAT4, 16, 0, false);
  model.skins.push_back(skin);

  tinygltf::Scene scene;
  scene.name = "imucap take";
  scene.nodes.push_back(0);
  tinygltf::Value::Object scene_extras;
  scene_extras["imucap_configuration"] = tinygltf::Value(marks.configuration);
  scene_extras["imucap_fps"] = tinygltf::Value(1.0 / params_.frame_time_s);
  scene.extras = tinygltf::Value(std::move(scene_extras));

  if (params_.skin_mesh) {
    const MeshData data = bodyMesh(skeleton_, b_, rest_joint);
    tinygltf::Primitive primitive;
    primitive.mode = TINYGLTF_MODE_TRIANGLES;
    primitive.attributes["POSITION"] =
        buffer.addFloats(data.positions, TINYGLTF_TYPE_VEC3, 3, TINYGLTF_TARGET_ARRAY_BUFFER, true);
    primitive.attributes["NORMAL"] =
        buffer.addFloats(data.normals, TINYGLTF_TYPE_VEC3, 3, TINYGLTF_TARGET_ARRAY_BUFFER, false);
    primitive.attributes["JOINTS_0"] =
        buffer.add(data.joints.data(), data.joints.size(), TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE, TINYGLTF_TYPE_VEC4,
                   data.joints.size() / 4, TINYGLTF_TARGET_ARRAY_BUFFER);
    primitive.attributes["WEIGHTS_0"] =
        buffer.addFloats(data.weights, TINYGLTF_TYPE_VEC4, 4, TINYGLTF_TARGET_ARRAY_BUFFER, false);
    primitive.indices =
        buffer.add(data.indices.data(), data.indices.size() * sizeof(std::uint16_t),
                   TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT, TINYGLTF_TYPE_SCALAR, data.indices.size(),
                   TINYGLTF_TARGET_ELEMENT_ARRAY_BUFFER);
    tinygltf::Material material;
    material.name = "Body";
    material.pbrMetallicRoughness.baseColorFactor = {0.72, 0.74, 0.78, 1.0};
    material.pbrMetallicRoughness.metallicFactor = 0.0;
    material.pbrMetallicRoughness.roughnessFactor = 0.8;
    model.materials.push_back(material);
    primitive.material = 0;
    tinygltf::Mesh mesh;
    mesh.name = "Body";
    mesh.primitives.push_back(std::move(primitive));
    model.meshes.push_back(std::move(mesh));
    tinygltf::Node body_node;
    body_node.name = "Body";
    body_node.mesh = 0;
    body_node.skin = 0;
    model.nodes.push_back(std::move(body_node));
    scene.nodes.push_back(static_cast<int>(kNodeCount));
  }
  model.scenes.push_back(std::move(scene));
  model.defaultScene = 0;

  // The take: one time line for every sampler.
  std::vector<float> times(frames_);
  for (std::size_t k = 0; k < frames_; ++k) {
    times[k] = static_cast<float>(static_cast<double>(k) * params_.frame_time_s);
  }
  tinygltf::Animation take;
  take.name = "take";
  const int input = buffer.addFloats(times, TINYGLTF_TYPE_SCALAR, 1, 0, true);
  const auto channel = [&](std::size_t node, const char* path, const std::vector<float>& values, int type,
                           std::size_t width) {
    tinygltf::AnimationSampler sampler;
    sampler.input = input;
    sampler.output = buffer.addFloats(values, type, width, 0, false);
    sampler.interpolation = "LINEAR";
    take.samplers.push_back(sampler);
    tinygltf::AnimationChannel c;
    c.sampler = static_cast<int>(take.samplers.size() - 1);
    c.target_node = static_cast<int>(node);
    c.target_path = path;
    take.channels.push_back(c);
  };
  channel(0, "translation", root_translation_, TINYGLTF_TYPE_VEC3, 3);
  for (std::size_t n = 0; n < kNodeCount; ++n) channel(n, "rotation", rotations_[n], TINYGLTF_TYPE_VEC4, 4);
  if (hand_translations) {
    channel(body::index(NodeId::LeftHand), "translation", hand_translation_[0], TINYGLTF_TYPE_VEC3, 3);
    channel(body::index(NodeId::RightHand), "translation", hand_translation_[1], TINYGLTF_TYPE_VEC3, 3);
  }
  model.animations.push_back(std::move(take));

  tinygltf::TinyGLTF writer;
  std::ostringstream out;
  const bool binary = format == GltfFormat::Binary;
  if (!writer.WriteGltfSceneToStream(&model, out, /*prettyPrint=*/!binary, binary) || !out) {
    return makeError(ErrorCode::Internal, "the glTF writer failed");
  }
  return out.str();
}

}  // namespace imucap::gltf
