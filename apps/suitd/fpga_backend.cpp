#include "fpga_backend.hpp"

#include "imucap/icm20948/registers.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <thread>

#include <fcntl.h>
#include <sys/mman.h>
#include <unistd.h>

namespace imucap::suitd {

namespace capture {

Result<std::unique_ptr<UioWindow>> UioWindow::open(const std::string& device) {
  const int fd = ::open(device.c_str(), O_RDWR | O_SYNC | O_CLOEXEC);
  if (fd < 0) {
    const int err = errno;
    return makeError(ErrorCode::NotFound, "cannot open " + device + ": " + std::strerror(err) +
                                              " (is the capture core's generic-uio node in the device tree?)");
  }
  // UIO maps region N at offset N * page size; the core's window is region 0.
  void* base = ::mmap(nullptr, kWindowBytes, PROT_READ | PROT_WRITE, MAP_SHARED, fd, 0);
  if (base == MAP_FAILED) {
    const int err = errno;
    ::close(fd);
    return makeError(ErrorCode::Io, "cannot map " + std::to_string(kWindowBytes) + " bytes of " + device + ": " +
                                        std::strerror(err));
  }
  return std::unique_ptr<UioWindow>(new UioWindow(fd, static_cast<volatile std::uint32_t*>(base)));
}

UioWindow::~UioWindow() {
  if (base_ != nullptr) ::munmap(const_cast<std::uint32_t*>(base_), kWindowBytes);
  if (fd_ >= 0) ::close(fd_);
}

}  // namespace capture

namespace {

constexpr std::uint8_t kBurstAddress = icm20948::reg::kAccelXoutH.address | icm20948::reg::kReadBit;
constexpr std::size_t kBurstLength = 1 + capture::kSampleBytes;
constexpr int kCommandPolls = 100000;

}  // namespace

class FpgaBackend::LaneBus final : public icm20948::SpiBus {
 public:
  LaneBus(FpgaBackend& core, std::uint8_t lane) : core_(core), lane_(lane) {}
  Status transfer(std::span<const std::uint8_t> tx, std::span<std::uint8_t> rx) override {
    if (rx.size() != tx.size() || tx.empty()) return makeError(ErrorCode::InvalidArgument, "bad transfer");
    if (tx.size() == kBurstLength && tx[0] == kBurstAddress) {
      rx[0] = 0;
      core_.sampleBytes(lane_, rx.subspan(1));
      return ok();
    }
    return core_.command(lane_, tx, rx);
  }
  void wait(std::chrono::microseconds duration) override {
    if (core_.realWaits()) std::this_thread::sleep_for(duration);
  }

 private:
  FpgaBackend& core_;
  std::uint8_t lane_;
};

FpgaBackend::FpgaBackend(const DaemonConfig& config, std::unique_ptr<capture::RegisterWindow> window,
                         bool real_waits)
    : config_(config), window_(std::move(window)), real_waits_(real_waits) {}

FpgaBackend::~FpgaBackend() {
  if (window_ && sampling_) window_->write(capture::kCtrl, 0);
}

Status FpgaBackend::open(const Logger& log) {
  using namespace capture;
  const std::uint32_t id = window_->read(kId);
  if (id != kIdValue) {
    return makeError(ErrorCode::NotFound, "the UIO window " + config_.uio + " is not the imucap capture core (ID 0x" +
                                              fmt::format("{:08X}", id) + ", expected 0x494D5543)");
  }
  const std::uint32_t info = window_->read(kInfo);
  const unsigned lanes = info & 0xFF;
  const unsigned bytes = (info >> 8) & 0xFF;
  const unsigned version = info >> 16;
  if (bytes != kSampleBytes || version != kVersion || lanes == 0 || lanes > 64) {
    return makeError(ErrorCode::Unsupported, fmt::format("the capture core reports {} lanes, {} bytes a sample, "
                                                         "version {}; this daemon knows version 1 with 23 bytes",
                                                         lanes, bytes, version));
  }
  for (const SensorEntry& s : config_.sensors) {
    if (s.index >= lanes) {
      return makeError(ErrorCode::InvalidArgument, fmt::format("{} is mapped (line {}), but this capture core has "
                                                               "lanes 0..{}", s.source, s.line, lanes - 1));
    }
  }
  window_->write(kCtrl, 0);
  // SCLK at most 7 MHz: SCLK = f / (2 * half).
  const std::uint32_t half = std::max<std::uint32_t>(1, (config_.fpga_clock_hz + 13'999'999) / 14'000'000);
  window_->write(kSclkHalf, half);
  window_->write(kCapture, config_.fpga_capture);
  // The core samples at 1 kHz (its reset period); each frame takes the newest complete burst.
  window_->write(kPeriod, config_.fpga_clock_hz / 1000);
  window_->write(kIrqStatus, kIrqSample | kIrqCmdDone | kIrqCmdIgnored);
  log.info("capture core: {} lanes, SCLK {:.2f} MHz (half period {} cycles of {} MHz)", lanes,
           config_.fpga_clock_hz / (2.0 * half) * 1e-6, half, config_.fpga_clock_hz * 1e-6);

  icm20948::DriverParams params = config_.driver;
  params.read_rate_hz = config_.rate_hz;
  for (const SensorEntry& s : config_.sensors) {
    buses_.push_back(std::make_unique<LaneBus>(*this, static_cast<std::uint8_t>(s.index)));
    drivers_.push_back(std::make_unique<icm20948::Icm20948>(*buses_.back(), params));
    slots_.push_back(SensorSlot{s.channel, s.source, drivers_.back().get()});
  }
  bank_ = -1;
  for (std::size_t i = 0; i < slots_.size(); ++i) {
    // The first lane's init resets every chip; the others configure them again (idempotently) and check theirs.
    resets_allowed_ = i == 0;
    if (Status st = slots_[i].driver->init(); !st) {
      log.warn("{} (channel {}): {}", slots_[i].source, slots_[i].channel, st.error().message);
    }
  }
  resets_allowed_ = false;
  window_->write(kCtrl, kSampleEn | kCheckEn);
  sampling_ = true;
  return ok();
}

Status FpgaBackend::waitCommand() {
  for (int i = 0; i < kCommandPolls; ++i) {
    if ((window_->read(capture::kStatus) & capture::kCmdBusy) == 0) return ok();
  }
  return makeError(ErrorCode::Timeout, "capture cmd");  // short: no allocation
}

void FpgaBackend::pauseSampling(bool pause) {
  if (!sampling_ || pause == paused_) return;
  paused_ = pause;
  window_->write(capture::kCtrl, pause ? 0 : (capture::kSampleEn | capture::kCheckEn));
  if (pause) {
    for (int i = 0; i < kCommandPolls && (window_->read(capture::kStatus) & capture::kBusy) != 0; ++i) {
    }
  }
}

Status FpgaBackend::command(std::uint8_t lane, std::span<const std::uint8_t> tx, std::span<std::uint8_t> rx) {
  using namespace capture;
  const std::uint8_t first = tx[0];
  const std::size_t len = tx.size() - 1;
  const bool read = (first & icm20948::reg::kReadBit) != 0;
  if (len == 0 || len > (read ? 8u : 4u)) return makeError(ErrorCode::InvalidArgument, "capture len");
  std::fill(rx.begin(), rx.end(), std::uint8_t{0});
  if (!read) {
    const std::uint8_t address = first & 0x7F;
    if (address == icm20948::reg::kBankSelAddress) {
      const int bank = (tx[1] >> 4) & 0x3;
      if (bank != 0) pauseSampling(true);  // the bursts and the identity check read bank 0
      bank_ = bank;
    } else if (bank_ == 0 && address == icm20948::reg::kPwrMgmt1.address &&
               (tx[1] & icm20948::reg::kDeviceReset) != 0 && !resets_allowed_) {
      return ok();  // would reset every chip on the shared MOSI; docs/suit.md
    }
    std::uint32_t data = 0;
    for (std::size_t i = 0; i < len; ++i) data |= std::uint32_t{tx[1 + i]} << (8 * i);
    window_->write(kCmdWdata, data);
  }
  window_->write(kCmd, std::uint32_t{first} | (static_cast<std::uint32_t>(len) << 8));
  if (Status st = waitCommand(); !st) return st;
  if (!read && (first & 0x7F) == icm20948::reg::kBankSelAddress && bank_ == 0) pauseSampling(false);
  if (read) {
    const std::uint32_t base = kCommandArea + kCommandSlot * lane;
    const std::uint32_t w0 = window_->read(base);
    const std::uint32_t w1 = window_->read(base + 4);
    for (std::size_t i = 0; i < len; ++i) {
      const std::uint32_t w = i < 4 ? w0 : w1;
      rx[1 + i] = static_cast<std::uint8_t>(w >> (8 * (i % 4)));
    }
  }
  return ok();
}

void FpgaBackend::sampleBytes(std::uint8_t lane, std::span<std::uint8_t> out) const {
  const auto& slot = front_[lane];
  std::copy_n(slot.begin(), std::min<std::size_t>(out.size(), capture::kSampleBytes), out.begin());
}

void FpgaBackend::beginFrame(std::uint64_t) {
  using namespace capture;
  // docs/suit.md, "How the ARM side uses it": SEQ, FRONT, the buffer, SEQ again; a swap meanwhile: read again.
  for (int attempt = 0; attempt < 3; ++attempt) {
    const std::uint32_t seq = window_->read(kSeq);
    const std::uint32_t base = (window_->read(kStatus) & kFront) != 0 ? kBuffer1 : kBuffer0;
    for (const SensorEntry& s : config_.sensors) {
      auto& slot = front_[s.index];
      const std::uint32_t lane_base = base + kLaneSlot * s.index;
      for (std::uint32_t w = 0; w < 6; ++w) {
        const std::uint32_t word = window_->read(lane_base + 4 * w);
        for (std::uint32_t b = 0; b < 4; ++b) slot[4 * w + b] = static_cast<std::uint8_t>(word >> (8 * b));
      }
    }
    seq_ = seq;
    if (window_->read(kSeq) == seq) break;
  }
  present_ = window_->read(kPresentLo) | (std::uint64_t{window_->read(kPresentHi)} << 32);
}

}  // namespace imucap::suitd
