#pragma once
// The capture core's register window as docs/suit.md ("The register map") documents it, and the window's access:
// the real one is the UIO device's memory mapped (UioWindow), the tests' a fake that follows the same map.

#include "imucap/core/result.hpp"

#include <cstdint>
#include <memory>
#include <string>

namespace imucap::suitd::capture {

inline constexpr std::uint32_t kId = 0x000, kInfo = 0x004, kCtrl = 0x008, kStatus = 0x00C, kIrqStatus = 0x010,
                               kIrqEnable = 0x014, kSclkHalf = 0x018, kCapture = 0x01C, kCsTiming = 0x020,
                               kPeriod = 0x024, kCheck = 0x028, kExpectLo = 0x02C, kExpectHi = 0x030,
                               kMaskLo = 0x034, kMaskHi = 0x038, kCmd = 0x03C, kCmdWdata = 0x040, kSeq = 0x044,
                               kOverruns = 0x048, kChecks = 0x04C, kPresentLo = 0x080, kPresentHi = 0x084,
                               kErrLo = 0x088, kErrHi = 0x08C, kStuckLo = 0x090, kStuckHi = 0x094,
                               kLaneStatus = 0x1000, kBuffer0 = 0x2000, kBuffer1 = 0x2600, kCommandArea = 0x2C00;
inline constexpr std::uint32_t kLaneSlot = 32;     ///< bytes per lane in a sample buffer
inline constexpr std::uint32_t kCommandSlot = 8;   ///< bytes per lane in the command area
inline constexpr std::uint32_t kWindowBytes = 0x4000;
inline constexpr std::uint32_t kIdValue = 0x494D5543;  ///< "IMUC"
inline constexpr std::uint32_t kSampleBytes = 23;
inline constexpr std::uint32_t kVersion = 1;
// CTRL
inline constexpr std::uint32_t kSampleEn = 1u << 0, kCheckEn = 1u << 1, kClear = 1u << 4;
// STATUS
inline constexpr std::uint32_t kBusy = 1u << 0, kCmdBusy = 1u << 1, kFront = 1u << 2, kClearing = 1u << 3;
// IRQ_STATUS / IRQ_ENABLE
inline constexpr std::uint32_t kIrqSample = 1u << 0, kIrqCmdDone = 1u << 1, kIrqCmdIgnored = 1u << 2;

class RegisterWindow {
 public:
  virtual ~RegisterWindow() = default;
  /// 32-bit accesses at byte offsets (multiples of 4) below kWindowBytes.
  virtual std::uint32_t read(std::uint32_t offset) = 0;
  virtual void write(std::uint32_t offset, std::uint32_t value) = 0;
};

/// The capture core's window through Linux UIO: /dev/uioN mapped (map 0), volatile 32-bit accesses.
class UioWindow final : public RegisterWindow {
 public:
  static Result<std::unique_ptr<UioWindow>> open(const std::string& device);
  ~UioWindow() override;
  UioWindow(const UioWindow&) = delete;
  UioWindow& operator=(const UioWindow&) = delete;
  std::uint32_t read(std::uint32_t offset) override { return base_[offset / 4]; }
  void write(std::uint32_t offset, std::uint32_t value) override { base_[offset / 4] = value; }

 private:
  UioWindow(int fd, volatile std::uint32_t* base) : fd_(fd), base_(base) {}
  int fd_ = -1;
  volatile std::uint32_t* base_ = nullptr;
};

}  // namespace imucap::suitd::capture
