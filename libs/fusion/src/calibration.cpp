#include "imucap/fusion/calibration.hpp"

#include <bit>
#include <cmath>
#include <string>

namespace imucap::fusion {
namespace {

constexpr std::size_t kHeaderSize = 8;
constexpr std::size_t kCrcSize = 4;
constexpr std::size_t kDoubleCountV1 = 3 + 3 + 3 + 3 + 9 + 4;
constexpr std::size_t kPayloadSizeV1 = 4 + 8 * kDoubleCountV1;
constexpr std::size_t kPayloadSize = kPayloadSizeV1 + 8 * 9;  // version 2 appends the gyroscope matrix

void putU16(std::vector<std::uint8_t>& out, std::uint16_t v) {
  out.push_back(static_cast<std::uint8_t>(v & 0xFFu));
  out.push_back(static_cast<std::uint8_t>(v >> 8));
}
void putU32(std::vector<std::uint8_t>& out, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) out.push_back(static_cast<std::uint8_t>((v >> (8 * i)) & 0xFFu));
}
void putF64(std::vector<std::uint8_t>& out, double d) {
  const auto v = std::bit_cast<std::uint64_t>(d);
  for (int i = 0; i < 8; ++i) out.push_back(static_cast<std::uint8_t>((v >> (8 * i)) & 0xFFu));
}

/// A bounds-checked little-endian reader over a blob already known to be long enough.
class Reader {
 public:
  explicit Reader(std::span<const std::uint8_t> b) : b_(b) {}
  std::uint16_t u16() {
    const auto v = static_cast<std::uint16_t>(b_[pos_] | (b_[pos_ + 1] << 8));
    pos_ += 2;
    return v;
  }
  std::uint32_t u32() {
    std::uint32_t v = 0;
    for (std::size_t i = 0; i < 4; ++i) v |= static_cast<std::uint32_t>(b_[pos_ + i]) << (8 * i);
    pos_ += 4;
    return v;
  }
  double f64() {
    std::uint64_t v = 0;
    for (std::size_t i = 0; i < 8; ++i) v |= static_cast<std::uint64_t>(b_[pos_ + i]) << (8 * i);
    pos_ += 8;
    return std::bit_cast<double>(v);
  }

 private:
  std::span<const std::uint8_t> b_;
  std::size_t pos_ = 0;
};

}  // namespace

ImuSample SensorCalibration::apply(const ImuSample& raw) const {
  ImuSample s = raw;
  s.gyr_rad_s = gyro_matrix * (raw.gyr_rad_s - gyro_bias_rad_s);
  s.acc_m_s2 = (raw.acc_m_s2 - acc_bias_m_s2).cwiseProduct(acc_scale);
  s.mag_uT = mag_matrix * (raw.mag_uT - mag_offset_uT);
  return s;
}

std::uint32_t crc32(std::span<const std::uint8_t> bytes) {
  std::uint32_t crc = 0xFFFFFFFFu;
  for (const std::uint8_t b : bytes) {
    crc ^= b;
    for (int k = 0; k < 8; ++k) crc = (crc >> 1) ^ (0xEDB88320u & (0u - (crc & 1u)));
  }
  return ~crc;
}

std::vector<std::uint8_t> encodeCalibration(const SensorCalibration& cal) {
  std::vector<std::uint8_t> out;
  out.reserve(kHeaderSize + kPayloadSize + kCrcSize);
  putU32(out, kCalibrationMagic);
  putU16(out, kCalibrationVersion);
  putU16(out, static_cast<std::uint16_t>(kPayloadSize));
  putU32(out, cal.flags);
  for (const Vec3* v : {&cal.gyro_bias_rad_s, &cal.acc_bias_m_s2, &cal.acc_scale, &cal.mag_offset_uT}) {
    for (int i = 0; i < 3; ++i) putF64(out, (*v)[i]);
  }
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) putF64(out, cal.mag_matrix(r, c));
  }
  putF64(out, cal.mag_field_norm_uT);
  putF64(out, cal.mag_dip_rad);
  putF64(out, cal.mag_fit_residual);
  putF64(out, cal.mag_fit_coverage);
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) putF64(out, cal.gyro_matrix(r, c));
  }
  putU32(out, crc32(out));
  return out;
}

Result<SensorCalibration> decodeCalibration(std::span<const std::uint8_t> blob) {
  if (blob.size() < kHeaderSize + kCrcSize) {
    return makeError(ErrorCode::Corrupt, "calibration blob too short (" + std::to_string(blob.size()) + " bytes)");
  }
  if (blob.size() > kMaxCalibrationBlobSize) {
    return makeError(ErrorCode::Corrupt, "calibration blob too long (" + std::to_string(blob.size()) + " bytes)");
  }
  Reader header(blob);
  if (header.u32() != kCalibrationMagic) return makeError(ErrorCode::Corrupt, "not a calibration blob (bad magic)");
  const std::uint16_t version = header.u16();
  const std::uint16_t payload = header.u16();
  if (version == 0 || version > kCalibrationVersion) {
    return makeError(ErrorCode::Unsupported,
                     "calibration blob version " + std::to_string(version) + " is not supported (this build reads " +
                         std::to_string(kCalibrationVersion) + " and older)");
  }
  const std::size_t expected = version == 1 ? kPayloadSizeV1 : kPayloadSize;
  if (payload != expected || blob.size() != kHeaderSize + payload + kCrcSize) {
    return makeError(ErrorCode::Corrupt,
                     "calibration blob has a wrong size for version " + std::to_string(version));
  }
  Reader tail(blob.subspan(kHeaderSize + payload));
  if (tail.u32() != crc32(blob.first(kHeaderSize + payload))) {
    return makeError(ErrorCode::Corrupt, "calibration blob checksum mismatch");
  }
  Reader r(blob.subspan(kHeaderSize));
  SensorCalibration cal;
  cal.flags = r.u32();
  for (Vec3* v : {&cal.gyro_bias_rad_s, &cal.acc_bias_m_s2, &cal.acc_scale, &cal.mag_offset_uT}) {
    for (int i = 0; i < 3; ++i) (*v)[i] = r.f64();
  }
  for (int row = 0; row < 3; ++row) {
    for (int c = 0; c < 3; ++c) cal.mag_matrix(row, c) = r.f64();
  }
  cal.mag_field_norm_uT = r.f64();
  cal.mag_dip_rad = r.f64();
  cal.mag_fit_residual = r.f64();
  cal.mag_fit_coverage = r.f64();
  if (version >= 2) {
    for (int row = 0; row < 3; ++row) {
      for (int c = 0; c < 3; ++c) cal.gyro_matrix(row, c) = r.f64();
    }
  }
  const bool finite = cal.gyro_bias_rad_s.allFinite() && cal.acc_bias_m_s2.allFinite() && cal.acc_scale.allFinite() &&
                      cal.mag_offset_uT.allFinite() && cal.mag_matrix.allFinite() && cal.gyro_matrix.allFinite() &&
                      std::isfinite(cal.mag_field_norm_uT) && std::isfinite(cal.mag_dip_rad) &&
                      std::isfinite(cal.mag_fit_residual) && std::isfinite(cal.mag_fit_coverage);
  if (!finite) return makeError(ErrorCode::Corrupt, "calibration blob holds non-finite values");
  return cal;
}

}  // namespace imucap::fusion
