#pragma once
// Export of a recording, through a replay (replay.hpp), to BVH, glTF and CSV.
//
// BVH: libs/body's BvhWriter (bvh_export.hpp: all 47 segments with Mixamo-style names, fingers, End Sites, Y up,
// centimetres, T-pose rest), resampled from the sensor rate to a fixed frame rate: output frame k shows the body at
// session time k / fps, each segment slerped and the root lerped between the two solved frames around that time.
// The root carries the pelvis position (root motion). With `driven_only`, every subtree without a segment that was
// driven (by its sensor, or a hand by a tracker pose) in some frame is left out; the ancestors of driven segments
// stay (docs/recording.md).
//
// glTF 2.0: libs/gltf's GltfWriter (gltf_export.hpp: the BVH export's 47 joints, names, hierarchy and rest
// offsets as nodes in metres, a skin over them, one animation with a rotation sampler per joint and the root's
// translation, the driven/undriven marks in the nodes' extras), resampled to `bvh_fps` as the BVH is. The file
// name's ending chooses the form: .glb binary, .gltf JSON with the buffer embedded (one file). `gltf_skin_mesh`
// adds a skinned box figure. The hands get translation samplers when one was placed apart from its arm.
//
// CSV: one row per solved frame, comma-separated, '.' decimals, a header line naming every column:
//   frame, sequence, t_s, root_x_m, root_y_m, root_z_m,
//   then per segment in node order, named by body::nodeName (pelvis, chest, head, left_shoulder, ...):
//   <name>_qw, <name>_qx, <name>_qy, <name>_qz (q_world_segment), <name>_x_m, <name>_y_m, <name>_z_m (its joint,
//   world ENU, metres), <name>_driven (1: its sensor drove it in this frame, 0: it followed the undriven rule),
//   then left_gesture, left_confidence, right_gesture, right_confidence (the stable gesture label, "" none, and the
//   classifier's confidence), then left_hand_placement, right_hand_placement (arm: at the end of the forearm,
//   place: at the configured place of a hand whose arm has no sensor, tracker: at a tracker's pose).
//
// The output is written to a temporary file beside it and renamed over it only when the export succeeded
// (output_file.hpp): a failed or cancelled export leaves an existing output as it was, and an output that is the
// recording itself (also through a link) is refused before anything is written.
//
// A damaged recording exports what was readable (every intact block); the summary's replay.damage says what was
// lost.

#include "imucap/core/result.hpp"
#include "imucap/core/time.hpp"
#include "imucap/runtime/replay.hpp"

#include <array>
#include <atomic>
#include <filesystem>
#include <functional>

namespace imucap::runtime {

struct ExportParams {
  double bvh_fps = 60.0;        ///< BVH and glTF frame rate, frames per second (1..1000)
  bool include_fingers = true;  ///< BVH: false ends the hands in an End Site
  bool overwrite = false;       ///< false: refuse to replace an existing output file (never the recording itself)
  /// BVH: leave out the subtrees that hold no driven segment (e.g. the legs of an upper-body suit); every ancestor
  /// of a driven segment stays. A segment counts as driven when its sensor drove it, or a tracker placed it (a
  /// hand), in at least one solved frame.
  bool driven_only = false;
  bool gltf_skin_mesh = false;  ///< glTF: add the skinned box figure ("Body")
  /// Called now and then with the fraction of the recording read (0..1), on the calling thread.
  std::function<void(double)> progress;
  /// When given and set, the export stops, leaves the output as it was and fails with Cancelled.
  const std::atomic<bool>* cancel = nullptr;
};

struct ExportSummary {
  ReplaySummary replay;
  std::uint64_t rows = 0;  ///< CSV rows or BVH / glTF frames written
  std::uint64_t bytes = 0; ///< bytes of the output file
  /// Per segment (node order): the solved frames in which its sensor drove it (in the others it followed the
  /// undriven rule), and in which it followed a tracker pose (hands only).
  std::array<std::uint64_t, kNodeCount> driven_frames{};
  std::array<std::uint64_t, kNodeCount> tracked_frames{};
  /// Per segment: the solved frames in which it was placed apart from its arm (a hand at its configured place or a
  /// tracker pose: kSegmentPlaced). A BVH with such frames gives both hand joints position channels.
  std::array<std::uint64_t, kNodeCount> placed_frames{};
  body::NodeMask exported;  ///< BVH: the segments written as joints (CSV, glTF: all)
  bool hand_positions = false;  ///< BVH: the hand joints have position channels (glTF: translation samplers)
};

/// Replays `recording` and writes a BVH file. Errors: the recording's (NotFound, Corrupt, ...), Io (output exists
/// or cannot be written), InvalidArgument (fps out of range, no frame in the recording, the output is the
/// recording or not a regular file).
Result<ExportSummary> exportBvh(const std::filesystem::path& recording, const std::filesystem::path& out,
                                const ExportParams& params, const Clock& clock);

/// Replays `recording` and writes a glTF file: `out` ends in .glb (binary) or .gltf (JSON). Errors as exportBvh's,
/// and InvalidArgument for another ending.
Result<ExportSummary> exportGltf(const std::filesystem::path& recording, const std::filesystem::path& out,
                                 const ExportParams& params, const Clock& clock);

/// Replays `recording` and writes a CSV file (see above).
Result<ExportSummary> exportCsv(const std::filesystem::path& recording, const std::filesystem::path& out,
                                const ExportParams& params, const Clock& clock);

/// The CSV header line (without the newline).
std::string csvHeader();

}  // namespace imucap::runtime
