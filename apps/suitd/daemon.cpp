#include "daemon.hpp"

#include "emulated_backend.hpp"
#include "fpga_backend.hpp"
#include "spidev_backend.hpp"

#include <charconv>
#include <cmath>
#include <fstream>

namespace imucap::suitd {
namespace {

std::optional<long long> readNumber(const std::string& file) {
  if (file.empty()) return std::nullopt;
  std::ifstream in(file);
  long long v = 0;
  if (!(in >> v)) return std::nullopt;
  return v;
}

}  // namespace

sim::BoardReadings readBoard(const DaemonConfig& config) {
  sim::BoardReadings r;
  if (auto pct = readNumber(config.battery_capacity_file); pct && *pct >= 0 && *pct <= 100) {
    r.battery_percent = static_cast<std::uint8_t>(*pct);
  }
  if (auto uv = readNumber(config.battery_voltage_file); uv && *uv >= 0 && *uv / 1000 <= 65535) {
    r.battery_mv = static_cast<std::uint16_t>(*uv / 1000);
  }
  if (auto mdeg = readNumber(config.temperature_file); mdeg && std::llabs(*mdeg / 10) <= 32767) {
    r.board_temp_cdeg = static_cast<std::int16_t>(*mdeg / 10);
  }
  return r;
}

Result<std::unique_ptr<Daemon>> Daemon::create(DaemonConfig config, Logger log) {
  auto owned = std::make_unique<DaemonConfig>(std::move(config));
  std::shared_ptr<const sim::MotionSource> motion;
  std::unique_ptr<SensorBackend> backend;
  switch (owned->backend) {
    case BackendKind::Emulated: {
      auto m = makeMotion(*owned);
      if (!m) return std::move(m).error();
      motion = std::move(m).value();
      backend = std::make_unique<EmulatedBackend>(*owned, motion);
      break;
    }
    case BackendKind::Spidev: backend = std::make_unique<SpidevBackend>(*owned); break;
    case BackendKind::Fpga: {
      auto window = capture::UioWindow::open(owned->uio);
      if (!window) return std::move(window).error();
      backend = std::make_unique<FpgaBackend>(*owned, std::move(window).value());
      break;
    }
  }
  return std::unique_ptr<Daemon>(new Daemon(std::move(owned), std::move(motion), std::move(backend), std::move(log)));
}

Result<std::unique_ptr<Daemon>> Daemon::create(DaemonConfig config, std::unique_ptr<SensorBackend> backend,
                                               Logger log) {
  return std::unique_ptr<Daemon>(new Daemon(std::make_unique<DaemonConfig>(std::move(config)), nullptr,
                                            std::move(backend), std::move(log)));
}

Daemon::Daemon(std::unique_ptr<DaemonConfig> config, std::shared_ptr<const sim::MotionSource> motion,
               std::unique_ptr<SensorBackend> backend, Logger log)
    : config_(std::move(config)), motion_(std::move(motion)), backend_(std::move(backend)), log_(std::move(log)) {}

Daemon::~Daemon() { stop(); }

Status Daemon::start() {
  if (suit_) return makeError(ErrorCode::InvalidArgument, "the daemon was already started");
  log_.info("backend {}: {} sensor(s)", toString(config_->backend), config_->sensors.size());
  if (Status s = backend_->open(log_.child("sensors")); !s) return s;
  source_ = std::make_shared<DriverFrameSource>(*backend_, log_.child("health"));

  sim::SuitParams p;
  p.device_id = config_->device_id;
  p.name = config_->name;
  p.sample_rates_hz = config_->rates_hz;
  p.sample_rate_hz = config_->rate_hz;
  p.mag_rate_hz = static_cast<std::uint8_t>(config_->driver.mag_rate_hz);
  p.ranges = protocol::SensorRanges{config_->driver.accel_fsr_g, config_->driver.gyro_fsr_dps};
  p.fitted_mask = 0;
  for (const SensorEntry& s : config_->sensors) p.fitted_mask |= std::uint64_t{1} << s.channel;
  p.announce_targets = config_->announce;
  if (config_->discovery_port != 0) p.discovery_port = config_->discovery_port;
  p.broadcast = config_->broadcast;
  p.bind_address = config_->bind;
  p.device_port = config_->device_port;
  p.flash_file = config_->calibration_file;
  p.seed = config_->seed;
  p.frame_source = source_;
  if (!config_->battery_capacity_file.empty() || !config_->battery_voltage_file.empty() ||
      !config_->temperature_file.empty()) {
    const DaemonConfig* c = config_.get();
    p.board_readings = [c] { return readBoard(*c); };
  }
  if (Status s = sim::validateParams(p); !s) return s;
  suit_ = std::make_unique<sim::SimulatedSuit>(std::move(p), log_.child("wire"));
  return suit_->start();
}

void Daemon::stop() {
  if (suit_) suit_->stop();
}

}  // namespace imucap::suitd
