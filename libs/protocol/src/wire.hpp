#pragma once
// Little-endian byte packing for the codec: a bounded reader over a received span and two writers (into a growing
// vector for encode(), into a caller's span for the allocation-free data frame path). Internal to libs/protocol.

#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

namespace imucap::protocol::wire {

inline void storeLe16(std::uint8_t* p, std::uint16_t v) noexcept {
  p[0] = static_cast<std::uint8_t>(v);
  p[1] = static_cast<std::uint8_t>(v >> 8);
}
inline void storeLe32(std::uint8_t* p, std::uint32_t v) noexcept {
  for (int i = 0; i < 4; ++i) {
    p[i] = static_cast<std::uint8_t>(v >> (8 * i));
  }
}
inline void storeLe64(std::uint8_t* p, std::uint64_t v) noexcept {
  for (int i = 0; i < 8; ++i) {
    p[i] = static_cast<std::uint8_t>(v >> (8 * i));
  }
}
inline std::uint16_t loadLe16(const std::uint8_t* p) noexcept {
  return static_cast<std::uint16_t>(p[0] | p[1] << 8);
}
inline std::uint32_t loadLe32(const std::uint8_t* p) noexcept {
  return std::uint32_t{p[0]} | std::uint32_t{p[1]} << 8 | std::uint32_t{p[2]} << 16 | std::uint32_t{p[3]} << 24;
}
inline std::uint64_t loadLe64(const std::uint8_t* p) noexcept {
  return std::uint64_t{loadLe32(p)} | std::uint64_t{loadLe32(p + 4)} << 32;
}

/// Reads fields in order; every read checks the remaining length first and returns false when it runs out
/// (the value is then left untouched).
class Reader {
 public:
  explicit Reader(std::span<const std::uint8_t> bytes) noexcept : bytes_(bytes) {}

  std::size_t remaining() const noexcept { return bytes_.size() - pos_; }
  bool atEnd() const noexcept { return pos_ == bytes_.size(); }

  bool u8(std::uint8_t& v) noexcept {
    if (remaining() < 1) return false;
    v = bytes_[pos_++];
    return true;
  }
  bool i8(std::int8_t& v) noexcept {
    std::uint8_t raw = 0;
    if (!u8(raw)) return false;
    v = static_cast<std::int8_t>(raw);
    return true;
  }
  bool u16(std::uint16_t& v) noexcept {
    if (remaining() < 2) return false;
    v = loadLe16(bytes_.data() + pos_);
    pos_ += 2;
    return true;
  }
  bool i16(std::int16_t& v) noexcept {
    std::uint16_t raw = 0;
    if (!u16(raw)) return false;
    v = static_cast<std::int16_t>(raw);
    return true;
  }
  bool u32(std::uint32_t& v) noexcept {
    if (remaining() < 4) return false;
    v = loadLe32(bytes_.data() + pos_);
    pos_ += 4;
    return true;
  }
  bool u64(std::uint64_t& v) noexcept {
    if (remaining() < 8) return false;
    v = loadLe64(bytes_.data() + pos_);
    pos_ += 8;
    return true;
  }
  /// The next n bytes as a span, or false when fewer remain.
  bool bytes(std::size_t n, std::span<const std::uint8_t>& out) noexcept {
    if (remaining() < n) return false;
    out = bytes_.subspan(pos_, n);
    pos_ += n;
    return true;
  }

 private:
  std::span<const std::uint8_t> bytes_;
  std::size_t pos_ = 0;
};

/// Appends fields to a vector.
class VectorWriter {
 public:
  explicit VectorWriter(std::vector<std::uint8_t>& out) : out_(out) {}

  void u8(std::uint8_t v) { out_.push_back(v); }
  void i8(std::int8_t v) { out_.push_back(static_cast<std::uint8_t>(v)); }
  void u16(std::uint16_t v) { append<2>([v](std::uint8_t* p) { storeLe16(p, v); }); }
  void i16(std::int16_t v) { u16(static_cast<std::uint16_t>(v)); }
  void u32(std::uint32_t v) { append<4>([v](std::uint8_t* p) { storeLe32(p, v); }); }
  void u64(std::uint64_t v) { append<8>([v](std::uint8_t* p) { storeLe64(p, v); }); }
  void bytes(std::span<const std::uint8_t> b) { out_.insert(out_.end(), b.begin(), b.end()); }

 private:
  template <std::size_t N, typename Store>
  void append(Store store) {
    const std::size_t at = out_.size();
    out_.resize(at + N);
    store(out_.data() + at);
  }
  std::vector<std::uint8_t>& out_;
};

/// Writes fields into a span the caller sized beforehand (no bounds checks: the caller checks the total once).
class SpanWriter {
 public:
  explicit SpanWriter(std::uint8_t* out) noexcept : p_(out) {}

  void u8(std::uint8_t v) noexcept { *p_++ = v; }
  void u16(std::uint16_t v) noexcept { storeLe16(p_, v); p_ += 2; }
  void i16(std::int16_t v) noexcept { u16(static_cast<std::uint16_t>(v)); }
  void u32(std::uint32_t v) noexcept { storeLe32(p_, v); p_ += 4; }
  void u64(std::uint64_t v) noexcept { storeLe64(p_, v); p_ += 8; }

 private:
  std::uint8_t* p_;
};

}  // namespace imucap::protocol::wire
