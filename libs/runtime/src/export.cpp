// Export of a replayed recording to BVH and glTF (resampled to a fixed rate) and CSV (one row per solved frame).

#include "imucap/runtime/export.hpp"
#include "imucap/runtime/output_file.hpp"

#include "imucap/body/bvh_export.hpp"
#include "imucap/body/configuration.hpp"
#include "imucap/body/skeleton.hpp"
#include "imucap/gltf/gltf_export.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>

namespace imucap::runtime {
namespace {

namespace fs = std::filesystem;

/// The output of an export: written beside the target and renamed over it only when the export succeeded; never
/// the recording itself.
Result<std::unique_ptr<OutputFile>> createOutput(const fs::path& recording, const fs::path& out,
                                                 const ExportParams& params) {
  OutputFileParams file_params;
  file_params.overwrite = params.overwrite;
  file_params.inputs = {recording};
  return OutputFile::create(out, file_params);
}

/// Calls the progress callback when the read fraction moved by at least 1%.
class Progress {
 public:
  Progress(const ExportParams& params, const Replay& replay) : params_(params), replay_(replay) {}
  void update() {
    if (!params_.progress || replay_.fileBytes() == 0) return;
    const double f = static_cast<double>(replay_.bytesRead()) / static_cast<double>(replay_.fileBytes());
    if (f - last_ >= 0.01) {
      last_ = f;
      params_.progress(std::min(f, 1.0));
    }
  }
  void done() {
    if (params_.progress) params_.progress(1.0);
  }

 private:
  const ExportParams& params_;
  const Replay& replay_;
  double last_ = -1.0;
};

struct Pose {
  double t_s = 0.0;
  body::SegmentOrientations q{};
  Vec3 root_m = Vec3::Zero();
  std::array<Vec3, kNodeCount> joint_m{};
};

void take(const Snapshot& s, Pose& out) {
  out.t_s = s.t_s;
  for (std::size_t n = 0; n < kNodeCount; ++n) {
    out.q[n] = s.segments[n].q_world_segment;
    out.joint_m[n] = s.segments[n].joint_m;
  }
  out.root_m = s.root_m;
}

Pose blend(const Pose& a, const Pose& b, double t_s) {
  const double span = b.t_s - a.t_s;
  const double u = span > 0.0 ? std::clamp((t_s - a.t_s) / span, 0.0, 1.0) : 1.0;
  Pose out;
  out.t_s = t_s;
  for (std::size_t n = 0; n < kNodeCount; ++n) {
    out.q[n] = Quat::slerp(a.q[n], b.q[n], u);
    out.joint_m[n] = a.joint_m[n] + u * (b.joint_m[n] - a.joint_m[n]);
  }
  out.root_m = a.root_m + u * (b.root_m - a.root_m);
  return out;
}

std::string csvNumber(double v) { return fmt::format("{:.9g}", v); }

/// Counts, per segment, the frames it was driven by its sensor and the frames it followed a tracker.
void countDriven(const Snapshot& s, ExportSummary& summary) {
  for (std::size_t n = 0; n < kNodeCount; ++n) {
    if (s.segments[n].flags & kSegmentDriven) ++summary.driven_frames[n];
    if (s.segments[n].flags & kSegmentTracked) ++summary.tracked_frames[n];
    if (s.segments[n].flags & kSegmentPlaced) ++summary.placed_frames[n];
  }
}

/// The segments driven by a sensor or a tracker in at least one frame.
body::NodeMask drivenNodes(const ExportSummary& summary) {
  body::NodeMask out;
  for (std::size_t n = 0; n < kNodeCount; ++n) {
    if (summary.driven_frames[n] > 0 || summary.tracked_frames[n] > 0) out.set(n);
  }
  return out;
}

const char* placementOf(const SegmentSnapshot& hand) {
  if (hand.flags & kSegmentTracked) return "tracker";
  if (hand.flags & kSegmentPlaced) return "place";
  return "arm";
}

Status checkRate(const ExportParams& params) {
  if (!(params.bvh_fps >= 1.0 && params.bvh_fps <= 1000.0)) {
    return makeError(ErrorCode::InvalidArgument, fmt::format("frame rate {} outside 1..1000", params.bvh_fps));
  }
  return {};
}

/// Replays the recording and calls `emit` with the body at every output frame k, at session time k / fps: each
/// segment slerped and the root lerped between the two solved frames around that time. Fills the summary's replay,
/// counts and hand_positions; returns the frames emitted (InvalidArgument when none).
Result<std::uint64_t> resample(const fs::path& recording, Replay& replay, const ExportParams& params,
                               const Clock& clock, ExportSummary& result,
                               const std::function<void(const Pose&)>& emit) {
  Progress progress(params, replay);
  Pose previous;
  Pose current;
  bool have = false;
  std::uint64_t next_frame = 0;  // output frame k is at k / fps
  const auto callback = [&](const Snapshot& s) {
    countDriven(s, result);
    take(s, current);
    if (!have) {
      have = true;
      previous = current;
    }
    for (;;) {
      const double t = static_cast<double>(next_frame) / params.bvh_fps;
      if (t > current.t_s) break;
      emit(blend(previous, current, t));
      ++next_frame;
    }
    previous = current;
    progress.update();
    return true;
  };
  auto summary = replay.run(callback, clock, params.cancel);
  if (!summary) return std::move(summary).error();
  if (summary->cancelled) return makeError(ErrorCode::Cancelled, "export cancelled");
  if (next_frame == 0) {
    return makeError(ErrorCode::InvalidArgument, recording.string() + ": no frame to export");
  }
  result.replay = std::move(*summary);
  result.hand_positions = std::any_of(result.placed_frames.begin(), result.placed_frames.end(),
                                      [](std::uint64_t f) { return f > 0; });
  return next_frame;
}

}  // namespace

std::string csvHeader() {
  std::string h = "frame,sequence,t_s,root_x_m,root_y_m,root_z_m";
  for (std::size_t n = 0; n < kNodeCount; ++n) {
    const std::string_view name = body::nodeName(body::nodeAt(n));
    for (const char* c : {"qw", "qx", "qy", "qz"}) h += fmt::format(",{}_{}", name, c);
    for (const char* c : {"x_m", "y_m", "z_m", "driven"}) h += fmt::format(",{}_{}", name, c);
  }
  h += ",left_gesture,left_confidence,right_gesture,right_confidence,left_hand_placement,right_hand_placement";
  return h;
}

Result<ExportSummary> exportBvh(const fs::path& recording, const fs::path& out, const ExportParams& params,
                                const Clock& clock) {
  if (Status s = checkRate(params); !s) return std::move(s).error();
  auto replay = Replay::open(recording);
  if (!replay) return std::move(replay).error();
  auto output = createOutput(recording, out, params);
  if (!output) return std::move(output).error();
  OutputFile& file = **output;

  const body::Skeleton skeleton((*replay)->solverParams().profile);
  body::BvhExportParams bvh_params;
  bvh_params.frame_time_s = 1.0 / params.bvh_fps;
  bvh_params.include_fingers = params.include_fingers;
  // Written with the hands' positions; they stay in the file only when a hand was placed apart from its arm.
  bvh_params.hand_positions = true;
  body::BvhWriter writer(skeleton, bvh_params);

  ExportSummary result;
  auto frames = resample(recording, **replay, params, clock, result,
                         [&](const Pose& p) { writer.addFrame(p.q, p.root_m, &p.joint_m); });
  if (!frames) return std::move(frames).error();
  const body::NodeMask keep = params.driven_only ? drivenNodes(result) : body::allNodesMask();
  result.exported = writer.jointsOf(keep);
  auto text = body::formatBvh(writer.clipOf(keep, result.hand_positions));
  if (!text) return std::move(text).error();
  file.write(*text);
  if (Status s = file.commit(); !s) return std::move(s).error();
  if (params.progress) params.progress(1.0);
  result.rows = *frames;
  result.bytes = file.bytes();
  return result;
}

Result<ExportSummary> exportGltf(const fs::path& recording, const fs::path& out, const ExportParams& params,
                                 const Clock& clock) {
  if (Status s = checkRate(params); !s) return std::move(s).error();
  const std::string ending = out.extension().string();
  if (ending != ".glb" && ending != ".gltf") {
    return makeError(ErrorCode::InvalidArgument,
                     out.string() + ": a glTF file's name ends in .glb (binary) or .gltf (JSON)");
  }
  auto replay = Replay::open(recording);
  if (!replay) return std::move(replay).error();
  auto output = createOutput(recording, out, params);
  if (!output) return std::move(output).error();
  OutputFile& file = **output;

  const body::Skeleton skeleton((*replay)->solverParams().profile);
  gltf::GltfExportParams gltf_params;
  gltf_params.frame_time_s = 1.0 / params.bvh_fps;
  gltf_params.skin_mesh = params.gltf_skin_mesh;
  gltf::GltfWriter writer(skeleton, gltf_params);

  ExportSummary result;
  auto frames = resample(recording, **replay, params, clock, result,
                         [&](const Pose& p) { writer.addFrame(p.q, p.root_m, &p.joint_m); });
  if (!frames) return std::move(frames).error();
  result.exported = body::allNodesMask();
  gltf::SegmentMarks marks;
  const auto solved = static_cast<double>(result.replay.frames);
  body::NodeMask always;
  for (std::size_t n = 0; n < kNodeCount; ++n) {
    marks.driven_fraction[n] = static_cast<double>(result.driven_frames[n]) / solved;
    marks.tracked_fraction[n] = static_cast<double>(result.tracked_frames[n]) / solved;
    if (result.driven_frames[n] == result.replay.frames) always.set(n);
  }
  for (const body::SuitConfiguration c : body::kSuitConfigurations) {
    if (body::nodesOf(c) == always) marks.configuration = std::string(body::toString(c));
  }
  auto bytes = writer.serialize(ending == ".glb" ? gltf::GltfFormat::Binary : gltf::GltfFormat::Json, marks,
                                result.hand_positions);
  if (!bytes) return std::move(bytes).error();
  file.write(*bytes);
  if (Status s = file.commit(); !s) return std::move(s).error();
  if (params.progress) params.progress(1.0);
  result.rows = *frames;
  result.bytes = file.bytes();
  return result;
}

Result<ExportSummary> exportCsv(const fs::path& recording, const fs::path& out, const ExportParams& params,
                                const Clock& clock) {
  auto replay = Replay::open(recording);
  if (!replay) return std::move(replay).error();
  auto output = createOutput(recording, out, params);
  if (!output) return std::move(output).error();
  OutputFile& file = **output;
  file.write(csvHeader() + "\n");

  Progress progress(params, **replay);
  ExportSummary result;
  std::uint64_t rows = 0;
  std::string line;
  const auto callback = [&](const Snapshot& s) {
    countDriven(s, result);
    line.clear();
    line += fmt::format("{},{},{},{},{},{}", s.frame_index, s.sequence, csvNumber(s.t_s), csvNumber(s.root_m.x()),
                        csvNumber(s.root_m.y()), csvNumber(s.root_m.z()));
    for (const SegmentSnapshot& seg : s.segments) {
      const Quat& q = seg.q_world_segment;
      line += fmt::format(",{},{},{},{},{},{},{},{}", csvNumber(q.w()), csvNumber(q.x()), csvNumber(q.y()),
                          csvNumber(q.z()), csvNumber(seg.joint_m.x()), csvNumber(seg.joint_m.y()),
                          csvNumber(seg.joint_m.z()), (seg.flags & kSegmentDriven) != 0 ? 1 : 0);
    }
    for (const HandSnapshot& hand : s.hands) {
      // Labels are identifiers (letters, digits, '_', '-'); anything else is replaced so the CSV stays simple.
      std::string label(hand.gesture_label, ::strnlen(hand.gesture_label, kLabelSize));
      for (char& c : label) {
        if (c == ',' || c == '"' || c == '\n' || c == '\r') c = '_';
      }
      line += fmt::format(",{},{}", label, csvNumber(static_cast<double>(hand.confidence)));
    }
    line += fmt::format(",{},{}", placementOf(s.segments[body::index(body::NodeId::LeftHand)]),
                        placementOf(s.segments[body::index(body::NodeId::RightHand)]));
    line += '\n';
    file.write(line);
    ++rows;
    progress.update();
    return true;
  };
  auto summary = (*replay)->run(callback, clock, params.cancel);
  if (!summary) return std::move(summary).error();
  if (summary->cancelled) return makeError(ErrorCode::Cancelled, "export cancelled");
  if (Status s = file.commit(); !s) return std::move(s).error();
  progress.done();
  result.replay = std::move(*summary);
  result.rows = rows;
  result.bytes = file.bytes();
  result.exported = body::allNodesMask();
  return result;
}

}  // namespace imucap::runtime
