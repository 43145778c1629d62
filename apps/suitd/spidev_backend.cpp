#include "spidev_backend.hpp"

#include <cerrno>
#include <cstring>
#include <thread>

#include <fcntl.h>
#include <linux/spi/spidev.h>
#include <sys/ioctl.h>
#include <unistd.h>

namespace imucap::suitd {

Result<std::unique_ptr<SpidevBus>> SpidevBus::open(const std::string& path, std::uint8_t mode,
                                                   std::uint32_t speed_hz) {
  const int fd = ::open(path.c_str(), O_RDWR | O_CLOEXEC);
  if (fd < 0) {
    const int err = errno;
    return makeError(ErrorCode::NotFound, "cannot open " + path + ": " + std::strerror(err) +
                                              " (is the SPI bus enabled and spidev bound to it? docs/suit.md)");
  }
  auto bus = std::unique_ptr<SpidevBus>(new SpidevBus(fd, speed_hz));
  std::uint8_t spi_mode = mode == 3 ? SPI_MODE_3 : SPI_MODE_0;
  std::uint8_t bits = 8;
  std::uint32_t speed = speed_hz;
  if (::ioctl(fd, SPI_IOC_WR_MODE, &spi_mode) < 0 || ::ioctl(fd, SPI_IOC_WR_BITS_PER_WORD, &bits) < 0 ||
      ::ioctl(fd, SPI_IOC_WR_MAX_SPEED_HZ, &speed) < 0) {
    const int err = errno;
    return makeError(ErrorCode::Io, "cannot set up " + path + " (mode " + std::to_string(mode) + ", " +
                                        std::to_string(speed_hz) + " Hz): " + std::strerror(err));
  }
  return bus;
}

SpidevBus::~SpidevBus() {
  if (fd_ >= 0) ::close(fd_);
}

Status SpidevBus::transfer(std::span<const std::uint8_t> tx, std::span<std::uint8_t> rx) {
  if (rx.size() != tx.size()) return makeError(ErrorCode::InvalidArgument, "rx != tx size");
  spi_ioc_transfer xfer{};
  xfer.tx_buf = static_cast<std::uint64_t>(reinterpret_cast<std::uintptr_t>(tx.data()));
  xfer.rx_buf = static_cast<std::uint64_t>(reinterpret_cast<std::uintptr_t>(rx.data()));
  xfer.len = static_cast<std::uint32_t>(tx.size());
  xfer.speed_hz = speed_hz_;
  xfer.bits_per_word = 8;
  if (::ioctl(fd_, SPI_IOC_MESSAGE(1), &xfer) < 0) return makeError(ErrorCode::Io, "spidev ioctl");
  return ok();
}

void SpidevBus::wait(std::chrono::microseconds duration) { std::this_thread::sleep_for(duration); }

SpidevBackend::~SpidevBackend() = default;

Status SpidevBackend::open(const Logger& log) {
  icm20948::DriverParams params = config_.driver;
  params.read_rate_hz = config_.rate_hz;
  for (const SensorEntry& s : config_.sensors) {
    auto bus = SpidevBus::open(s.source, config_.spi_mode, config_.spi_speed_hz);
    if (!bus) return std::move(bus).error();
    buses_.push_back(std::move(bus).value());
    drivers_.push_back(std::make_unique<icm20948::Icm20948>(*buses_.back(), params));
    slots_.push_back(SensorSlot{s.channel, s.source, drivers_.back().get()});
  }
  for (SensorSlot& slot : slots_) {
    if (Status st = slot.driver->init(); !st) log.warn("{} (channel {}): {}", slot.source, slot.channel, st.error().message);
  }
  return ok();
}

}  // namespace imucap::suitd
