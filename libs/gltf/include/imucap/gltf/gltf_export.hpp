#pragma once
// glTF 2.0 export of our skeleton and its motion, built with tinygltf (Debian's libtinygltf-dev) and written as
// one binary file (.glb) or one JSON file with its buffer embedded as a base64 data URI (.gltf).
//
// What the file holds (docs/recording.md, "glTF"):
// - 47 nodes, one per segment in NodeId order (node i is NodeId i), named as the BVH export names its joints
//   (bvh_export.hpp: Hips, Spine, Head, LeftShoulder, LeftArm, ..., LeftHandIndex1..3, ...), in the same
//   hierarchy with the same rest offsets, in metres. Their rest pose (translation only, no rotation) is the
//   T-pose. Hips is the scene's root.
// - One skin over the 47 nodes (joints in node order, skeleton Hips, inverse bind matrices of the T-pose), so
//   that importers build an armature (Blender) or bones (three.js) from them. With `skin_mesh`, a mesh node
//   "Body" beside Hips: one box per segment from its joint to its child's joint or its free end, every vertex
//   bound to its segment alone (JOINTS_0, WEIGHTS_0), so the take shows as a figure.
// - One animation "take": per node one rotation sampler (its rotation relative to its parent, LINEAR), a
//   translation sampler on Hips (root motion: the pelvis joint), and, when hands are placed apart from their arms
//   (`hand_translations`), translation samplers on both hands. Every sampler shares one input: frame k at
//   k * frame_time_s.
// - Extras: on every node `imucap_segment` (body::nodeName), `imucap_driven` (its sensor drove it, or a tracker
//   placed it, in at least one frame), `imucap_driven_fraction` (of the solved frames driven by its sensor),
//   `imucap_tracked_fraction` (placed by a tracker; hands only, when above 0); on the scene
//   `imucap_configuration` (the suit configuration whose segments were driven throughout, "" when none is) and
//   `imucap_fps`.
//
// Frames: glTF is Y up, metres, +Z the asset's front, which is the BVH export's frame (bvh_export.hpp) in metres:
// a world ENU vector v maps to C v with C = B * Rz(-psi) (psi the forward heading, default north), B the body axes
// (x forward, y left, z up) to (Z, X, Y). A segment's global rotation is G = C * q_world_segment * B^-1; its node
// rotation is G_parent^-1 * G; the Hips translation is C * (the pelvis joint).

#include "imucap/body/kinematics.hpp"
#include "imucap/body/skeleton.hpp"
#include "imucap/core/math.hpp"
#include "imucap/core/result.hpp"

#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace imucap::gltf {

enum class GltfFormat : std::uint8_t {
  Binary,  ///< .glb: the JSON chunk and one binary chunk
  Json,    ///< .gltf: JSON, the buffer embedded as a data URI (one file, no side-car .bin)
};

struct GltfExportParams {
  /// World heading (counter-clockwise from east, radians) that becomes the file's +Z (front). Default north.
  double forward_heading_rad = 0.5 * kPi;
  double frame_time_s = 1.0 / 60.0;  ///< time between frames, seconds (> 0)
  bool skin_mesh = false;            ///< add the "Body" mesh: one box per segment, skinned to it
};

/// What each segment did over the take, for the nodes' extras (fractions of the solved frames, 0..1).
struct SegmentMarks {
  std::array<double, body::kNodeCount> driven_fraction{};   ///< driven by its own sensor
  std::array<double, body::kNodeCount> tracked_fraction{};  ///< placed by a tracker pose (hands)
  std::string configuration;  ///< the suit configuration driven throughout ("full", "upper", ...; "" none)
};

/// Builds a glTF take of our skeleton frame by frame.
class GltfWriter {
 public:
  explicit GltfWriter(const body::Skeleton& skeleton, GltfExportParams params = {});

  /// Appends one frame: world segment orientations, the pelvis joint position (metres, ENU) and, for the hands'
  /// translations, every joint's position (metres, ENU; without it the hands sit at their rest offsets).
  void addFrame(const body::SegmentOrientations& q_world_segment, const Vec3& root_m,
                const std::array<Vec3, body::kNodeCount>* joint_m = nullptr);
  std::size_t frameCount() const { return frames_; }

  /// The file's bytes. `hand_translations` adds the hands' translation samplers. InvalidArgument without a frame.
  Result<std::string> serialize(GltfFormat format, const SegmentMarks& marks, bool hand_translations) const;

  /// World ENU (metres) to glTF (metres), and a segment's orientation to its glTF global rotation.
  Vec3 toGltfPosition(const Vec3& world_m) const { return c_ * world_m; }
  Quat toGltfRotation(const Quat& q_world_segment) const { return c_ * q_world_segment * b_.inverse(); }
  /// A node's rest translation (from its parent's joint; the Hips': from the floor point), metres, glTF axes.
  Vec3 restTranslation(body::NodeId node) const { return b_ * skeleton_.jointOffset(node); }

 private:
  body::Skeleton skeleton_;
  GltfExportParams params_;
  Quat c_;  ///< world -> glTF
  Quat b_;  ///< body -> glTF
  std::size_t frames_ = 0;
  /// Per node, per frame: the rotation relative to the parent (x, y, z, w), kept on one hemisphere from frame to
  /// frame so that interpolation takes the short way.
  std::array<std::vector<float>, body::kNodeCount> rotations_;
  std::vector<float> root_translation_;                 ///< per frame x, y, z
  std::array<std::vector<float>, 2> hand_translation_;  ///< left, right: per frame x, y, z
};

}  // namespace imucap::gltf
