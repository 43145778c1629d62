// OSC 1.0 encoding of VMC frames: big-endian int32/float32, NUL-terminated strings padded to 4 bytes, bundles
// "#bundle" + timetag + size-prefixed elements (docs/vmc.md, "Wire").

#include "imucap/runtime/vmc.hpp"

#include <algorithm>
#include <bit>
#include <cstring>

namespace imucap::runtime {
namespace {

constexpr std::uint64_t kTimetagImmediately = 1;

/// Appends OSC atoms to a byte buffer (which keeps its capacity between frames).
class OscWriter {
 public:
  explicit OscWriter(std::vector<std::uint8_t>& out) : out_(out) {}

  void string(std::string_view text) {
    out_.insert(out_.end(), text.begin(), text.end());
    const std::size_t padded = (text.size() / 4 + 1) * 4;  // at least one NUL
    out_.insert(out_.end(), padded - text.size(), std::uint8_t{0});
  }
  void int32(std::int32_t value) { uint32(static_cast<std::uint32_t>(value)); }
  void float32(float value) { uint32(std::bit_cast<std::uint32_t>(value)); }
  void float32(double value) { float32(static_cast<float>(value)); }
  void uint32(std::uint32_t value) {
    for (int shift = 24; shift >= 0; shift -= 8) out_.push_back(static_cast<std::uint8_t>(value >> shift));
  }
  void uint64(std::uint64_t value) {
    uint32(static_cast<std::uint32_t>(value >> 32));
    uint32(static_cast<std::uint32_t>(value));
  }
  /// Overwrites a big-endian uint32 at `offset` (a bundle element's size, once known).
  void patch(std::size_t offset, std::uint32_t value) {
    for (std::size_t i = 0; i < 4; ++i) out_[offset + i] = static_cast<std::uint8_t>(value >> (24 - 8 * i));
  }
  std::size_t size() const { return out_.size(); }

 private:
  std::vector<std::uint8_t>& out_;
};

/// Fills `datagrams` with bundles, starting a new one whenever the next message would not fit.
class BundlePacker {
 public:
  BundlePacker(std::size_t max_bytes, std::vector<std::vector<std::uint8_t>>& datagrams)
      : max_bytes_(max_bytes), datagrams_(datagrams) {}

  /// Writes one message: `body` appends its type tags and arguments after the address.
  template <typename Body>
  void message(std::string_view address, std::size_t message_bytes, Body&& body) {
    if (count_ == 0 || current().size() + 4 + message_bytes > max_bytes_) openBundle();
    OscWriter writer(current());
    const std::size_t size_at = writer.size();
    writer.uint32(0);
    writer.string(address);
    body(writer);
    writer.patch(size_at, static_cast<std::uint32_t>(writer.size() - size_at - 4));
  }
  void finish() { datagrams_.resize(count_); }

 private:
  std::vector<std::uint8_t>& current() { return datagrams_[count_ - 1]; }
  void openBundle() {
    if (datagrams_.size() <= count_) datagrams_.emplace_back();
    ++count_;
    current().clear();
    OscWriter writer(current());
    writer.string("#bundle");
    writer.uint64(kTimetagImmediately);
  }

  std::size_t max_bytes_;
  std::vector<std::vector<std::uint8_t>>& datagrams_;
  std::size_t count_ = 0;
};

constexpr std::size_t paddedSize(std::size_t text_bytes) { return (text_bytes / 4 + 1) * 4; }

constexpr std::string_view kOk = "/VMC/Ext/OK";
constexpr std::string_view kTime = "/VMC/Ext/T";
constexpr std::string_view kRoot = "/VMC/Ext/Root/Pos";
constexpr std::string_view kBone = "/VMC/Ext/Bone/Pos";
constexpr std::string_view kTransformTags = ",sfffffff";

/// Bytes of a transform message ("name" + position + rotation).
constexpr std::size_t transformBytes(std::string_view address, std::string_view name) {
  return paddedSize(address.size()) + paddedSize(kTransformTags.size()) + paddedSize(name.size()) + 7 * 4;
}

void transform(OscWriter& writer, std::string_view name, const Vec3& position, const Quat& rotation) {
  writer.string(kTransformTags);
  writer.string(name);
  writer.float32(position.x());
  writer.float32(position.y());
  writer.float32(position.z());
  writer.float32(rotation.x());
  writer.float32(rotation.y());
  writer.float32(rotation.z());
  writer.float32(rotation.w());
}

}  // namespace

void encodeVmcFrame(const VmcFrame& frame, std::size_t max_datagram_bytes,
                    std::vector<std::vector<std::uint8_t>>& datagrams) {
  const std::size_t max_bytes = std::clamp(max_datagram_bytes, kVmcMinDatagramBytes, kVmcMaxDatagramBytes);
  BundlePacker packer(max_bytes, datagrams);
  packer.message(kOk, paddedSize(kOk.size()) + paddedSize(5) + 4 * 4, [&](OscWriter& w) {
    w.string(",iiii");
    w.int32(frame.loaded);
    w.int32(frame.calibration_state);
    w.int32(frame.calibration_mode);
    w.int32(frame.tracking);
  });
  packer.message(kTime, paddedSize(kTime.size()) + paddedSize(2) + 4, [&](OscWriter& w) {
    w.string(",f");
    w.float32(frame.time_s);
  });
  if (frame.loaded != 0) {
    packer.message(kRoot, transformBytes(kRoot, "root"),
                   [&](OscWriter& w) { transform(w, "root", frame.root_position, frame.root_rotation); });
    for (const VmcBone& bone : frame.bones) {
      if (frame.omit_undriven && !bone.driven) continue;
      packer.message(kBone, transformBytes(kBone, bone.name),
                     [&](OscWriter& w) { transform(w, bone.name, bone.position, bone.rotation); });
    }
  }
  packer.finish();
}

}  // namespace imucap::runtime
