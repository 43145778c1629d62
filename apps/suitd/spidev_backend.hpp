#pragma once
// The spidev backend: each sensor on its own Linux spidev device (/dev/spidevB.C: bus B, chip select C), one
// SPI_IOC_MESSAGE ioctl per transaction. The makers' suit: a Raspberry Pi or similar with a few ICM-20948s.

#include "backend.hpp"
#include "config.hpp"

#include <memory>
#include <vector>

namespace imucap::suitd {

/// One spidev device as an SpiBus.
class SpidevBus final : public icm20948::SpiBus {
 public:
  /// Opens `path` and sets the mode (0 or 3), 8 bits a word and the SCLK rate.
  static Result<std::unique_ptr<SpidevBus>> open(const std::string& path, std::uint8_t mode, std::uint32_t speed_hz);
  ~SpidevBus() override;
  SpidevBus(const SpidevBus&) = delete;
  SpidevBus& operator=(const SpidevBus&) = delete;

  /// One ioctl; its failure is an error whose message fits std::string's inline buffer (nothing allocated).
  Status transfer(std::span<const std::uint8_t> tx, std::span<std::uint8_t> rx) override;
  void wait(std::chrono::microseconds duration) override;

 private:
  SpidevBus(int fd, std::uint32_t speed_hz) : fd_(fd), speed_hz_(speed_hz) {}
  int fd_ = -1;
  std::uint32_t speed_hz_ = 0;
};

class SpidevBackend final : public SensorBackend {
 public:
  explicit SpidevBackend(const DaemonConfig& config) : config_(config) {}
  ~SpidevBackend() override;
  Status open(const Logger& log) override;
  void beginFrame(std::uint64_t) override {}
  std::span<SensorSlot> sensors() override { return slots_; }

 private:
  const DaemonConfig& config_;
  std::vector<std::unique_ptr<SpidevBus>> buses_;
  std::vector<std::unique_ptr<icm20948::Icm20948>> drivers_;
  std::vector<SensorSlot> slots_;
};

}  // namespace imucap::suitd
