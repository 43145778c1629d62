#include "emulated_backend.hpp"

#include "imucap/sim/body_motion.hpp"

namespace imucap::suitd {
namespace {

/// One emulated sensor: the chip, its bus, its driver.
class EmulatorBus final : public icm20948::SpiBus {
 public:
  explicit EmulatorBus(icm20948_emu::Icm20948Emulator& chip) : chip_(chip) {}
  Status transfer(std::span<const std::uint8_t> tx, std::span<std::uint8_t> rx) override {
    if (rx.size() != tx.size()) return makeError(ErrorCode::InvalidArgument, "rx and tx differ in length");
    chip_.transfer(tx, rx);
    return ok();
  }
  // The emulator's reset takes no time; its clock follows the frames' device time.
  void wait(std::chrono::microseconds) override {}

 private:
  icm20948_emu::Icm20948Emulator& chip_;
};

void setFault(icm20948_emu::Faults& f, const std::string& kind, bool on) {
  if (kind == "absent") f.absent = on;
  else if (kind == "stuck") f.stuck = on;
  else if (kind == "mag-nack") f.mag_nack = on;
  else if (kind == "mag-overflow") f.mag_overflow = on;
  else if (kind == "bit-errors") f.miso_bit_error_rate = on ? 0.05 : 0.0;
}

}  // namespace

struct EmulatedBackend::Lane {
  Lane(const sim::Icm20948Params& model, std::uint64_t seed, std::size_t channel, const sim::MotionSource& motion,
       const icm20948::DriverParams& params)
      : chip(model, seed, channel, motion), bus(chip), driver(bus, params) {}
  icm20948_emu::Icm20948Emulator chip;
  EmulatorBus bus;
  icm20948::Icm20948 driver;
};

EmulatedBackend::EmulatedBackend(const DaemonConfig& config, std::shared_ptr<const sim::MotionSource> motion)
    : config_(config), motion_(std::move(motion)) {}

EmulatedBackend::~EmulatedBackend() = default;

Status EmulatedBackend::open(const Logger& log) {
  log_ = log;
  const sim::Icm20948Params model;
  icm20948::DriverParams params = config_.driver;
  params.read_rate_hz = config_.rate_hz;
  lanes_.reserve(config_.sensors.size());
  slots_.reserve(config_.sensors.size());
  for (const SensorEntry& s : config_.sensors) {
    lanes_.push_back(std::make_unique<Lane>(model, config_.seed, s.channel, *motion_, params));
    slots_.push_back(SensorSlot{s.channel, s.source, &lanes_.back()->driver});
  }
  fault_active_.assign(config_.faults.size(), false);
  for (std::size_t i = 0; i < lanes_.size(); ++i) {
    if (Status st = lanes_[i]->driver.init(); !st) {
      log_.warn("{} (channel {}): {}", slots_[i].source, slots_[i].channel, st.error().message);
    }
  }
  return ok();
}

icm20948_emu::Icm20948Emulator* EmulatedBackend::chip(std::uint8_t channel) {
  for (std::size_t i = 0; i < slots_.size(); ++i) {
    if (slots_[i].channel == channel) return &lanes_[i]->chip;
  }
  return nullptr;
}

void EmulatedBackend::beginFrame(std::uint64_t device_time_us) {
  const double t_s = static_cast<double>(device_time_us) * 1e-6;
  for (std::size_t i = 0; i < config_.faults.size(); ++i) {
    const EmulatedFault& f = config_.faults[i];
    const bool active = t_s >= f.at_s && (!f.until_s || t_s < *f.until_s);
    if (active == fault_active_[i]) continue;
    fault_active_[i] = active;
    icm20948_emu::Icm20948Emulator* c = chip(f.channel);
    if (c == nullptr) continue;
    if (!active && f.kind == "absent") c->powerCycle();  // a chip that comes back starts from its reset values
    setFault(c->faults(), f.kind, active);
    log_.info("emulated fault '{}' on channel {} {}", f.kind, f.channel, active ? "on" : "off");
  }
  for (auto& lane : lanes_) lane->chip.advanceTo(t_s);
}

Result<std::shared_ptr<const sim::MotionSource>> makeMotion(const DaemonConfig& config) {
  if (config.motion == "still" || config.motion == "slow-rotation") {
    sim::SimpleMotionParams p;
    p.rotate = config.motion == "slow-rotation";
    p.seed = config.seed;
    return std::shared_ptr<const sim::MotionSource>(
        std::make_shared<const sim::SimpleMotion>(p, protocol::kChannelCount));
  }
  auto body = sim::BodyMotion::fromSpec(config.motion, sim::BodyMotionParams{}, nullptr);
  if (!body) return std::move(body).error();
  return std::shared_ptr<const sim::MotionSource>(std::make_shared<const sim::BodyMotion>(std::move(body).value()));
}

}  // namespace imucap::suitd
