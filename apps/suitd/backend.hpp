#pragma once
// A sensor backend: the buses of the suit's sensors and one driver per sensor. The daemon samples every sensor of
// the channel map through its driver at each frame; the backends differ in what a transaction is:
//   spidev   - one Linux /dev/spidevB.C per sensor (one chip select each), SPI_IOC_MESSAGE ioctls
//   fpga     - the capture core's UIO window: the sample bursts come from its buffers, every other transaction
//              goes through its command path (docs/suit.md, "The FPGA capture core")
//   emulated - an Icm20948Emulator per sensor in process, driven by the simulator's true motion
// Everything a backend needs is allocated in open(); beginFrame() and the drivers' sample() allocate nothing.

#include "imucap/core/log.hpp"
#include "imucap/core/result.hpp"
#include "imucap/icm20948/driver.hpp"

#include <cstdint>
#include <span>
#include <string>

namespace imucap::suitd {

struct SensorSlot {
  std::uint8_t channel = 0;                 ///< the wire channel (the node, by the host's default sensor map)
  std::string source;                       ///< "lane:3", "/dev/spidev0.1", "chip:3": for log lines
  icm20948::Icm20948* driver = nullptr;     ///< owned by the backend
};

class SensorBackend {
 public:
  virtual ~SensorBackend() = default;
  /// Opens the devices and initialises every sensor. A sensor that fails init keeps its health (its driver tries
  /// again every second); only a backend that cannot run at all (no device, a wrong capture core) fails.
  virtual Status open(const Logger& log) = 0;
  /// Before the sensors are read for the frame at `device_time_us`: the emulated chips run up to that time, the
  /// FPGA backend takes the capture core's newest complete sample.
  virtual void beginFrame(std::uint64_t device_time_us) = 0;
  virtual std::span<SensorSlot> sensors() = 0;
};

}  // namespace imucap::suitd
