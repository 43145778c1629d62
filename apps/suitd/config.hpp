#pragma once
// The suit daemon's configuration file: one setting a line, "key value...", '#' starts a comment. The sensor lines
// are the channel map: which MISO lane (fpga), chip select (spidev) or emulated chip carries which node.
// docs/suit.md, "The suit daemon", lists every key with its default.

#include "imucap/core/result.hpp"
#include "imucap/icm20948/driver.hpp"

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace imucap::suitd {

enum class BackendKind { Spidev, Fpga, Emulated };
std::string_view toString(BackendKind kind);

/// One sensor line: `sensor SOURCE NODE`.
struct SensorEntry {
  int line = 0;
  std::string source;          ///< as written: "lane:3", "chip:3", "/dev/spidev0.1"
  unsigned index = 0;          ///< the lane (fpga) or the emulated chip; unused for spidev
  std::uint8_t channel = 0;    ///< the wire channel that carries the node (the host's default sensor map: node n on
                               ///< channel n)
};

/// `fault CHANNEL KIND AT_S [UNTIL_S]` (emulated backend): from AT_S seconds after the daemon started, until
/// UNTIL_S (or for good), the emulated chip on that channel has the fault.
struct EmulatedFault {
  int line = 0;
  std::uint8_t channel = 0;
  std::string kind;  ///< absent, stuck, mag-nack, mag-overflow, bit-errors
  double at_s = 0.0;
  std::optional<double> until_s;
};

struct DaemonConfig {
  BackendKind backend = BackendKind::Emulated;
  std::uint64_t device_id = 0x5017D000;
  std::string name = "imucap-suitd";
  std::uint16_t rate_hz = 200;
  std::vector<std::uint16_t> rates_hz{100, 200, 400, 500, 1000};
  std::uint16_t discovery_port = 0;        ///< 0: protocol::kDefaultDiscoveryPort
  std::vector<std::string> announce;       ///< "host:port", repeatable
  bool broadcast = true;
  std::string bind = "0.0.0.0";
  std::uint16_t device_port = 0;
  /// Where the calibration blobs live (written atomically: temporary file, fsync, rename). Empty: in memory only.
  std::filesystem::path calibration_file;
  std::vector<SensorEntry> sensors;
  icm20948::DriverParams driver;

  // spidev
  std::uint32_t spi_speed_hz = 7'000'000;
  std::uint8_t spi_mode = 3;
  // fpga
  std::string uio = "/dev/uio0";
  std::uint32_t fpga_clock_hz = 100'000'000;  ///< the fabric clock of the capture core
  std::uint8_t fpga_capture = 2;              ///< the core's CAPTURE setting (docs/suit.md, "MISO timing")
  // emulated
  std::string motion = "slow-rotation";      ///< still, slow-rotation, builtin:NAME or FILE.bvh
  std::uint64_t seed = 1;
  std::vector<EmulatedFault> faults;
  // the board's readings (sysfs files); empty: simulated values
  std::string battery_capacity_file;  ///< percent, e.g. /sys/class/power_supply/BAT0/capacity
  std::string battery_voltage_file;   ///< microvolts, e.g. /sys/class/power_supply/BAT0/voltage_now
  std::string temperature_file;       ///< millidegrees C, e.g. /sys/class/thermal/thermal_zone0/temp
};

/// Parses a configuration's text; `origin` (a file name) prefixes every message: "suitd.conf:7: ...".
Result<DaemonConfig> parseConfig(std::string_view text, std::string_view origin);
Result<DaemonConfig> loadConfig(const std::filesystem::path& file);

}  // namespace imucap::suitd
