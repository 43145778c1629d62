#include "flash_store.hpp"

#include "imucap/core/bytes.hpp"
#include "imucap/core/crc.hpp"
#include "imucap/protocol/codec.hpp"

#include <nlohmann/json.hpp>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fcntl.h>
#include <fstream>
#include <sstream>
#include <unistd.h>

namespace imucap::sim {
namespace {

constexpr const char* kFormatName = "imucap-sim-flash";
constexpr int kFormatVersion = 1;
constexpr char kHexDigits[] = "0123456789abcdef";

std::uint32_t blobsCrc(const CalibrationBlobs& blobs) {
  std::vector<std::uint8_t> bytes;
  ByteWriter w(bytes);
  for (std::size_t c = 0; c < blobs.size(); ++c) {
    const auto& blob = blobs[c];
    if (blob.empty()) continue;
    w.u8(static_cast<std::uint8_t>(c));
    w.u16(static_cast<std::uint16_t>(blob.size()));  // at most kMaxCalibrationBlob
    w.bytes(blob);
  }
  return crc32c(bytes);
}

std::string toHex(const std::vector<std::uint8_t>& bytes) {
  std::string out;
  out.reserve(bytes.size() * 2);
  for (std::uint8_t b : bytes) {
    out.push_back(kHexDigits[b >> 4]);
    out.push_back(kHexDigits[b & 0x0F]);
  }
  return out;
}

int hexDigit(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

bool fromHex(const std::string& text, std::vector<std::uint8_t>& out) {
  if (text.size() % 2 != 0) return false;
  out.clear();
  out.reserve(text.size() / 2);
  for (std::size_t i = 0; i < text.size(); i += 2) {
    const int hi = hexDigit(text[i]);
    const int lo = hexDigit(text[i + 1]);
    if (hi < 0 || lo < 0) return false;
    out.push_back(static_cast<std::uint8_t>(hi * 16 + lo));
  }
  return true;
}

std::string crcText(std::uint32_t crc) {
  char buf[16];
  std::snprintf(buf, sizeof buf, "0x%08x", crc);
  return buf;
}

Error corrupt(const std::string& why) { return makeError(ErrorCode::Corrupt, why); }

Error ioError(const std::string& what, const std::filesystem::path& path, int err) {
  return makeError(ErrorCode::Io, what + " " + path.string() + ": " + std::strerror(err));
}

/// Closes a file descriptor when it goes out of scope.
class FdGuard {
 public:
  explicit FdGuard(int fd) : fd_(fd) {}
  ~FdGuard() {
    if (fd_ >= 0) ::close(fd_);
  }
  FdGuard(const FdGuard&) = delete;
  FdGuard& operator=(const FdGuard&) = delete;
  int get() const { return fd_; }
  /// Closes now; returns the errno of a failed close, 0 on success.
  int close() {
    const int rc = ::close(fd_);
    fd_ = -1;
    return rc == 0 ? 0 : errno;
  }

 private:
  int fd_;
};

Status writeDurably(const std::filesystem::path& file, const std::string& text) {
  std::filesystem::path tmp = file;
  tmp += ".tmp";
  FdGuard fd(::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644));
  if (fd.get() < 0) return ioError("cannot create", tmp, errno);
  std::size_t written = 0;
  while (written < text.size()) {
    const ssize_t n = ::write(fd.get(), text.data() + written, text.size() - written);
    if (n < 0) {
      if (errno == EINTR) continue;
      const int err = errno;
      ::unlink(tmp.c_str());
      return ioError("cannot write", tmp, err);
    }
    written += static_cast<std::size_t>(n);
  }
  if (::fsync(fd.get()) != 0) {
    const int err = errno;
    ::unlink(tmp.c_str());
    return ioError("cannot sync", tmp, err);
  }
  if (const int err = fd.close(); err != 0) {
    ::unlink(tmp.c_str());
    return ioError("cannot close", tmp, err);
  }
  if (::rename(tmp.c_str(), file.c_str()) != 0) {
    const int err = errno;
    ::unlink(tmp.c_str());
    return ioError("cannot replace", file, err);
  }
  // Make the rename itself durable.
  std::filesystem::path dir = file.parent_path();
  if (dir.empty()) dir = ".";
  FdGuard dir_fd(::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC));
  if (dir_fd.get() >= 0 && ::fsync(dir_fd.get()) != 0 && errno != EINVAL) {
    return ioError("cannot sync directory", dir, errno);
  }
  return ok();
}

}  // namespace

std::string serialiseFlash(const CalibrationBlobs& blobs) {
  nlohmann::ordered_json doc;
  doc["format"] = kFormatName;
  doc["version"] = kFormatVersion;
  nlohmann::ordered_json channels = nlohmann::ordered_json::array();
  for (std::size_t c = 0; c < blobs.size(); ++c) {
    if (blobs[c].empty()) continue;
    nlohmann::ordered_json entry;
    entry["channel"] = c;
    entry["blob"] = toHex(blobs[c]);
    channels.push_back(std::move(entry));
  }
  doc["channels"] = std::move(channels);
  doc["crc32c"] = crcText(blobsCrc(blobs));
  return doc.dump(2) + "\n";
}

Result<CalibrationBlobs> parseFlash(const std::string& text) {
  const nlohmann::json doc = nlohmann::json::parse(text, nullptr, /*allow_exceptions=*/false);
  if (doc.is_discarded()) return corrupt("not valid JSON");
  if (!doc.is_object()) return corrupt("not a JSON object");
  const auto format = doc.find("format");
  if (format == doc.end() || !format->is_string() || format->get<std::string>() != kFormatName) {
    return corrupt(std::string("\"format\" is not \"") + kFormatName + "\"");
  }
  const auto version = doc.find("version");
  if (version == doc.end() || !version->is_number_integer()) return corrupt("no integer \"version\"");
  if (version->get<std::int64_t>() != kFormatVersion) {
    return corrupt("version " + std::to_string(version->get<std::int64_t>()) + " (this build reads version 1)");
  }
  const auto channels = doc.find("channels");
  if (channels == doc.end() || !channels->is_array()) return corrupt("no \"channels\" array");
  CalibrationBlobs blobs{};
  for (const auto& entry : *channels) {
    if (!entry.is_object()) return corrupt("a \"channels\" entry is not an object");
    const auto ch = entry.find("channel");
    const auto blob = entry.find("blob");
    if (ch == entry.end() || !ch->is_number_unsigned()) return corrupt("an entry without an unsigned \"channel\"");
    if (blob == entry.end() || !blob->is_string()) return corrupt("an entry without a \"blob\" string");
    const auto value = ch->get<std::uint64_t>();
    if (value >= protocol::kChannelCount) return corrupt("channel " + std::to_string(value) + " is not below 47");
    const auto channel = static_cast<std::size_t>(value);  // below 47: fits size_t on 32-bit boards too
    if (!blobs[channel].empty()) return corrupt("channel " + std::to_string(channel) + " appears twice");
    std::vector<std::uint8_t> bytes;
    if (!fromHex(blob->get<std::string>(), bytes)) {
      return corrupt("the blob of channel " + std::to_string(channel) + " is not hex");
    }
    if (bytes.empty() || bytes.size() > protocol::kMaxCalibrationBlob) {
      return corrupt("the blob of channel " + std::to_string(channel) + " has " + std::to_string(bytes.size()) +
                     " bytes (1..1024 allowed)");
    }
    blobs[channel] = std::move(bytes);
  }
  const auto crc = doc.find("crc32c");
  if (crc == doc.end() || !crc->is_string()) return corrupt("no \"crc32c\" string");
  const std::string expected = crcText(blobsCrc(blobs));
  if (crc->get<std::string>() != expected) {
    return corrupt("checksum mismatch (file says " + crc->get<std::string>() + ", content gives " + expected + ")");
  }
  return blobs;
}

Result<FlashStore> FlashStore::open(const std::filesystem::path& file) {
  FlashStore store;
  store.file_ = file;
  if (file.empty()) return store;
  std::ifstream in(file, std::ios::binary);
  if (!in) {
    const int err = errno;
    std::error_code ec;
    if (!std::filesystem::exists(file, ec) && !ec) return store;  // first run: created on the first write
    return ioError("cannot read flash file", file, err);
  }
  std::ostringstream text;
  text << in.rdbuf();
  if (in.bad()) return ioError("cannot read flash file", file, errno);
  auto blobs = parseFlash(text.str());
  if (!blobs) {
    return makeError(ErrorCode::Corrupt, "flash file " + file.string() + " is corrupt: " + blobs.error().message +
                                             " (move it away or fix it; it is not overwritten)");
  }
  store.blobs_ = std::move(blobs).value();
  return store;
}

Status FlashStore::write(std::uint8_t channel, const std::vector<std::uint8_t>& blob) {
  if (channel >= protocol::kChannelCount) {
    return makeError(ErrorCode::InvalidArgument, "channel " + std::to_string(channel) + " is not below 47");
  }
  if (blob.size() > protocol::kMaxCalibrationBlob) {
    return makeError(ErrorCode::InvalidArgument, "a calibration blob holds at most 1024 bytes");
  }
  CalibrationBlobs next = blobs_;
  next[channel] = blob;
  if (!file_.empty()) {
    if (Status s = writeDurably(file_, serialiseFlash(next)); !s) return s;
  }
  blobs_ = std::move(next);
  return ok();
}

}  // namespace imucap::sim
